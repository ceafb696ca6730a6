"""The pre-warped trapezoidal rule ([solver] prewarp_hz): Exudyn steps with h' = h time_warp() while each
step stands for the physical time h, which makes the trapezoidal steady state exact at prewarp_hz."""
import dataclasses

import numpy as np
import pytest

from davi.model.checks import fit_harmonic, tone_run
from davi.model.engine_linear import LinearEngine
from davi.model.params import ParameterError, SolverParams, load_scenario


def _solver(**kw) -> SolverParams:
    base = dict(step_size=1e-3, spectral_radius=1.0, newton_tolerance=3e-3, newton_absolute_tolerance=1e-4,
                modified_newton=True, fast_module=True, store_every=1, progress=False, prewarp_hz=17.0)
    return SolverParams(**(base | kw))


def _trapezoid_steady_state(f_hz: float, h: float, warp: float) -> complex:
    """Amplitude ratio (response / static) of an SDOF (20 Hz, 5 % damping) under cos(w t), integrated
    step by step with the trapezoidal rule at the step h warp, the load sampled every h (physical)."""
    wn, zeta, w = 2 * np.pi * 20.0, 0.05, 2 * np.pi * f_hz
    hs = h * warp
    n = int(round(6.0 / h))                       # 6 s: the transient has decayed by e^-38
    q, v = 0.0, 0.0
    a = 1.0                                        # q'' = cos(0) - 2 zeta wn v - wn^2 q at rest
    qs = np.empty(n)
    lhs = 1.0 + zeta * wn * hs + 0.25 * (wn * hs) ** 2
    for i in range(n):
        f = np.cos(w * (i + 1) * h)
        q_pred, v_pred = q + hs * v + 0.25 * hs * hs * a, v + 0.5 * hs * a
        a = (f - 2 * zeta * wn * v_pred - wn ** 2 * q_pred) / lhs
        q, v = q_pred + 0.25 * hs * hs * a, v_pred + 0.5 * hs * a
        qs[i] = q
    t = (np.arange(n) + 1) * h
    keep = t >= 5.0
    return complex(fit_harmonic(t[keep], qs[keep], f_hz)) * wn ** 2


def test_time_warp_makes_the_trapezoidal_rule_exact_at_the_prewarp_frequency():
    h, f0 = 2e-3, 17.0                              # a coarse step: 29 steps per period
    wn, zeta, w = 2 * np.pi * 20.0, 0.05, 2 * np.pi * f0
    exact = wn ** 2 / (wn ** 2 - w ** 2 + 2j * zeta * wn * w)
    warp = _solver(step_size=h, prewarp_hz=f0).time_warp()
    assert warp == pytest.approx(np.tan(np.pi * f0 * h) / (np.pi * f0 * h))
    warped = _trapezoid_steady_state(f0, h, warp)
    plain = _trapezoid_steady_state(f0, h, 1.0)
    assert abs(warped / exact - 1) < 1e-4
    assert abs(plain / exact - 1) > 0.01            # the period error the warp removes
    assert _solver(prewarp_hz=0.0).time_warp() == 1.0


def test_prewarp_needs_the_trapezoidal_rule_and_a_frequency_below_nyquist(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[solver]\nprewarp_hz = 17.0\nspectral_radius = 0.8\n")
    with pytest.raises(ParameterError, match=r"bad.toml: \[solver\] prewarp_hz = 17 needs the trapezoidal rule: "
                                             r"spectral_radius = 1"):
        load_scenario("coarse", bad)
    bad.write_text("[solver]\nprewarp_hz = 600.0\nspectral_radius = 1.0\nstep_size = 0.001\n")
    with pytest.raises(ParameterError, match=r"prewarp_hz = 600 must stay below the step's Nyquist frequency: "
                                             r"allowed \[0, 500\) Hz"):
        load_scenario("coarse", bad)


def _tone_error(plant, engine, f_hz: float, duration: float) -> tuple[float, float, object]:
    """(max amplitude error, max phase error [deg], Exudyn result) of the vertical accelerations of an
    Exudyn tone run against the linear engine's run of the same load (the same transient)."""
    nl = tone_run(plant, f_hz, duration)
    lin = tone_run(plant, f_hz, duration, engine="linear", linear_model=engine)
    keep = nl.time >= duration - 1.0
    a = fit_harmonic(nl.time[keep], nl.sensor_acc[keep, :, 2], f_hz)
    b = fit_harmonic(lin.time[keep], lin.sensor_acc[keep, :, 2], f_hz)
    big = np.abs(b) > 0.1 * np.abs(b).max()
    return float(np.max(np.abs(np.abs(a[big] / b[big]) - 1))), float(np.max(np.abs(np.angle(a[big] / b[big], deg=True)))), nl


def test_prewarped_exudyn_run_matches_the_linear_engine_at_17_hz(coarse_plant, coarse_linear):
    """At h = 1 ms the trapezoidal rule's period error at 17 Hz is ~5 deg of phase; pre-warped at 17 Hz
    the nonlinear run follows the exact linear engine, on the physical time grid."""
    s = coarse_plant.scenario
    duration = 3.0

    def with_solver(**kw):
        solver = dataclasses.replace(s.solver, step_size=1e-3, spectral_radius=1.0, newton_tolerance=3e-3, **kw)
        return dataclasses.replace(coarse_plant, scenario=dataclasses.replace(s, solver=solver))

    warped = with_solver(prewarp_hz=17.0)
    engine = LinearEngine(coarse_linear, 1e-3, LinearEngine.rotations(coarse_plant))
    amp, phase, res = _tone_error(warped, engine, 17.0, duration)
    assert amp < 0.015 and phase < 1.5             # measured 0.95 % / 0.77 deg (all sensors above 10 % of the largest)
    assert res.time[-1] == pytest.approx(duration, abs=1e-9)
    assert np.allclose(np.diff(res.time), 1e-3)
    assert res.meta["exudyn_step_s"] == pytest.approx(1e-3 * warped.scenario.solver.time_warp())
    _, phase0, _ = _tone_error(with_solver(prewarp_hz=0.0), engine, 17.0, duration)
    assert phase0 > 4.0                              # without the warp the period error shows: measured 6.1 deg
