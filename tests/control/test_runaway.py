"""The robustness study's runaway criterion and path figures on a synthetic quasi-static plant.

The plant is the tone's phasor map e = Re((D - S Y) e^{jφ}) (2 sensors, 2 actuators, S well conditioned), the
controller the seed's normalised FXLMS (control/laws/fxlms/lms.py) with the force limit, its Ŝ = S e^{jθ}:
θ = 60° converges, θ = 120° runs away onto the limit above passive (no divergence stop), and a
disturbance that needs more than the limit gives a force-limited run that is not a runaway.
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from davi.control.laws.fxlms.lms import Fxlms, mu_for_time_constant
from davi.control.robustness_metrics import blocks, largest_growth, path_figures, runaway_parts

F_HZ, N, LIMIT = 17.0, 50, 400.0              # tone, samples per period, force limit [N]
S = np.array([[1.0, 0.3j], [0.2, 0.8]]) * (0.6 - 0.8j)       # [sensor unit / N], condition number 1.6


def loop(theta_deg: float, optimum_n: float, seconds: float = 3.0, tau: float = 1.0):
    """The FXLMS on the phasor plant: (controlled, passive) result stand-ins, the weights' path."""
    y_opt = optimum_n * np.array([1.0, 0.6j])
    d = S @ y_opt                                          # Y = y_opt cancels the disturbance
    s_hat = S * np.exp(1j * np.radians(theta_deg))
    fx = Fxlms(2, 2, mu_for_time_constant(tau, N), normalized=True, force_limit=LIMIT)
    k = int(seconds * F_HZ * N)
    t = np.arange(1, k + 1) / (F_HZ * N)
    e, e0, w, y = np.zeros((k, 2)), np.zeros((k, 2)), np.zeros((k, 4)), np.zeros((k, 2))
    for i, ti in enumerate(t):
        phi = 2 * np.pi * F_HZ * ti
        W = fx.weights[:, 0] + 1j * fx.weights[:, 1]
        rot = np.exp(1j * phi)
        e[i], e0[i] = np.real((d - S @ np.conj(W)) * rot), np.real(d * rot)
        y[i] = fx.step(phi, s_hat, e[i])
        w[i] = fx.weights.reshape(-1)
    common = dict(time=t, frequency_hz=np.full(k, F_HZ), controller_time=t)
    res = SimpleNamespace(**common, controller_state=w, actuator_force=y, sensor_acc=e[:, :, None])
    passive = SimpleNamespace(**common, controller_state=np.zeros((0, 0)), actuator_force=0 * y,
                              sensor_acc=e0[:, :, None])
    return res, passive, w, y_opt, s_hat


def entry(res, passive, change_pct=0.0):
    return {"status": "completed", "global_change_pct": change_pct, "blocks": blocks(res, passive, LIMIT)}


@pytest.mark.parametrize("theta", [60.0, 120.0])
def test_phase_error_and_runaway_criterion(theta):
    res, passive, w, _, s_hat = loop(theta, 100.0)
    fig = path_figures(S[None], s_hat[None], "fxlms", mu_eff=[0.0])
    assert fig["phase_error_deg"][0] == pytest.approx(theta, abs=1e-9)
    assert fig["margin_deg"][0] == 90.0
    parts = runaway_parts(entry(res, passive))
    if theta < 90.0:       # converged: off the limit, the error cancelled
        assert not parts["at_force_limit"] and not parts["diverged"]
        assert np.abs(res.sensor_acc[-N:]).max() < 1e-2 * np.abs(passive.sensor_acc).max()
    else:                  # ran away onto the limit (no stop) and adds vibration
        assert parts["at_force_limit"] and parts["diverged"] and not parts["stopped"] and parts["last_second"]
        amp = np.hypot(w[:, 0::2], w[:, 1::2]).max(axis=1)
        assert amp[-N:].min() >= 0.99 * LIMIT


def test_force_limited_run_is_no_runaway():
    res, passive, w, _, _ = loop(0.0, 2000.0)              # the optimum needs 2 kN: held at 400 N
    parts = runaway_parts(entry(res, passive, change_pct=-30.0))
    assert parts["at_force_limit"] and not parts["diverged"] and not parts["worse_than_passive"]
    assert runaway_parts({"status": "stopped", "global_change_pct": None, "blocks": None})["diverged"]


def test_growth_rate_matches_the_loop():
    """The averaged loop's growth (path_figures, per sample) against the measured growth of the
    weights' deviation from the fixed point along the fastest eigenvector, while below the limit."""
    res, passive, w, y_opt, s_hat = loop(120.0, 20.0, seconds=3.0, tau=4.0)
    mu_eff = mu_for_time_constant(4.0, N) / np.vdot(s_hat, s_hat).real
    lam, vec = np.linalg.eig(s_hat.conj().T @ S)
    fast = int(np.argmax(np.abs(1 - 0.5 * mu_eff * lam)))
    W = w[:, 0::2] + 1j * w[:, 1::2]
    mode = np.linalg.solve(vec, (np.conj(W) - y_opt).T)[fast]        # the deviation's fastest component
    below = np.flatnonzero(np.abs(W).max(axis=1) < 0.9 * LIMIT)
    i0, i1 = 2 * N, below[-1]
    assert i1 - i0 > 10 * N                                 # a long enough stretch to fit
    measured = np.polyfit(np.arange(i0, i1), np.log(np.abs(mode[i0:i1])), 1)[0]
    predicted = path_figures(S[None], s_hat[None], "fxlms", mu_eff=[mu_eff])["log_growth"][0]
    assert predicted > 0 and measured == pytest.approx(predicted, rel=0.05)
    stable = path_figures(S[None], (S * np.exp(0.5j))[None], "fxlms", mu_eff=[mu_eff])["log_growth"][0]
    assert stable < 0
    t = np.linspace(0, 2, 2001)          # a 2 Hz/s sweep crosses the 0.5 Hz band of growth 3 /s in 0.25 s
    freq = np.array([15.0, 16.0, 16.01, 16.5, 16.51, 19.0])
    rate = np.array([-1.0, -1.0, 3.0, 3.0, -1.0, -1.0])
    assert largest_growth(t, 15.0 + 2.0 * t, freq, rate) == pytest.approx(0.75, rel=0.03)


def test_observer_margin():
    g = 0.25
    fig = path_figures(S[None], (S * np.exp(-1j * np.radians(85.0)))[None], "observer", gain=g)
    assert fig["phase_error_deg"][0] == pytest.approx(85.0, abs=1e-9)
    assert fig["margin_deg"][0] == pytest.approx(np.degrees(np.arccos(g / 2)), abs=1e-9)   # 82.8°
    assert fig["log_growth"][0] > 0                                     # beyond it: grows
    fig = path_figures(S[None], (S * np.exp(1j * np.radians(80.0)))[None], "observer", gain=g)
    assert fig["log_growth"][0] < 0


def test_command_amplitude_without_weights_is_the_force_envelope():
    from davi.control.robustness_metrics import command_amplitude
    t = np.arange(1, 2001) * 1e-3
    force = np.stack([400.0 * np.sin(2 * np.pi * F_HZ * t), 100.0 * np.cos(2 * np.pi * F_HZ * t)], axis=1)
    res = SimpleNamespace(time=t, controller_state=np.zeros((0, 0)), actuator_force=force,
                          frequency_hz=np.full(len(t), F_HZ))
    times, amp = command_amplitude(res, 2)
    late = times > 1.0 / F_HZ                 # a whole period in the window: the peak of the largest
    assert np.all(amp[late] <= 400.0) and amp[late].min() > 399.0


def test_path_rates_use_the_controllers_own_model(coarse_linear):
    """On the nominal plant, path_rates' Ŝ is the controller's own table (delays and amplifier lag
    included) and a model error of 30° in [fxlms] path_error_phase_deg is a phase error of 30°."""
    import dataclasses
    from davi.control.config import load_control
    from davi.control.robustness import path_rates
    from davi.control.runs import make_controller
    from davi.model.params import load_scenario
    scenario, control = load_scenario("coarse"), load_control()
    off = dataclasses.replace(control, fxlms=dataclasses.replace(control.fxlms, path_error_phase_deg=30.0))
    for ctl, expected in ((control, 0.0), (off, 30.0)):
        ctrl = make_controller(coarse_linear, scenario, ctl, "3")
        freq = ctrl.path.freq_hz[40:44]                  # table points: no interpolation
        c = {"control": ctl, "scenario": scenario, "lp": coarse_linear}
        rates = path_rates(c, coarse_linear, "3", ctrl, freq)
        assert np.allclose(rates["s_hat"], [ctrl.path(f) for f in freq], rtol=1e-9, atol=0)
        assert np.allclose(rates["phase_error_deg"], expected, atol=1e-6)
        assert np.all(rates["rate_per_s"] < 0)           # within the margin: the loop converges
