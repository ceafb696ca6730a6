"""Faults, events and measurement noise (model/faults.py, model/mass_event.py) on the coarse plant, linear
engine: each fault kind, the mass event against the changed aircraft run from the start, the noise the
same on the single-step, block and stretch paths, bad input and layered files."""
import dataclasses

import numpy as np
import pytest

from davi.control.runs import RunSpec, linear_engine_of, run_one, scenario_for
from davi.model.faults import load_faults
from davi.model.params import load_scenario
from davi.model.params_base import ParameterError
from davi.model.results import SimulationResult

NOISE = 0.005                # data/sensors.toml noise.accelerometer_rms_m_s2


def _params(tmp_path, text: str, name: str = "run.toml") -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def _run(tmp_path, params, controller="3", duration=3.0, frequency=17.0, engine="linear", label=None):
    label = label or ("passive" if controller is None else f"controller_{controller}")
    spec = RunSpec(label, controller, str(tmp_path / f"{label}.npz"), "coarse", params, case="tone", tone_hz=frequency,
                   duration=duration, progress=False, store="full", engine=engine)
    info = run_one(spec)
    return SimulationResult.load(info["path"]), info


def _fault(kind, target, at_s, **extra):
    keys = "".join(f"{k} = {v!r}\n".replace("'", '"') for k, v in extra.items())
    return f'[[faults]]\nkind = "{kind}"\ntarget = "{target}"\nat_s = {at_s}\n{keys}\n'


def _true(res, channel):
    """The true value of an accelerometer channel "point" (z) on the result's grid."""
    return res.sensor_acc[:, res.sensor_names.index(channel), 2]


def test_default_noise_is_what_the_controller_reads(tmp_path):
    """The error signals are the true channels plus white noise of the documented rms; the zones not."""
    res, _ = _run(tmp_path, None, controller="1", duration=2.0)
    for i, ch in enumerate(res.error_sensor_names):
        noise = res.error_signals[:, i] - _true(res, ch.partition(":")[0])
        assert abs(noise.std() / NOISE - 1.0) < 0.05, (ch, noise.std())
        assert abs(noise.mean()) < 4 * NOISE / np.sqrt(len(noise))
    assert res.meta["noise"]["acting"] and res.meta["faults"] == [] and res.meta["events"] == []


def _three_paths(tmp_path, monkeypatch, params, duration=2.0):
    """The estimator's run (controller 3) of ``params`` by single steps, by the Python blocks (no
    stretches) and by the compiled stretches: the three results and the share of the last run's steps
    taken in stretches."""
    from davi.control.laws.estimator.controller import EstimatorController
    from davi.model.step_logic import StepLogic
    spec = RunSpec("x", "3", "", "coarse", params, case="tone", tone_hz=17.0, duration=duration, engine="linear")
    engine = linear_engine_of(scenario_for(spec))
    original, steps = StepLogic.stretch, []

    def counted(self, *args):
        out = original(self, *args)
        steps.append(0 if out is None else out.steps)
        return out

    monkeypatch.setattr(StepLogic, "stretch", counted)
    out = []
    for path in ("single", "blocks", "stretches"):
        with monkeypatch.context() as m:
            m.setattr(engine, "block_steps", path != "single")
            if path == "blocks":
                m.setattr(EstimatorController, "stretches", lambda self, plant: None)
            steps.clear()
            out.append(_run(tmp_path, params, duration=duration, label=path)[0])
    return out, sum(steps) / (len(out[2].time) - 1)


def _assert_same_run(runs):
    """The same readings and forces to round-off (the true channels differ by the paths' round-off,
    tests/control/test_block_steps.py, the noise and faults not)."""
    ref = runs[0]
    for other in runs[1:]:
        assert other.meta["status"] == ref.meta["status"] == "completed"
        for key in ("error_signals", "actuator_force", "sensor_acc"):
            x, y = getattr(ref, key), getattr(other, key)
            assert np.abs(x - y).max() <= 1e-9 * np.abs(x).max(), key


def test_noise_same_on_single_steps_blocks_and_stretches(tmp_path, monkeypatch):
    """The default noise and a noisy sensor from 1.2 s: the same run whether the engine takes the steps
    one by one, in blocks or in the estimator's compiled stretches (which take most of them)."""
    params = _params(tmp_path, _fault("sensor", "fitting_FL", 1.2, mode="noise", rms=0.05))
    runs, share = _three_paths(tmp_path, monkeypatch, params)
    _assert_same_run(runs)
    assert share > 0.7, share


def test_dead_sensor_and_coil_same_on_single_steps_blocks_and_stretches(tmp_path, monkeypatch):
    """A sensor dead from 0.9 s and a coil from 1.3 s (both inside the stretches' runs of blocks): the same
    run by all three paths, the dead channel 0 and the dead coil without force in each."""
    params = _params(tmp_path, _fault("sensor", "fitting_FR", 0.9) + _fault("actuator", "RL", 1.3))
    runs, share = _three_paths(tmp_path, monkeypatch, params)
    _assert_same_run(runs)
    assert share > 0.7, share
    for res in runs:
        i = [c.partition(":")[0] for c in res.error_sensor_names].index("fitting_FR")
        assert np.all(res.error_signals[res.time >= 0.9 + 5e-4, i] == 0.0)
        assert np.all(res.actuator_force[res.time >= 1.3 + 1e-9, 3] == 0.0)
        assert np.abs(res.actuator_force[res.time < 1.3, 3]).max() > 1.0


def test_noise_per_time_index_to_the_bit(coarse_scenario):
    """The readings of a time index are the same numbers to the bit however the samples are asked for
    (one call, single samples, blocks of 16 across the chunks' edges)."""
    from davi.model.faults import CHUNK, Fault, Measurement, load_faults
    run = load_faults([], 10.0, [], coarse_scenario.fuselage, run_seed=3)
    run = dataclasses.replace(run, faults=(Fault("sensor", "pilot_seat", 2.0, "noise", 0.1),
                                           Fault("sensor", "strut_FR", 3.0)))
    channels, sensors = ["pilot_seat:z", "strut_FR", "copilot_seat:x"], ["pilot_seat", "copilot_seat"]
    n = CHUNK + 1000
    whole = Measurement(run, channels, 1e-3, sensors).read(0, np.zeros((n, 3)))
    single = Measurement(run, channels, 1e-3, sensors)
    blocks = Measurement(run, channels, 1e-3, sensors)
    assert np.array_equal(whole, np.array([single.read(i, np.zeros(3)) for i in range(n)]))
    assert np.array_equal(whole, np.vstack([blocks.read(i, np.zeros((min(16, n - i), 3))) for i in range(0, n, 16)]))
    assert np.all(whole[3000:, 1] == 0.0) and np.all(whole[:3000, 1] != 0.0)
    assert abs(whole[:2000, 0].std() / NOISE - 1) < 0.1 and abs(whole[2000:, 0].std() / np.hypot(NOISE, 0.1) - 1) < 0.1
    assert abs(whole[:3000, 1].std() / 2.0 - 1) < 0.1          # strut channel: strut_force_rms_n
    other = Measurement(run, channels[:1], 1e-3, sensors).read(0, np.zeros((n, 1)))
    assert np.array_equal(other[:, 0], whole[:, 0])            # a channel's noise is its own


def test_dead_sensor_reads_zero(tmp_path):
    params = _params(tmp_path, _fault("sensor", "fitting_FR", 1.5))
    res, info = _run(tmp_path, params)
    assert info["status"] == "completed"
    i = [c.partition(":")[0] for c in res.error_sensor_names].index("fitting_FR")
    after, before = res.time >= 1.5 + 5e-4, res.time < 1.5 - 5e-4     # the reading at 1.5 s is interpolated
    assert np.all(res.error_signals[after, i] == 0.0)
    assert np.all(res.error_signals[before, i] != 0.0)
    assert np.abs(_true(res, "fitting_FR")[after]).max() > 2 * NOISE       # the zone still reports its motion
    assert res.meta["faults"] == [{"kind": "sensor", "target": "fitting_FR", "at_s": 1.5, "mode": "dead"}]


def test_noisy_sensor_adds_its_rms(tmp_path):
    params = _params(tmp_path, _fault("sensor", "pilot_seat", 1.0, mode="noise", rms=0.05))
    res, _ = _run(tmp_path, params, controller="1")
    i = [c.partition(":")[0] for c in res.error_sensor_names].index("pilot_seat")
    noise = res.error_signals[:, i] - _true(res, "pilot_seat")
    assert abs(noise[res.time < 1.0].std() / NOISE - 1.0) < 0.06
    assert abs(noise[res.time >= 1.0].std() / np.hypot(NOISE, 0.05) - 1.0) < 0.05


def test_dead_actuator_gives_no_force(tmp_path):
    params = _params(tmp_path, _fault("actuator", "FR", 1.5))
    res, info = _run(tmp_path, params)
    assert info["status"] == "completed"
    after = res.time >= 1.5 + 1e-9
    assert np.all(res.actuator_force[after, 0] == 0.0) and np.abs(res.actuator_force[~after, 0]).max() > 1.0
    assert np.abs(res.actuator_force[after, 1:]).max() > 1.0
    assert res.meta["faults"] == [{"kind": "actuator", "target": "FR", "at_s": 1.5}]
    passive, _ = _run(tmp_path, params, controller=None)
    assert passive.meta["faults"] == []


def _tone(res, a, b, f=17.0):
    """(points x 3) complex amplitude of the accelerations at f over [a, b)."""
    w = (res.time >= a) & (res.time < b)
    e = np.exp(-2j * np.pi * f * res.time[w])
    return 2 * np.einsum("t,tpk->pk", e, res.sensor_acc[w]) / w.sum()


MASS = '[[events]]\nkind = "mass"\nzone = "cabin"\ndelta_kg = -1000.0\nat_s = 2.0\n'


def test_mass_event_passive_matches_the_changed_aircraft(tmp_path):
    """A passive run with cabin -1000 kg at 2 s: bounded, its 17 Hz response 4-6 s after the event
    within 2 % of the changed aircraft's run from the start (the nominal one differs by ~80 %), the
    state continuous, the rigid drift reported and small (the trim brings the aircraft back to rest)."""
    from davi.control.runs import event_changes, linear_model_of, run_faults
    from davi.model.simulate import simulate
    res, info = _run(tmp_path, _params(tmp_path, MASS), controller=None, duration=8.0)
    assert info["status"] == "completed"
    spec = RunSpec("ref", None, "", "coarse", _params(tmp_path, MASS, "m.toml"), case="tone", tone_hz=17.0,
                   duration=8.0, progress=False, engine="linear")
    scenario = scenario_for(spec)
    model, lp = linear_model_of(scenario)
    changed = event_changes(spec, scenario, lp, run_faults(spec, scenario, model.sensors))[0].plant.lp
    changed = dataclasses.replace(model, lp=dataclasses.replace(changed, B_hub=lp.B_hub))
    ref, nominal = simulate(changed, None, engine="linear"), simulate(model, None, engine="linear")
    x, y, z = (_tone(r, 6.0, 8.0) for r in (res, ref, nominal))
    assert np.abs(x - y).max() / np.abs(y).max() < 0.02
    assert np.abs(z - y).max() / np.abs(y).max() > 0.3
    k = int(np.argmin(np.abs(res.time - 2.0)))
    step = np.abs(res.q[k] - res.q[k - 1]).max()
    assert step < 2 * np.abs(np.diff(res.q[k - 20:k], axis=0)).max()
    ev = res.meta["events"][0]
    assert (ev["kind"], ev["zone"], ev["delta_kg"], ev["at_s"]) == ("mass", "cabin", -1000.0, 2.0)
    drift = np.subtract(ev["rigid_at_end"], ev["rigid_at_change"])
    assert np.abs(drift[:3]).max() < 0.01 and np.abs(drift[3:]).max() < 1e-3     # m, rad over 6 s


def test_mass_event_controlled_run(tmp_path):
    res, info = _run(tmp_path, _params(tmp_path, MASS), duration=4.0)
    assert info["status"] == "completed" and res.meta["events"][0]["at_s"] == 2.0
    assert np.isfinite(res.sensor_acc).all()


def test_exudyn_refuses_a_mass_event(tmp_path):
    with pytest.raises(ParameterError, match=r"events\[1\]\.kind.*--engine linear"):
        _run(tmp_path, _params(tmp_path, MASS), engine="exudyn")


@pytest.mark.parametrize("text, key", [
    (_fault("rotor", "FR", 1.0), r"faults\[1\]\.kind = 'rotor': one of actuator, sensor"),
    (_fault("actuator", "XX", 1.0), r"faults\[1\]\.target = 'XX': one of FR, FL, RR, RL"),
    (_fault("sensor", "nowhere", 1.0), r"faults\[1\]\.target = 'nowhere': a channel"),
    (_fault("sensor", "fitting_FR", 1.0, mode="loud"), r"faults\[1\]\.mode = 'loud': one of dead, noise"),
    (_fault("sensor", "fitting_FR", 1.0, mode="noise"), r"faults\[1\]\.rms is missing"),
    (_fault("sensor", "fitting_FR", 1.0, mode="noise", rms=-1.0), r"faults\[1\]\.rms = -1.0: allowed"),
    (_fault("actuator", "FR", 9.0), r"faults\[1\]\.at_s = 9.0: allowed a number in \[0, 3\] s"),
    (MASS.replace("cabin", "hold"), r"events\[1\]\.zone = 'hold': one of cockpit"),
    (MASS.replace("-1000.0", "-1e6"), r"events\[1\]\.delta_kg = -1000000.0: allowed"),
    ('[noise]\nseed = -1\n', r"noise\.seed = -1"),
])
def test_bad_input_names_file_key_and_allowed(tmp_path, coarse_scenario, text, key):
    path = _params(tmp_path, text)
    sensors = ["fitting_FR", "pilot_seat"]
    with pytest.raises(ParameterError, match=key) as exc:
        load_faults([path], 3.0, sensors, coarse_scenario.fuselage)
    assert path in str(exc.value)


def test_layered_files_append_and_the_scenario_loader_allows_them(tmp_path, coarse_scenario):
    first = _params(tmp_path, _fault("actuator", "FR", 1.0) + MASS, "a.toml")
    second = _params(tmp_path, _fault("sensor", "fitting_FR", 2.0) + _fault("actuator", "RL", 9.0), "b.toml")
    with pytest.raises(ParameterError, match=r"b\.toml: faults\[3\]\.at_s"):
        load_faults([first, second], 3.0, ["fitting_FR"], coarse_scenario.fuselage)
    second = _params(tmp_path, _fault("sensor", "fitting_FR", 2.0) + "[noise]\nstrut_force_rms_n = 0.5\n", "b.toml")
    run = load_faults([first, second], 3.0, ["fitting_FR"], coarse_scenario.fuselage)
    assert [(f.kind, f.target) for f in run.faults] == [("actuator", "FR"), ("sensor", "fitting_FR")]
    assert [e.zone for e in run.events] == ["cabin"] and run.noise.strut_force_rms_n == 0.5
    assert run.noise.accelerometer_rms_m_s2 == NOISE
    assert load_scenario("coarse", second).preset == "coarse"
