"""``davi-simulate`` end to end on the coarse preset (every entry point runs in CI once).

The runs are short (tone: 4 s, study: 1.5 s sweep): the outputs are checked against the saved
result files they come from and against the loop's convergence rate; the physics of the loop is
in test_loop.py.
"""
import json

import numpy as np
import pytest

from davi.control.cli import main

pytestmark = pytest.mark.slow

ACTUATORS = {"FR", "FL", "RR", "RL"}


@pytest.mark.parametrize("argv, pattern", [
    (["run", "--preset", "coarse", "--controller", "9"], "unknown controller '9': choose one of 1, 2, 3, 4, 5, 6"),
    (["run", "--preset", "coarse", "--controller", "1", "--case", "tone", "--frequency", "25"],
     "outside the tabulated secondary path"),
    (["tone", "--preset", "coarse", "--controller", "0"], "unknown controller '0'"),
])
def test_bad_input_exit_code_2(argv, pattern, tmp_path, capsys):
    assert main([*argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("davi-simulate: ") and pattern in err
    assert not list(tmp_path.glob("*.npz"))


def test_study_unknown_controller_fails_before_running(tmp_path, capsys):
    argv = ["study", "--preset", "coarse", "--controllers", "1,8", "--duration", "0.4", "--jobs", "1",
            "--out", str(tmp_path)]
    assert main(argv) == 2
    assert "unknown controller '8'" in capsys.readouterr().err
    assert not list(tmp_path.glob("*.npz"))


def test_bad_control_file_exit_code_2(tmp_path, capsys):
    bad = tmp_path / "control.toml"
    from davi.model.paths import data_dir
    bad.write_text((data_dir() / "control.toml").read_text().replace("leak = 0.999999", "leak = 2.0"))
    assert main(["run", "--preset", "coarse", "--controller", "1", "--control", str(bad), "--out", str(tmp_path)]) == 2
    assert f"{bad}: fxlms.leak = 2.0 is outside the allowed range (0, 1]" in capsys.readouterr().err


def test_tone(tmp_path, capsys):
    out = tmp_path / "tone"
    extra = tmp_path / "elsewhere" / "figures.json"
    assert main(["tone", "--preset", "coarse", "--switch-on", "1", "--duration", "4", "--out", str(out),
                 "--json", str(extra)]) == 0
    text = capsys.readouterr().out
    assert "controller_1: completed" in text and "attenuation" in text and "convergence" in text
    assert (out / "tone.png").stat().st_size > 10_000
    assert (out / "controller_1.npz").exists()
    figs = json.loads((out / "tone.json").read_text())
    assert json.loads(extra.read_text()) == figs
    print(f"tone CLI: attenuation {figs['attenuation_db']} dB, -20 dB after {figs['time_to_20db_s']} s (bΩ), "
          f"{figs['time_to_20db_raw_s']} s (raw)")
    assert {"attenuation_db", "time_to_20db_s", "time_to_20db_raw_s", "weights_settling_time_s", "channels",
            "force_amplitude_n"} <= set(figs)
    assert "convergence_time_s" not in figs
    assert figs["channels"] == ["pilot_seat:z", "copilot_seat:z"]
    assert len(figs["attenuation_db"]) == 2
    # 3 s of control at the shipped tau = 12 periods: the seats are already quieter (about -10 dB)
    # tau = 16 periods: the fast mode decays ~6 dB/s (test_loop), measured -23 dB after 3 s of control
    assert max(figs["attenuation_db"]) < -15.0
    # the convergence time is the run length here (the level is still falling); the weights settle
    # (within 10 % of their final value) before the end: measured 2.3 s of the 3 s
    assert 0.5 < figs["weights_settling_time_s"] < 2.8
    assert set(figs["force_amplitude_n"]) == ACTUATORS


def test_study(tmp_path):
    out = tmp_path / "study"
    argv = ["study", "--preset", "coarse", "--duration", "1.5", "--controllers", "1,3", "--jobs", "2",
            "--out", str(out)]
    assert main(argv) == 0
    study = json.loads((out / "study.json").read_text())
    assert set(study["controllers"]) == {"passive", "1", "3"}
    assert study["algorithm"] == {"1": "estimator", "3": "estimator"}          # the shipped law, named
    assert study["controllers"]["passive"]["status"] == "completed"
    zones = {"cockpit", "cabin", "global"}
    assert set(study["controllers"]["passive"]["rms_m_s2"]) == zones
    for cid, sensors in (("1", ["pilot_seat:z", "copilot_seat:z"]),
                         ("3", ["fitting_FR:z", "fitting_FL:z", "fitting_RR:z", "fitting_RL:z"])):
        entry = study["controllers"][cid]
        assert entry["status"] == "completed"
        assert entry["error_sensors"] == sensors
        assert set(entry["rms_change_pct"]) == zones
        assert set(entry["optimal_rms_change_pct"]) == zones
        for key in ("max_force_n", "power_w", "voltage_v", "current_a", "saturation_fraction", "stop_hits",
                    "peak_stroke_m"):
            assert set(entry[key]) == ACTUATORS, key
            assert all(v >= 0 for v in entry[key].values()), key
        # the optimum of a controller with E <= R cancels its own error sensors at every bΩ: it is a reduction
        assert entry["optimal_rms_change_pct"]["global"] < 0
        assert entry["reference"] == "tachometer" and entry["harmonics"] == [1]
        # per harmonic: the load has no 2bΩ, so harmonic 2 is null; harmonic 1's bound (force limit, leak)
        # is a reduction (it minimises the controller's own cost, so a zone may come out either side of
        # the unconstrained bound)
        for key in ("harmonic_rms_change_pct", "optimal_harmonic_rms_change_pct"):
            assert set(entry[key]) == {"1", "2"} and entry[key]["2"] is None, key
            assert set(entry[key]["1"]) == zones, key
        assert entry["optimal_harmonic_rms_change_pct"]["1"]["global"] < 0
    for name in ("rms_maps.png", "time_histories.png", "passive.npz", "controller_1.npz", "controller_3.npz"):
        assert (out / name).stat().st_size > 0, name
    timing = study["timing_s"]          # where the command's time went (benchmarks/bench_engines.py reports it)
    assert {"cluster_start", "plant", "runs", "bounds", "tables", "figures", "total"} <= set(timing["wall"])
    assert sum(v for k, v in timing["wall"].items() if k != "total") <= timing["wall"]["total"] + 1e-6
    assert timing["cpu"]["run_tasks"] > 0 and timing["cpu"]["bound_tasks"] > 0
    # the tables are the result files' figures: recompute them from the saved runs
    from davi.control.config import load_control
    from davi.model.results import SimulationResult
    runs = {k: SimulationResult.load(out / f"{k}.npz") for k in ("passive", "controller_1", "controller_3")}
    cabin = ["deck_1", "deck_2", "deck_3", "deck_4", "deck_5", "deck_6", "deck_7", "deck_8", "frame6_right", "frame6_left"]
    for label, key in (("passive", "passive"), ("controller_1", "1"), ("controller_3", "3")):
        res = runs[label]
        idx = [res.sensor_names.index(p) for p in cabin]
        # compact files: the statistics over every solver step are stored, the histories thinned to 250 Hz
        exact = np.sqrt(np.mean(res.stat("mean_square", "sensor_acc")[idx]) * 3)
        assert study["controllers"][key]["rms_m_s2"]["cabin"] == pytest.approx(exact, rel=1e-9)
        a = res.sensor_acc[:, idx, :]
        assert study["controllers"][key]["rms_m_s2"]["cabin"] == pytest.approx(np.sqrt(np.mean(a ** 2) * 3), rel=1e-2)
        assert res.meta["parameters_hash"] == study["parameters_hash"]       # same parameters, same code
        assert res.meta["code_version"] == study["code_version"]
    passive = study["controllers"]["passive"]["rms_m_s2"]
    limit = load_control().fxlms.force_limit
    for key in ("1", "3"):
        entry, res = study["controllers"][key], runs[f"controller_{key}"]
        for zone in zones:
            assert entry["rms_change_pct"][zone] == pytest.approx(100 * (entry["rms_m_s2"][zone] / passive[zone] - 1))
        forces = res.stat("abs_max", "actuator_force")
        assert [entry["max_force_n"][a] for a in ("FR", "FL", "RR", "RL")] == pytest.approx(forces.tolist())
        assert np.all(np.abs(res.actuator_force).max(axis=0) <= forces * (1 + 1e-6))   # thinned samples: below
        assert forces.max() <= limit * (1 + 1e-9) and forces.max() > 1.0          # on, within the limit
    assert study["code_version"]["package"] and len(study["parameters_hash"]) == 16


def test_algorithm_flag_and_partial_override_files(tmp_path, capsys):
    """--algorithm sets the law over the files' keys; --control and --params are partial overrides
    (a [controller_3] table alone; the old [fxlms] algorithm key and a plant table in --params)."""
    from davi.model.results import SimulationResult
    control = tmp_path / "control.toml"
    control.write_text('[controller_3]\nlabel = "fittings"\nalgorithm = "observer"\n')
    params = tmp_path / "params.toml"
    params.write_text('[fxlms]\nalgorithm = "fxlms"\nforce_limit = 300.0\n\n[flight]\nload_factor = 1.0\n')
    base = ["run", "--preset", "coarse", "--controller", "3", "--engine", "linear", "--stop-at", "0.3",
            "--control", str(control), "--params", str(params)]
    assert main([*base, "--out", str(tmp_path / "files")]) == 0
    assert "controller_3: law: observer" in capsys.readouterr().out
    res = SimulationResult.load(tmp_path / "files" / "controller_3.npz")
    assert res.meta["algorithm"] == "observer" and res.meta["controller_label"] == "fittings"
    assert main([*base, "--algorithm", "fxlms", "--out", str(tmp_path / "flag")]) == 0
    assert "controller_3: law: fxlms" in capsys.readouterr().out
    assert SimulationResult.load(tmp_path / "flag" / "controller_3.npz").meta["algorithm"] == "fxlms"
    out = tmp_path / "tone"
    assert main(["tone", "--preset", "coarse", "--engine", "linear", "--switch-on", "1", "--duration", "2.5",
                 "--algorithm", "observer", "--out", str(out)]) == 0
    assert json.loads((out / "tone.json").read_text())["algorithm"] == "observer"
    bad = tmp_path / "bad.toml"
    bad.write_text("[estimator]\ngain = 1.5\n")
    assert main([*base[:-4], "--control", str(bad), "--out", str(tmp_path)]) == 2
    assert f"{bad}: estimator.gain = 1.5 is outside the allowed range (0, 1]" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main([*base, "--algorithm", "pid", "--out", str(tmp_path)])
