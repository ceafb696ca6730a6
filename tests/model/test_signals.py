"""Pure-numpy parts of the plant: rotor load and phase, voice-coil inverse dynamics, result files."""
import dataclasses

import numpy as np
import pytest

from davi.model.actuator import coil_signals, coil_summary
from davi.model.loads import RotorLoad
from davi.model.params import load_scenario
from davi.model.results import SimulationResult


def test_sweep_phase_is_continuous_and_its_rate_is_the_frequency():
    load = RotorLoad(load_scenario().rotor_load)         # 15 -> 19 Hz in 10 s
    t = np.linspace(0.0, 10.0, 200001)
    phi = np.array([load.phase_rad(x) for x in t[::1000]])
    rate = np.gradient(phi, t[::1000]) / (2 * np.pi)
    assert rate[1:-1] == pytest.approx([load.frequency_hz(x) for x in t[::1000][1:-1]], rel=1e-6)
    assert load.frequency_hz(0.0) == 15.0 and load.frequency_hz(10.0) == pytest.approx(19.0)
    # 8 kN vertical after the fade-in, nothing on the other axes
    f = np.array([load.hub_load(x) for x in np.linspace(1.0, 2.0, 2001)])
    assert np.abs(f[:, 2]).max() == pytest.approx(8000.0, rel=1e-4)
    assert np.allclose(f[:, [0, 1, 3, 4, 5]], 0.0)
    assert load.hub_load(0.0)[2] == 0.0                   # faded in from zero


def test_harmonic_phasor_reproduces_the_load():
    p = dataclasses.replace(load_scenario().rotor_load, case="tone", amplitudes=(1.0, 2.0, 3.0, 4.0, 5.0, 6.0),
                            phases_deg=(10.0, 20.0, 30.0, 40.0, 50.0, 60.0), ramp_time=0.0)
    load = RotorLoad(p)
    for t in (0.3, 1.234):
        assert np.allclose(load.hub_load(t), np.real(load.harmonic_phasor() * np.exp(1j * load.phase_rad(t))))


def test_voice_coil_electrics_against_phasor_solution():
    """U = L dI/dt + R I + K_s v for a 17 Hz tone: compare with U = (R + jωL) I + K_s V."""
    act = load_scenario().actuator
    w = 2 * np.pi * 17.0
    t = np.linspace(0.0, 1.0, 20001)
    force = 100.0 * np.cos(w * t)[:, None]
    vel = 0.01 * np.cos(w * t + 0.7)[:, None]
    s = coil_signals(act, t, force, vel)
    i_amp = 100.0 / act.force_constant
    u = (act.resistance + 1j * w * act.inductance) * i_amp + act.back_emf_constant * 0.01 * np.exp(0.7j)
    assert np.allclose(s.current[:, 0], force[:, 0] / act.force_constant)
    inner = slice(10, -10)
    assert np.allclose(s.voltage[inner, 0], np.real(u * np.exp(1j * w * t))[inner], atol=1e-4 * abs(u))
    summary = coil_summary(act, s)
    assert summary["current_a"][0] == pytest.approx(i_amp, rel=1e-6)
    assert summary["power_w"][0] == pytest.approx(act.resistance * i_amp ** 2, rel=1e-6)
    # mean electrical power = Joule losses + mechanical work done through the back EMF
    mech = 0.5 * act.back_emf_constant * 0.01 * i_amp * np.cos(0.7)
    assert summary["mean_power_w"][0] == pytest.approx(0.5 * act.resistance * i_amp ** 2 + mech, rel=2e-3)


def _result(n_t=50, n=7):
    rng = np.random.default_rng(0)
    z = lambda *s: rng.standard_normal(s)
    return SimulationResult(
        time=np.linspace(0, 1, n_t), sensor_names=["a", "b"], sensor_acc=z(n_t, 2, 3), actuator_names=["FR", "FL", "RR", "RL"],
        actuator_force=z(n_t, 4), actuator_velocity=z(n_t, 4), strut_force=z(n_t, 4), current=z(n_t, 4),
        voltage=z(n_t, 4), power=z(n_t, 4), hub_load=z(n_t, 6), frequency_hz=z(n_t), phase=z(n_t),
        error_sensor_names=["a:z"], error_signals=z(n_t, 1), q=z(n_t, n).astype(np.float32),
        qdd_second_moment=np.eye(n), meta={"label": "x", "status": "completed"})


def test_result_round_trip(tmp_path):
    res = _result()
    path = res.save(tmp_path / "run", store="full")
    assert path.name == "run.npz" and [p.name for p in tmp_path.iterdir()] == ["run.npz"]
    back = SimulationResult.load(path)
    assert back.meta == {**res.meta, "store": "full", "stored_step_s": res.time[1] - res.time[0]}
    assert back.sensor_names == ["a", "b"]
    assert np.array_equal(back.sensor_acc, res.sensor_acc) and np.array_equal(back.q, res.q)


@pytest.mark.parametrize("failure", [KeyboardInterrupt, OSError])
def test_result_write_is_atomic(tmp_path, monkeypatch, failure):
    """A write interrupted half-way (a signal, a full disk) keeps the previous file intact and
    readable, and leaves no temporary file."""
    old = _result()
    path = old.save(tmp_path / "run")
    for name in ("savez", "savez_compressed"):          # the full and the compact (default) writers
        def half_then_fail(fh, *args, real=getattr(np, name), **kwargs):
            real(fh, *args, **kwargs)
            fh.seek(fh.tell() // 2)
            fh.truncate()
            raise failure("interrupted in the middle of the write")
        monkeypatch.setattr(np, name, half_then_fail)
    new = _result(n_t=80)
    with pytest.raises(failure):
        new.save(path)
    monkeypatch.undo()
    assert [p.name for p in tmp_path.iterdir()] == ["run.npz"]
    back = SimulationResult.load(path)
    assert len(back.time) == 50 and np.array_equal(back.q, old.q)


def test_truncated_result_gives_clear_error(tmp_path):
    path = _result().save(tmp_path / "run")
    path.write_bytes(path.read_bytes()[:500])
    with pytest.raises(ValueError, match="run.npz: not a readable davi result"):
        SimulationResult.load(path)
