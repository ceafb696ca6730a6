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


def profile_load(points, duration, **changes):
    p = dataclasses.replace(load_scenario().rotor_load, case="profile", speed_profile=tuple(map(tuple, points)),
                            duration=duration, **changes)
    assert p.check() is None
    return RotorLoad(p)


def test_profile_phase_is_continuous_through_its_corners():
    """bΩ piecewise linear (a ramp down, a hold, a ramp up, held past the end): φ(t) = 2π ∫ bΩ dt is
    continuous and its rate is bΩ on both sides of every corner. Tolerances: a step of 1 µs across a
    corner moves φ by 2π·17 Hz·1 µs ≈ 1e-4 rad, so a jump of 1e-3 rad would be seen; the central
    difference of a quadratic is exact away from the corners (1e-9 relative)."""
    points = [(0.0, 17.0), (1.0, 17.0), (2.5, 16.15), (4.0, 16.15), (5.0, 18.0)]
    load = profile_load(points, 6.0)
    eps = 1e-6
    for t, f in points:
        assert load.frequency_hz(t) == pytest.approx(f, abs=1e-12)
        left, right = load.phase_rad(t - eps), load.phase_rad(t + eps)
        assert abs(right - left - 2 * np.pi * f * 2 * eps) < 1e-6, t
    assert load.frequency_hz(7.0) == 18.0 and load.frequency_hz(-1.0) == 17.0      # held
    t = np.linspace(0.0, 6.0, 60001)
    phi = np.array([load.phase_rad(x) for x in t])
    assert phi[0] == 0.0 and np.all(np.diff(phi) > 0)
    mid = (t[1:-1] % 0.5 > 1e-3)                      # away from the corners
    rate = (phi[2:] - phi[:-2]) / (t[2:] - t[:-2]) / (2 * np.pi)
    assert rate[mid] == pytest.approx([load.frequency_hz(x) for x in t[1:-1][mid]], rel=1e-9)
    # the phase is the exact integral: trapezoidal rule over the piecewise-linear bΩ
    exact = 2 * np.pi * np.trapezoid([load.frequency_hz(x) for x in t], t)
    assert phi[-1] == pytest.approx(exact, rel=1e-9)
    assert load.frequency_range() == (16.15, 18.0)


def test_sweep_holds_past_its_duration_and_equals_its_profile():
    """The sweep is the two-point profile (0, start) -> (duration, end); past its duration bΩ holds (it
    does not extrapolate past sweep_end_hz)."""
    p = load_scenario().rotor_load
    sweep = RotorLoad(p)
    prof = profile_load([(0.0, p.sweep_start_hz), (p.duration, p.sweep_end_hz)], p.duration)
    for t in (0.0, 1.3, 7.7, p.duration, p.duration + 3.0):
        assert sweep.phase_rad(t) == pytest.approx(prof.phase_rad(t), rel=1e-12)
    assert sweep.frequency_hz(p.duration + 3.0) == p.sweep_end_hz


def test_second_harmonic_phasor_and_all_six_components():
    p = dataclasses.replace(load_scenario().rotor_load, case="profile", speed_profile=((0.0, 17.0), (2.0, 16.0)),
                            amplitudes=(1.0, 2.0, 3.0, 4.0, 5.0, 6.0), phases_deg=(10.0, 20.0, 30.0, 40.0, 50.0, 60.0),
                            amplitudes_2=(6.0, 5.0, 4.0, 3.0, 2.0, 1.0), phases_2_deg=(5.0,) * 6, ramp_time=0.0)
    load = RotorLoad(p)
    for t in (0.3, 1.234, 2.5):
        phi = load.phase_rad(t)
        expected = np.real(load.harmonic_phasor(1) * np.exp(1j * phi) + load.harmonic_phasor(2) * np.exp(2j * phi))
        assert np.allclose(load.hub_load(t), expected)
    with pytest.raises(ValueError, match=r"harmonics \[1, 2\] of bΩ, not 3"):
        load.harmonic_phasor(3)


@pytest.mark.parametrize("profile, pattern", [
    ("[[0.0, 17.0], [2.0, 16.0], [2.0, 15.0]]", r"speed_profile times must increase: point 2 at t = 2 s follows "
                                                r"t = 2 s \(allowed: t\[2\] > 2 s\)"),
    ("[[0.0, 17.0], [3.0, 16.0], [1.0, 15.0]]", r"point 2 at t = 1 s follows t = 3 s"),
    ("[[0.0, 17.0], [1.0, 50.0]]", r"rotor_load\.speed_profile\[1\]\[1\] = 50\.0 is outside the allowed range "
                                   r"\[1, 40\] Hz"),
    ("[]", r"rotor_load\.speed_profile must be a list of at least 1 \[s, Hz\] pairs"),
    ("[[0.0, 17.0, 3.0]]", r"rotor_load\.speed_profile must be a list of at least 1"),
])
def test_bad_profile_names_file_and_key(tmp_path, profile, pattern):
    from davi.model.params_base import ParameterError
    path = tmp_path / "case.toml"
    path.write_text(f'[rotor_load]\ncase = "profile"\nspeed_profile = {profile}\nduration = 5.0\n')
    with pytest.raises(ParameterError, match=pattern) as err:
        load_scenario(overrides=path)
    assert str(path) in str(err.value)


def test_profile_duration_defaults_to_its_last_time(tmp_path):
    path = tmp_path / "case.toml"
    path.write_text('[rotor_load]\ncase = "profile"\nspeed_profile = [[0.0, 17.0], [7.5, 16.0]]\n')
    assert load_scenario(overrides=path).rotor_load.duration == 7.5
    path.write_text('[rotor_load]\ncase = "profile"\nspeed_profile = [[0.0, 17.0], [7.5, 16.0]]\nduration = 9.0\n')
    assert load_scenario(overrides=path).rotor_load.duration == 9.0


def test_case_library_loads():
    """Every named flight case in data/cases/ is a valid override with its bΩ inside the study band."""
    from davi.model.paths import data_dir
    cases = sorted((data_dir() / "cases").glob("*.toml"))
    assert {c.stem for c in cases} >= {"nr_transition", "cruise", "two_per_rev_transition"}
    for case in cases:
        assert case.read_text().startswith("# Flight case"), case       # says where its numbers come from
        s = load_scenario("coarse", case)
        lo, hi = RotorLoad(s.rotor_load).frequency_range()
        assert 15.0 <= lo <= hi <= 19.0, case
