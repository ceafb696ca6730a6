"""The study's work done ahead gives what it would compute at the end: the nominal plant's frequency
responses through the on-disk cache, the tables' per-run reductions made as each result is saved."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
import synthetic_results  # noqa: E402

from davi.control.laws.common import secondary_path
from davi.control.laws.common.secondary_path import channel_response, persist_responses


def test_persisted_responses_are_the_computed_ones(coarse_linear, tmp_path, monkeypatch):
    monkeypatch.setenv("DAVI_CACHE", str(tmp_path))       # a cache of its own: a kept one may hold the entry
    lp = coarse_linear
    freq = np.linspace(15.5, 18.5, 5)                    # a grid no other test asks for
    channels = [f"{lp.sensor_names[0]}:z", "strut_FR"]
    computed = channel_response(lp, channels, freq, lp.B_act)
    secondary_path._RESPONSES.clear()
    persist_responses()
    try:
        stored = channel_response(lp, channels, freq, lp.B_act)         # computed, then written
        secondary_path._RESPONSES.clear()
        read = channel_response(lp, channels, freq, lp.B_act)           # read back from the cache
    finally:
        persist_responses(False)
        secondary_path._RESPONSES.clear()
    assert len(list(tmp_path.glob("frequency-response-*.npz"))) == 1
    assert np.array_equal(stored, computed) and np.array_equal(read, computed)


def test_reductions_made_ahead_are_the_tables_own(tmp_path, monkeypatch):
    from davi.control import metrics
    from davi.control.study_reductions import Reductions
    from davi.model.results import SimulationResult
    study = synthetic_results.write_study(tmp_path)
    from types import SimpleNamespace
    groups = SimpleNamespace(cockpit=["pilot_seat", "copilot_seat"], cabin=["deck_1"])      # control.toml's [zones]
    zones = metrics.zone_points(groups, list(synthetic_results.SENSORS))
    res = SimulationResult.load(tmp_path / "controller_1.npz")
    passive = SimulationResult.load(tmp_path / "passive.npz")
    expected = (metrics.zone_rms(res, zones), metrics.harmonic_zone_rms(res, zones, 1),
                metrics.worst_window_change_db(res, passive, zones))
    ahead = Reductions((1,), groups)
    ahead.add("controller_1", tmp_path / "controller_1.npz")
    ahead.add("passive", tmp_path / "passive.npz")
    ahead.add("controller_9", tmp_path / "missing.npz")          # unreadable: left to the tables
    assert set(ahead.results) == {"controller_1", "passive"} and study["controllers"]["1"]
    for name in ("zone_rms", "harmonic_zone_rms", "window_levels"):
        monkeypatch.setattr(metrics, name, lambda *a, **k: pytest.fail("computed again"))
    read = ahead.results["controller_1"]
    assert ahead.zone_rms("controller_1", read, zones) == expected[0]
    assert ahead.harmonic_zone_rms("controller_1", read, zones, 1) == expected[1]
    assert ahead.worst_window_change_db("controller_1", read, ahead.results["passive"], zones) == expected[2]


def test_the_hub_response_ahead_is_the_engines_own(session_cache):
    """The engine's response to the study's hub load, computed once and kept in the cache before the
    workers fork, is the one a run computes: a run on an engine handed it gives the very arrays of a
    run on an engine without it, and does not compute it again; a second engine reads it back."""
    from davi.control.study import study_scenario
    from davi.control.study_warmup import hub_response_ahead
    from davi.model.linear_model import cached_linear_model
    from davi.model.simulate import simulate
    scenario = study_scenario("coarse", duration=0.75)           # a load history no other test asks for
    model = cached_linear_model(scenario)
    fresh = simulate(model, None, engine="linear", linear_model=model.engine())
    before = set(session_cache.glob("hub-response-*.npz"))
    ahead, again = model.engine(), model.engine()
    hub_response_ahead(ahead, scenario)                             # computed, then written
    hub_response_ahead(again, scenario)                             # read back
    assert len(set(session_cache.glob("hub-response-*.npz")) - before) == 1
    for engine in (ahead, again):
        def computed_again(groups):
            raise AssertionError("the run computed the hub response again")
        engine.sys.trajectory = computed_again
        res = simulate(model, None, engine="linear", linear_model=engine)
        for name in ("time", "sensor_acc", "strut_force", "q", "qdd_second_moment"):
            assert np.array_equal(getattr(res, name), getattr(fresh, name)), name


from davi.control.study import bound_entry as _bound_entry  # noqa: E402 - the real one, for the failing stand-in


def _bound_failing_for_3(preset, params, control_file, duration, run_options, controller_id):
    if controller_id == "3":
        raise RuntimeError("a bound broken for the test")
    return _bound_entry(preset, params, control_file, duration, run_options, controller_id)


def test_a_failing_bound_leaves_its_controller_out_of_the_figures(tmp_path, monkeypatch):
    """When a bound fails, its controller leaves the tables and the figures (the RMS maps have a row
    per run shown: passive and controller 1)."""
    import matplotlib.image
    from davi.control import study
    from davi.control.study_figures import MAP_DPI, MAP_ROW_IN
    monkeypatch.setattr(study, "bound_entry", _bound_failing_for_3)
    out = tmp_path / "study"
    result = study.run_study(out, "coarse", controllers=("1", "3"), duration=1.0, jobs=2, engine="linear",
                             log=lambda m: None)
    assert "rms_change_pct" in result["controllers"]["1"] and "rms_change_pct" not in result["controllers"]["3"]
    height = matplotlib.image.imread(out / "rms_maps.png").shape[0]
    assert abs(height - (MAP_ROW_IN * 2 + 1.6) * MAP_DPI) <= 1, height


def _bound_or_fail(cid):
    if cid == "2":
        raise ValueError("no bound for 2")
    return {"controller": cid, "values": [float(cid)] * 3}


def test_bound_tasks_give_each_bound_and_report_the_failing_one():
    """The bounds as Dask tasks come back as computed, by controller; a failing one is reported with
    its controller and left out; after Ctrl-C only the finished ones are kept, without a report."""
    from distributed import Client, wait
    from davi.control.study_bounds import gather_bounds, submit_bounds
    messages = []
    with Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None) as client:
        futures = submit_bounds(client, _bound_or_fail, ("1", "2", "3"), lambda label: f"test-{label}", 0)
        bounds, interrupted = gather_bounds(client, futures, False, messages.append)
        assert bounds == {"1": _bound_or_fail("1"), "3": _bound_or_fail("3")} and not interrupted
        assert messages == ["optimal bound of controller 2 failed: ValueError: no bound for 2"]
        messages.clear()
        futures = submit_bounds(client, _bound_or_fail, ("1", "3"), lambda label: f"again-{label}", 0)
        wait(futures["1"])
        bounds, interrupted = gather_bounds(client, futures, True, messages.append)
        assert interrupted and "1" in bounds and set(bounds) <= {"1", "3"} and messages == []


def test_a_study_command_s_bounds_from_its_tasks_are_the_bounds(tmp_path):
    """The command (a fresh process: the bounds are its workers' tasks) reports for each controller the
    bound that bound_entry computes here, and ends with exit code 0 after writing everything."""
    import json
    import subprocess
    from davi.control.study import bound_entry
    cmd = [str(Path(sys.executable).with_name("davi-simulate")), "study", "--preset", "coarse", "--engine", "linear",
           "--jobs", "2", "--duration", "1", "--controllers", "1,3", "--out", str(tmp_path)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    study = json.loads((tmp_path / "study.json").read_text())
    assert (tmp_path / "rms_maps.png").stat().st_size > 0 and (tmp_path / "time_histories.png").stat().st_size > 0
    for cid in ("1", "3"):
        here = bound_entry("coarse", None, None, 1.0, None, cid)
        for key in ("optimal_rms_change_pct", "unconstrained_optimal_rms_change_pct", "optimal_max_force_n"):
            assert study["controllers"][cid][key] == pytest.approx(here[key], rel=1e-9, abs=1e-9), (cid, key)
