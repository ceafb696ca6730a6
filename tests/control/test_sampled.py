"""The controller as a sampled system (numpy only): its own rate, zero-order hold, computation delay,
and every known delay in its Ŝ.

Plant: a discrete-time FIR path at the integration step h = 0.1 ms (E = R = 2), called the way the
Exudyn hook calls the controller: at step n the controller gets the errors of step n - 1 and its
output acts on step n (e_n = d_n - Σ_k B_k y_{n-k}). The table given to the controller is the
plant's own frequency response S(ω) = Σ_k B_k e^{-jωkh}, as the linearised plant would give it.
"""
import math

import numpy as np
import pytest

from davi.control.laws.common.sampled import path_error_factor, samples_per_step, sampling_factor
from davi.control.laws.fxlms.controller import FxlmsController
from davi.control.harmonic_optimum import optimal_harmonic_control
from davi.control.laws.common.secondary_path import SecondaryPath

H = 1e-4
F = 40.0
E = R = 2


def fir_plant(seed=1, taps=80):
    """A low-pass path (as a structure is: the hold's images near the controller rate, which would alias
    onto the tone in the controller's samples, are filtered out): two Gaussian-windowed taps groups
    (sigma 0.5 ms, centred 2.5 and 4 ms), gain 1e-7 of the 40 Hz one at 1960 Hz. At 40 Hz the modes of
    SᴴS have lambda / p = 0.34 and 0.66."""
    rng = np.random.default_rng(seed)
    k = np.arange(taps)
    g1, g2 = (np.exp(-0.5 * ((k * H - c) / 5e-4) ** 2) for c in (2.5e-3, 4e-3))
    A = 2e-3 * np.eye(E) + 3e-4 * rng.normal(size=(E, R))
    C = 1e-3 * rng.normal(size=(E, R))
    B = (g1[:, None, None] * A + g2[:, None, None] * C) / g1.sum()
    D = rng.normal(size=E) + 1j * rng.normal(size=E)
    return B, D


def response(B, f):
    return np.einsum("k,ker->er", np.exp(-1j * 2 * np.pi * f * H * np.arange(len(B))), B)


def run(ctrl, B, D, periods):
    n = int(round(periods / (F * H)))
    y_hist = np.zeros((len(B), R))
    e_prev = np.zeros(E)
    err, forces = np.empty((n, E)), np.empty((n, R))
    for k in range(1, n + 1):
        t = k * H
        phi = 2 * np.pi * F * t
        y = ctrl.update(t, phi, F, e_prev)
        y_hist = np.roll(y_hist, 1, axis=0)
        y_hist[0] = y
        e_prev = (D * np.exp(1j * phi)).real - np.einsum("ker,kr->e", B, y_hist)
        err[k - 1], forces[k - 1] = e_prev, y
    return err, forces


def tone_error(err, k0, periods=10):
    """(E,) complex bΩ phasors of the error over ``periods`` periods from sample k0 (the hold's images at
    the controller rate are not cancellable and average out)."""
    n = int(round(periods / (F * H)))
    k = np.arange(k0 + 1, k0 + n + 1)
    return 2 * np.mean(err[k0:k0 + n] * np.exp(-1j * 2 * np.pi * F * H * k)[:, None], axis=0)


def controller(B, m, delay, tau=4.0, path_error=1.0):
    freq = np.linspace(30.0, 50.0, 81)
    path = SecondaryPath.from_tables(["e1", "e2"], freq, {1: np.array([-(-response(B, f)) for f in freq])})
    return FxlmsController(path, H, tau, sample_rate_hz=1.0 / (m * H), computation_delay_samples=delay,
                           path_error=path_error)


@pytest.mark.parametrize("m, delay", [(1, 0), (5, 0), (5, 3)])
def test_sampled_controller_converges_to_the_optimum_through_hold_and_delays(m, delay):
    """At 2 kHz (m = 5) with 3 samples of computation delay the loop sees the path K(ω) S; with K in Ŝ it
    converges and cancels both errors (E = R), with the plant-side command Y Z e^{-jω d T_c} equal to the
    optimum (Z the hold). 100 periods at tau = 4: the slower mode (tau / 0.34 = 12 periods) has e-folded
    8 times, so the residual is < 1e-3."""
    B, D = fir_plant()
    ctrl = controller(B, m, delay)
    err, forces = run(ctrl, B, D, 100)
    N = int(round(1 / (F * H)))
    assert np.linalg.norm(tone_error(err, len(err) - 10 * N)) < 1e-3 * np.linalg.norm(D)
    # the output changes only at controller samples (steps n = 0 mod m; forces[i] is step i + 1)
    changes = np.flatnonzero(np.any(forces[1:] != forces[:-1], axis=1)) + 2
    assert len(changes) > 0.9 * len(forces) / m and np.all(changes % m == 0)
    opt = optimal_harmonic_control(-response(B, F), D)
    k_plant = sampling_factor(F, H, m, delay) / np.exp(-1j * 2 * np.pi * F * H)      # hold and computation delay
    Y = ctrl.law.amplitudes[0]
    assert np.allclose(Y * k_plant, opt.u, rtol=1e-3, atol=1e-3 * np.abs(opt.u).max())
    # one controller state per controller sample
    assert len(ctrl.log_t) == pytest.approx(len(err) / m, abs=1)


def test_delays_left_out_of_s_hat_make_the_loop_diverge():
    """The same loop with Ŝ = S (K cancelled by a path error 1/K(ω0)): at 40 Hz, 16 samples of 0.5 ms
    delay plus the read step and the hold are ω (h + d T_c + 2 h) = 121 deg: beyond 90 deg, so the loop
    that converges with K in Ŝ now grows (the force limit is off; the weights run away)."""
    B, D = fir_plant()
    m, delay = 5, 16
    k = complex(sampling_factor(F, H, m, delay))
    assert math.degrees(-np.angle(k)) > 115
    N = int(round(1 / (F * H)))
    ok, _ = run(controller(B, m, delay, tau=8.0), B, D, 60)
    assert np.linalg.norm(tone_error(ok, len(ok) - 10 * N)) < 0.1 * np.linalg.norm(D)      # measured 0.076
    bad, _ = run(controller(B, m, delay, tau=8.0, path_error=1.0 / k), B, D, 60)
    growth = [np.linalg.norm(tone_error(bad, k)) / np.linalg.norm(D) for k in (20 * N, 35 * N, 50 * N)]
    assert growth[0] < growth[1] < growth[2] and growth[2] > 4.0      # measured 2.2, 3.8, 6.8


def test_rate_must_be_a_whole_multiple_of_the_step():
    assert samples_per_step(2000.0, 5e-4) == 1 and samples_per_step(2000.0, 2.5e-4) == 2
    with pytest.raises(ValueError, match=r"1 / fxlms\.sample_rate_hz = 0\.333333 ms is not a whole multiple of "
                                         r"the integration step solver\.step_size = 0\.5 ms"):
        samples_per_step(3000.0, 5e-4)
    with pytest.raises(ValueError, match=r"sample_rate_hz"):
        samples_per_step(4000.0, 5e-4)          # faster than the step


def test_path_error_factor_convention():
    """Ŝ = 10^(g/20) e^{jφ} S: +6.02 dB doubles, +90 deg multiplies by j (a lead in the load's convention)."""
    assert path_error_factor(20 * math.log10(2), 0.0) == pytest.approx(2.0)
    assert path_error_factor(0.0, 90.0) == pytest.approx(1j)
