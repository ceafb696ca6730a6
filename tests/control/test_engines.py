"""The linear engine against the Exudyn engine on the coarse plant: study figures, outputs, bad input.

The study is shortened to a 5 s sweep 15 -> 19 Hz (the full 10 s one costs minutes with Exudyn);
with the study's switch-on at t = 0 the controllers still change the zone RMS by tens of percent,
so a wrong sign, delay or gain in the linear engine's actuator path shows as far more than 2 points.
Not shorter: the estimator's first fit (its first period) sees the Exudyn integrator's start-up
transient, which the linear engine has not; over a 2.5 s sweep that start weighs 3 points of
controller 3's figure (measured), over 5 s 0.9.
"""
import numpy as np
import pytest

from davi.control.config import CONTROLLER_IDS, load_control
from davi.control.metrics import rms_change_pct, zone_points, zone_rms
from davi.control.runs import RunSpec, run_one
from davi.control.study import study_specs
from davi.model.results import SimulationResult
from davi.model.simulate import simulate

pytestmark = pytest.mark.slow

DURATION = 5.0
ZONES = ("cockpit", "cabin", "global")


@pytest.fixture(scope="module")
def study_runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("engines")
    runs = {}
    for engine in ("linear", "exudyn"):
        for spec in study_specs(out / engine, "coarse", controllers=CONTROLLER_IDS, duration=DURATION,
                                progress=False, engine=engine, store="full"):
            info = run_one(spec)
            assert info["status"] == "completed", info
            runs[engine, spec.label] = SimulationResult.load(info["path"])
    return runs


def figures(runs, engine):
    zones = zone_points(load_control().zones, runs[engine, "passive"].sensor_names)
    passive = zone_rms(runs[engine, "passive"], zones)
    return {cid: rms_change_pct(zone_rms(runs[engine, f"controller_{cid}"], zones), passive) for cid in CONTROLLER_IDS}


def test_study_figures_agree_within_two_points(study_runs, record_property):
    lin, exu = figures(study_runs, "linear"), figures(study_runs, "exudyn")
    record_property("linear", lin)
    record_property("exudyn", exu)
    for cid in CONTROLLER_IDS:
        print(f"controller {cid}: " + ", ".join(f"{z} {lin[cid][z]:+6.2f} (exudyn {exu[cid][z]:+6.2f})" for z in ZONES))
    assert max(abs(v) for f in exu.values() for v in f.values()) > 15.0     # the controllers act in this run
    for cid in CONTROLLER_IDS:
        for z in ZONES:
            assert abs(lin[cid][z] - exu[cid][z]) < 2.0, (cid, z, lin[cid][z], exu[cid][z])


def test_results_carry_the_engine_and_every_output(study_runs):
    a, b = study_runs["linear", "controller_3"], study_runs["exudyn", "controller_3"]
    assert (a.meta["engine"], b.meta["engine"]) == ("linear", "exudyn")
    assert a.meta["hold"] == {"hub_load": "foh", "actuator": "foh"} and a.meta["warnings"] == []
    for name in ("time", "sensor_acc", "strut_force", "actuator_velocity", "actuator_force", "error_signals",
                 "q", "qdd_second_moment", "current", "voltage", "hub_load"):
        assert getattr(a, name).shape == getattr(b, name).shape, name
    assert a.sensor_names == b.sensor_names and a.error_sensor_names == b.error_sensor_names
    last = a.time > DURATION - 1.0
    for name in ("strut_force", "actuator_velocity", "voltage"):
        x, y = getattr(a, name)[last], getattr(b, name)[last]
        assert np.sqrt(np.mean((x - y) ** 2)) < 0.05 * np.sqrt(np.mean(y ** 2)), name
    s, t = a.qdd_second_moment, b.qdd_second_moment
    assert np.abs(s - t).max() < 0.05 * np.abs(t).max()
    # the error signals are the outputs at the time they were read, in the linear engine too, plus the
    # measurement noise of that time index (model/faults.py, rebuilt from meta["noise"])
    from davi.model.faults import Measurement, Noise, RunFaults
    n = a.meta["noise"]
    run = RunFaults(Noise(n["accelerometer_rms_m_s2"], n["strut_force_rms_n"], n["seed"][0]), run_seed=n["seed"][1])
    noise = Measurement(run, a.error_sensor_names, a.time[1] - a.time[0], a.sensor_names).table(0, len(a.time))[0]
    assert n["acting"] and np.abs(noise).max() > 0.0
    i = a.sensor_names.index("fitting_FR")
    assert np.allclose(a.error_signals[:, 0], a.sensor_acc[:, i, 2] + noise[:, 0], rtol=0.0,
                       atol=1e-9 * np.abs(a.sensor_acc).max())


def test_large_motion_is_flagged(coarse_plant):
    """A 1 MN m hub yaw moment turns the free aircraft by degrees: the linear result says so."""
    import dataclasses
    s = coarse_plant.scenario
    load = dataclasses.replace(s.rotor_load, amplitudes=(0.0,) * 5 + (1e6,), case="tone", tone_hz=17.0, duration=1.0)
    plant = dataclasses.replace(coarse_plant, scenario=dataclasses.replace(s, rotor_load=load))
    res = simulate(plant, None, engine="linear", progress=False)
    assert res.meta["max_rotation_rad"] > 0.01
    assert any("large motion" in w and "--engine exudyn" in w for w in res.meta["warnings"])
    quiet = simulate(coarse_plant, None, duration=1.0, engine="linear", progress=False)
    assert quiet.meta["warnings"] == [] and quiet.meta["max_rotation_rad"] < 0.01


def test_unknown_engine_is_rejected(tmp_path, coarse_plant, capsys):
    from davi.control.cli import main
    with pytest.raises(ValueError, match="unknown engine 'euler': choose one of exudyn, linear"):
        simulate(coarse_plant, None, duration=0.1, engine="euler", progress=False)
    with pytest.raises(ValueError, match="unknown engine 'ode45'"):
        run_one(RunSpec("passive", None, str(tmp_path / "p.npz"), preset="coarse", engine="ode45"))
    for cmd in ("run", "tone", "study"):
        assert main([cmd, "--preset", "coarse", "--engine", "lineaire", "--out", str(tmp_path)]) == 2
        assert "unknown engine 'lineaire'" in capsys.readouterr().err
    assert not list(tmp_path.glob("*.npz"))


def test_the_study_neither_saturates_nor_hits_a_stop(study_runs):
    """Issue 8's margins on the study (both engines): no saturation, no stop contact; the coil's peak voltage
    and current stay below half of the supply and of the current limit (measured on the 10 s coarse study:
    7.1 V of 28 V, 3.0 A of 12 A, 1.9 mm of travel against the 38 mm stop clearance)."""
    from davi.model.params import load_scenario
    s = load_scenario("coarse")
    for (engine, label), res in study_runs.items():
        assert set(res.meta["saturation_fraction"]) == {"FR", "FL", "RR", "RL"}
        assert max(res.meta["saturation_fraction"].values()) == 0.0, (engine, label)
        assert max(res.meta["stop_hits"].values()) == 0, (engine, label)
        assert max(res.meta["peak_stroke_m"].values()) < 0.1 * s.sarib.stop_clearance_m, (engine, label)
        assert np.abs(res.voltage).max() < 0.5 * s.actuator.supply_voltage_v, (engine, label)
        assert np.abs(res.current).max() < 0.5 * s.actuator.current_limit_a, (engine, label)
    for label in ("passive", "controller_5"):
        a, b = (study_runs[e, label].meta["peak_stroke_m"] for e in ("linear", "exudyn"))
        assert all(a[k] == pytest.approx(b[k], rel=0.03) for k in a), label
