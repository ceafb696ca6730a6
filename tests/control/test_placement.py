"""Sensor placement: the search's figure against an independent computation, the exchange's local
optimum, placed sensors snapped after the cache, named controllers, and the commands on coarse."""
from __future__ import annotations

import itertools
import json
import subprocess
import sys

import numpy as np
import pytest

from davi.control.config import controller_config, controller_sensors, load_control
from davi.control.placement_search import PlacementProblem, greedy_exchange
from davi.model.params_base import ParameterError


def _synthetic(C=7, G=9, T=12, limit=3.0, seed=1):
    rng = np.random.default_rng(seed)
    cplx = lambda *s: rng.normal(size=s) + 1j * rng.normal(size=s)
    mix = cplx(G, C)                                        # global accelerometers see the candidates' field
    d_c, g_c = cplx(T, C), cplx(T, C, 4)
    d_g = np.einsum("gc,tc->tg", mix, d_c) + 0.1 * cplx(T, G)
    g_g = np.einsum("gc,tck->tgk", mix, g_c) + 0.1 * cplx(T, G, 4)
    gh = np.conj(np.swapaxes(g_g, 1, 2))
    prob = PlacementProblem(d_c, g_c, gh @ g_g, np.einsum("trk,tk->tr", gh, d_g), np.sum(np.abs(d_g) ** 2, 1), limit)
    return prob, d_g, g_g


def test_figure_equals_the_constrained_optimum_applied_to_the_global_sensors():
    from davi.control.harmonic_optimum import constrained_harmonic_control
    prob, d_g, g_g = _synthetic()
    for members in ([0, 3], [1, 2, 4, 5]):
        u = constrained_harmonic_control(prob.g_c[:, members][:, None], prob.d_c[:, members][:, None], 3.0)[:, 0]
        assert np.abs(u).max() <= 3.0 + 1e-9
        e = d_g + np.einsum("tgk,tk->tg", g_g, u)
        direct = 100 * (np.sqrt(np.sum(np.abs(e) ** 2) / np.sum(np.abs(d_g) ** 2)) - 1)
        assert prob.change_pct([members])[0] == pytest.approx(direct, abs=1e-4)   # ε = 1e-10 and FISTA tol
    assert np.abs(prob.optimum([1, 2, 4, 5])).max() <= 3.0 + 1e-9


def test_greedy_exchange_ends_in_a_swap_optimum_near_the_brute_force_one():
    # a set's figure depends on the batch it is solved in by ~1e-6 % (the constrained rows' FISTA stops
    # when the whole batch has converged): comparisons allow 1e-5 %. The exchange stops at 1e-6 % gains.
    prob, _, _ = _synthetic()
    chosen, value, log = greedy_exchange(prob, 3)
    assert value <= log["greedy_change_pct"][-1] + 1e-12
    best = min(prob.change_pct([list(c) for c in itertools.combinations(range(prob.candidates), 3)]))
    assert value >= best - 1e-5
    for pos in range(3):                      # no single exchange improves
        for c in set(range(prob.candidates)) - set(chosen):
            trial = list(chosen)
            trial[pos] = c
            assert prob.change_pct([trial])[0] >= value - 2e-5
    assert log["evaluations"] > 0 and log["exact_evaluations"] > 0
    # the screening stand-in is feasible, so it never beats the exact constrained optimum
    sets = np.array(list(itertools.combinations(range(prob.candidates), 2)))
    assert np.all(prob.change_pct(sets, exact=False) >= prob.change_pct(sets) - 1e-5)


def _control_with(tmp_path, extra: str):
    from davi.model.paths import data_dir
    path = tmp_path / "control.toml"
    path.write_text((data_dir() / "control.toml").read_text() + extra)
    return path


def test_named_controllers_load_and_bad_names_fail(tmp_path):
    path = _control_with(tmp_path, '\n[controllers.front_pair]\nlabel = "x"\nchannels = ["s1:z", "deck_1"]\n'
                                   'mu_scale = 0.5\n[controllers.front_pair.sensors]\ns1 = [1.0, 0.2, 0.12]\n')
    c = load_control(path)
    assert controller_config(c, "front_pair").mu_scale == 0.5 and controller_config(c, "3").label
    assert controller_sensors(c, "front_pair") == {"s1": (1.0, 0.2, 0.12)} and controller_sensors(c, "1") == {}
    with pytest.raises(ParameterError, match="unknown controller 'nope'.*front_pair"):
        controller_config(c, "nope")
    for bad, match in (('\n[controllers.3]\nlabel = "x"\nchannels = ["deck_1"]\nmu_scale = 1.0\n', "seed's ids"),
                       ('\n[controllers.a]\nlabel = "x"\nchannels = ["deck_1"]\nmu_scale = 1.0\n'
                        '[controllers.a.sensors]\ns = [1.0, 2.0]\n', r"controllers.a.sensors.s must be \[x, y, z\]")):
        with pytest.raises(ParameterError, match=match):
            load_control(_control_with(tmp_path, bad))


def test_a_placed_sensor_on_a_named_point_has_its_rows(coarse_plant, coarse_linear):
    from davi.control.placement_sensors import with_sensors
    from davi.model.equilibrium import at_rest
    red = coarse_plant.reduced
    q = np.asarray(coarse_plant.equilibrium.q0) + 1e-3     # as after a run: Current is not the equilibrium
    at_rest(coarse_plant.mbs, coarse_plant.exu, q, ("Current",))
    xyz = red.node_positions[red.points["deck_3"]] + np.array([0.0, 0.0, 1e-4])
    _, lp, snapped = with_sensors(coarse_plant, coarse_linear, {"probe": tuple(xyz)})
    assert snapped["probe"]["node"] == red.points["deck_3"] and snapped["probe"]["distance_m"] < 1e-3
    i, j = lp.sensor_names.index("probe"), lp.sensor_names.index("deck_3")
    assert np.allclose(lp.C_acc[3 * i:3 * i + 3], lp.C_acc[3 * j:3 * j + 3], rtol=0, atol=1e-12)
    with pytest.raises(ParameterError, match="name of a named fuselage point"):
        with_sensors(coarse_plant, coarse_linear, {"deck_3": (1.0, 0.0, 0.1)})


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "davi.control.cli", *args], capture_output=True, text=True, cwd=cwd)


def test_placement_command_saves_a_controller_the_study_runs(tmp_path, coarse_linear):
    out = tmp_path / "pl"
    r = _cli("placement", "--preset", "coarse", "--count", "2", "--stop-at", "1", "--jobs", "1", "--out", str(out),
             "--json", str(tmp_path / "p.json"), "--no-loop-figures", cwd=tmp_path)
    assert r.returncode == 0, r.stderr + r.stdout
    res = json.loads((tmp_path / "p.json").read_text())
    assert set(res["seed_sets_bound_global_change_pct"]) == {"1", "2", "3", "4"}
    assert len(res["sensors"]) == 2 and res["evaluations"] >= 23 + 22
    assert res["bound_global_change_pct"] < 0 and res["loop_global_change_pct"] is not None
    assert (out / "placement.png").stat().st_size > 0
    from davi.control.study import run_study
    study = run_study(tmp_path / "st", "coarse", control_file=str(out / "control.toml"), jobs=1,
                      controllers=("3", "placed_2"), engine="linear", log=lambda m: None,
                      run_options={"stop_at": 1.0}, figures=False)
    assert study["controllers"]["placed_2"]["status"] == "completed"
    assert study["controllers"]["placed_2"]["error_sensors"] == [s["channel"] for s in res["sensors"]]
    r = _cli("placement", "--preset", "coarse", "--count", "40", "--out", str(out), cwd=tmp_path)
    assert r.returncode == 2 and "--count 40: must be in [1, 23]" in r.stderr


def test_robustness_command_and_its_bad_input(tmp_path, coarse_linear):
    out = tmp_path / "rob"
    control = _control_with(tmp_path, '\n[controllers.obs]\nlabel = "observer on the fittings"\nchannels = '
                                      '["fitting_FR", "fitting_FL", "fitting_RR", "fitting_RL"]\nmu_scale = 1.0\n'
                                      'algorithm = "observer"\n')
    r = _cli("robustness", "--preset", "coarse", "--samples", "2", "--controllers", "3,obs", "--stop-at", "1",
             "--jobs", "1", "--control", str(control), "--out", str(out), cwd=tmp_path)
    assert r.returncode == 0, r.stderr + r.stdout
    res = json.loads((out / "robustness.json").read_text())
    assert res["samples"] == 2
    assert res["algorithm"] == {"3": "estimator", "obs": "observer"}
    e = res["controllers"]["3"]
    assert e["diverged_fraction"] == 0.0 and set(e["global_change_pct"]) == {"p5", "p50", "p95"}
    assert set(e["max_force_n"]) == {"p50", "p95"} and e["max_force_n"]["p95"] > 0
    assert {"stopped_fraction", "at_force_limit_fraction", "worse_than_passive_fraction"} <= set(e)
    assert set(e["path_phase_error_deg"]) == {"p50", "p95", "max"} and e["path_phase_error_deg"]["max"] > 0
    assert (out / "robustness.png").stat().st_size > 0
    # the nominal Ŝ against the nominal aircraft's own path: no phase error, no growth; 10 blocks of 0.1 s
    nominal = res["nominal"]["controllers"]["3"]
    assert nominal["path"]["phase_error_deg"] < 1e-6 and nominal["path"]["growth_np"] == 0.0
    observer = res["nominal"]["controllers"]["obs"]["path"]          # its margin: arccos(g |ν| / 2), g = 1/4
    assert observer["phase_error_deg"] < 1e-6 and observer["margin_deg"] == pytest.approx(82.82, abs=0.01)
    assert len(nominal["blocks"]["t_end"]) == 10 and nominal["blocks"]["t_end"][-1] == pytest.approx(1.0)
    from davi.control.robustness import resummarize      # the saved samples give the same summary again
    assert resummarize(out, log=lambda m: None)["controllers"] == res["controllers"]
    # the unperturbed aircraft, through the same perturbation path, is the nominal linear run
    from davi.control.metrics import rms_change_pct, zone_points, zone_rms
    from davi.control.runs import RunSpec, run_one
    runs = {}
    for label, cid in (("passive", None), ("controller_3", "3")):
        info = run_one(RunSpec(label, cid, str(tmp_path / f"{label}.npz"), "coarse", engine="linear", stop_at=1.0,
                               progress=False, seed=1))          # the nominal sample's noise seed
        from davi.model.results import SimulationResult
        runs[label] = SimulationResult.load(info["path"])
    zones = {"global": zone_points(load_control().zones, runs["passive"].sensor_names)["global"]}
    change = rms_change_pct(zone_rms(runs["controller_3"], zones), zone_rms(runs["passive"], zones))["global"]
    assert res["nominal"]["controllers"]["3"]["global_change_pct"] == pytest.approx(change, abs=1e-6)
    for args, message in ((["--samples", "0"], "--samples 0: must be >= 1"),
                          (["--controllers", "3,placed_9"], "unknown controller 'placed_9'")):
        r = _cli("robustness", "--preset", "coarse", "--out", str(out), *args, cwd=tmp_path)
        assert r.returncode == 2 and message in r.stderr, r.stderr


def test_placed_sensors_need_the_linear_engine(tmp_path):
    from davi.control.study import run_study
    path = _control_with(tmp_path, '\n[controllers.pz]\nlabel = "x"\nchannels = ["s1:z"]\nmu_scale = 1.0\n'
                                   '[controllers.pz.sensors]\ns1 = [1.0, 0.2, 0.12]\n')
    with pytest.raises(ParameterError, match="run on --engine linear only"):
        run_study(tmp_path / "st", "coarse", control_file=str(path), controllers=("pz",), engine="exudyn",
                  log=lambda m: None)
    assert not (tmp_path / "st").exists()          # nothing ran


def test_instants_sharing_a_frequency_count_by_weight():
    prob, _, _ = _synthetic(T=4)
    rep = [0, 0, 0, 1, 2, 3]                          # instant 0 three times
    dup = PlacementProblem(prob.d_c[rep], prob.g_c[rep], prob.a_g[rep], prob.b_g[rep], prob.c_g[rep], prob.force_limit)
    weighted = PlacementProblem(prob.d_c, prob.g_c, prob.a_g, prob.b_g, prob.c_g, prob.force_limit,
                                weights=np.array([3.0, 1.0, 1.0, 1.0]))
    for sets in ([[0, 2], [4, 6]], [[1, 3, 5]]):
        assert np.allclose(dup.change_pct(sets), weighted.change_pct(sets), rtol=0, atol=1e-5)
