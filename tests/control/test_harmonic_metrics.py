"""Per-harmonic metrics of study.json: demodulated components of a run, and the controller-constrained
bound per harmonic against the unconstrained sweep bound."""
import dataclasses

import numpy as np
import pytest

from davi.control.metrics import demodulate, harmonic_zone_rms, interp_columns
from davi.model.loads import RotorLoad
from davi.model.params import load_scenario
from davi.model.results import SimulationResult


def synthetic_result(load, amps, t_end=4.0, h=5e-4, noise=0.0):
    """Accelerations Re(A_h e^{j h φ(t)}) summed over h (A_h (Ns, 3) complex), plus a 7.5 Hz ring."""
    t = np.arange(0.0, t_end + h / 2, h)
    phi = np.array([load.phase_rad(x) for x in t])
    acc = sum((a[None] * np.exp(1j * h_ * phi)[:, None, None]).real for h_, a in amps.items())
    acc = acc + noise * np.sin(2 * np.pi * 7.5 * t)[:, None, None]
    T, Ns = len(t), acc.shape[1]
    z4, z6 = np.zeros((T, 4)), np.zeros((T, 6))
    return SimulationResult(time=t, sensor_names=[f"p{i}" for i in range(Ns)], sensor_acc=acc,
                            actuator_names=["FR", "FL", "RR", "RL"], actuator_force=z4, actuator_velocity=z4,
                            strut_force=z4, current=z4, voltage=z4, power=z4, hub_load=z6,
                            frequency_hz=np.array([load.frequency_hz(x) for x in t]), phase=phi,
                            error_sensor_names=[], error_signals=np.zeros((T, 0)), q=np.zeros((T, 1), np.float32),
                            qdd_second_moment=np.zeros((1, 1)))


def test_interp_columns_is_np_interp_on_each_column():
    rng = np.random.default_rng(3)
    xp = np.cumsum(rng.uniform(0.01, 1.0, 40))
    fp = rng.normal(size=(40, 5))
    x = np.concatenate([xp, rng.uniform(xp[0], xp[-1], 200), [xp[0], xp[-1]]])    # grid points, inside, ends
    expected = np.stack([np.interp(x, xp, fp[:, i]) for i in range(fp.shape[1])], axis=1)
    np.testing.assert_allclose(interp_columns(x, xp, fp), expected, rtol=0, atol=1e-13)


def test_demodulation_separates_the_harmonics_during_a_speed_change():
    """bΩ ramps 17 -> 16.15 Hz: a window of 4 periods in rotor phase separates bΩ from 2bΩ exactly (their
    product terms are whole multiples of φ): measured 4e-5 and 1.5e-4 of the amplitude (the trapezoidal
    rule in φ), 1e-3 used. A non-harmonic 7.5 Hz ring leaks only through the window's sidelobes."""
    p = dataclasses.replace(load_scenario().rotor_load, case="profile",
                            speed_profile=((0.0, 17.0), (1.0, 17.0), (3.0, 16.15)), duration=4.0)
    load = RotorLoad(p)
    rng = np.random.default_rng(0)
    amps = {1: rng.normal(size=(3, 3)) + 1j * rng.normal(size=(3, 3)),
            2: 0.5 * (rng.normal(size=(3, 3)) + 1j * rng.normal(size=(3, 3)))}
    res = synthetic_result(load, amps)
    inner = slice(1000, -1000)                         # > 2 periods from the ends
    for h, a in amps.items():
        z = demodulate(res, h)[inner]
        assert np.max(np.abs(z - a[None])) < 1e-3 * np.abs(a).max(), h
    # a 7.5 Hz ring of unit amplitude leaks through the 4-period window as 2 x (|sinc((h f - 7.5) T)| +
    # |sinc((h f + 7.5) T)|) / 2 with T = 4 / f, largest over the profile's f (measured 0.133 and 0.056)
    noisy = synthetic_result(load, amps, noise=1.0)
    f = np.linspace(16.15, 17.0, 50)
    for h, a in amps.items():
        leak = np.max(np.abs(np.sinc((h * f - 7.5) * 4 / f)) + np.abs(np.sinc((h * f + 7.5) * 4 / f)))
        err = np.max(np.abs(demodulate(noisy, h)[inner] - a[None]))
        assert 0.5 * leak < err < leak + 1e-3, h
    zones = {"all": ["p0", "p1", "p2"], "one": ["p1"]}
    rms = harmonic_zone_rms(res, zones, 1)
    assert rms["one"] == pytest.approx(np.sqrt(np.sum(np.abs(amps[1][1]) ** 2) / 2), rel=2e-3)
    assert rms["all"] == pytest.approx(np.sqrt(np.sum(np.abs(amps[1]) ** 2) / 2 / 3), rel=2e-3)


@pytest.mark.slow
def test_constrained_bound_without_constraints_is_the_sweep_bound(coarse_linear):
    """With no force limit and no effort weight, one harmonic, no fade-in, the per-harmonic bound over the
    run's times (optimal_harmonic_change) is the sweep bound over its frequencies (optimal_zone_change):
    two implementations of the same average. With the controller's limit and leak it can only be less of
    a reduction."""
    from davi.control.zone_bound import optimal_harmonic_change, optimal_zone_change
    lp = coarse_linear
    p = dataclasses.replace(load_scenario("coarse").rotor_load, ramp_time=0.0)
    load = RotorLoad(p)
    times = np.linspace(0.0, p.duration, 41)
    freq = np.array([load.frequency_hz(t) for t in times])
    channels = ["pilot_seat:z", "copilot_seat:z", "deck_3:z"]
    zones = {"cockpit": ["pilot_seat", "copilot_seat"], "cabin": ["deck_1", "deck_3"], "global": list(lp.sensor_names)}
    ref = optimal_zone_change(lp, channels, zones, load.harmonic_phasor(1), freq)
    got = optimal_harmonic_change(lp, channels, zones, load, times)
    assert got["harmonic_rms_change_pct"]["2"] is None
    for z in zones:
        assert got["harmonic_rms_change_pct"]["1"][z] == pytest.approx(ref["rms_change_pct"][z], abs=1e-9)
        assert got["rms_change_pct"][z] == pytest.approx(ref["rms_change_pct"][z], abs=1e-9)
    limit = 0.5 * ref["force_amplitude_n"].max()
    tight = optimal_harmonic_change(lp, channels, zones, load, times, force_limit=limit,
                                    effort_weights=lambda f: [1e-6])
    assert tight["force_amplitude_n"].max() <= limit * (1 + 1e-9)
    for z in zones:
        assert tight["harmonic_rms_change_pct"]["1"][z] >= ref["rms_change_pct"][z] - 1e-9


def test_vertex_rms_is_the_rms_of_each_vertexs_acceleration_magnitude():
    """vertex_rms from E[q̈ q̈ᵀ] against the RMS of |C_v q̈(t)| over a sampled q̈ history, vertex by vertex;
    with the columns given (C's non-zero ones) the same; float32 rows (the maps') within 1e-5."""
    from davi.control.metrics import vertex_rms
    rng = np.random.default_rng(5)
    n, nv, T = 9, 6, 400
    c = rng.normal(size=(3 * nv, n))
    c[:, [2, 7]] = 0.0                                          # coordinates no vertex moves with
    qdd = rng.normal(size=(T, n)) @ rng.normal(size=(n, n))
    second = qdd.T @ qdd / T
    direct = np.sqrt(np.mean(np.sum((qdd @ c.T).reshape(T, nv, 3) ** 2, axis=2), axis=0))
    np.testing.assert_allclose(vertex_rms(c, second), direct, rtol=1e-12)
    cols = np.flatnonzero(np.any(c != 0.0, axis=0))
    np.testing.assert_allclose(vertex_rms(c[:, cols], second, cols), direct, rtol=1e-12)
    rows32 = np.ascontiguousarray(c[:, cols], dtype=np.float32)
    np.testing.assert_allclose(vertex_rms(rows32, second, cols), direct, rtol=1e-5)
