"""The self-tuning law on synthetic plants with a known path T (quasi-static, numpy only)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from davi.control.laws.selftuning.identifier import PathIdentifier
from davi.control.laws.selftuning.law import SelfTuningLaw

OPTIONS = dict(gain=0.3, slow_gain=1 / 24, effort_reg=1e-4, caution=0.1, probe_limit=0.02, probe_target=0.3,
               probe_hold=2, noise=0.05, d_walk=0.0, d_walk_per_hz=0.0, g_walk=0.002, g_walk_per_hz=0.0,
               prior_spread=1.0)


def _plant(rng, E=6, R=4):
    return (rng.normal(size=(E, R)) + 1j * rng.normal(size=(E, R))) * 1e-3


def _rel(a, b) -> float:
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def test_identifier_converges_to_the_path_and_tracks_a_step_change():
    rng = np.random.default_rng(4)
    T = _plant(rng)
    prior = T * np.exp(1j * math.radians(120.0))           # the nominal model 120° off: beyond any law's margin
    d = T @ (rng.normal(size=4) + 1j * rng.normal(size=4)) * 50.0
    ident = PathIdentifier(prior, 400.0, noise=0.02, d_walk=0.0, d_walk_per_hz=0.0, g_walk=0.003,
                           g_walk_per_hz=0.0, prior_spread=1.0)
    assert _rel(ident.path, T) > 1.0
    for _ in range(200):
        Y = 40.0 * (rng.normal(size=4) + 1j * rng.normal(size=4))
        noise = 1e-3 * np.abs(d).mean() * (rng.normal(size=6) + 1j * rng.normal(size=6))
        ident.predict(0.0)
        ident.update(d - T @ Y + noise, Y)
    assert _rel(ident.path, T) < 0.03
    assert _rel(ident.disturbance, d) < 0.03
    T2 = T.copy()
    T2[:, 1] = 0.0                                          # an actuator dies
    ident.forget()
    for _ in range(200):
        Y = 40.0 * (rng.normal(size=4) + 1j * rng.normal(size=4))
        ident.predict(0.0)
        ident.update(d - T2 @ Y, Y)
    assert _rel(ident.path, T2) < 0.03
    assert np.abs(ident.path[:, 1]).max() < 0.03 * np.abs(T2).max()
    spread, _ = ident.excitation()
    assert spread < 0.2                                     # well identified in every direction


def _closed_loop(law, T, d, prior, periods, samples=60, noise_rms=0.0, rng=None, change=None):
    """The law on a quasi-static sampled plant, e_k = Re((d - T Y) e^{jφ_k}) with Y the command held at the
    sample before (``change``: (period, T') from then on): the error phasor's norm per period."""
    phase, out = 0.0, []
    held = np.zeros((1, T.shape[1]), dtype=complex)
    for b in range(periods):
        if change is not None and b == change[0]:
            T = change[1]
        acc = np.zeros(T.shape[0], dtype=complex)
        for _ in range(samples):
            rot = np.exp(1j * phase)
            e = ((d - T @ held[0]) * rot).real
            if noise_rms:
                e = e + noise_rms * rng.normal(size=len(e))
            law.step(phase, 17.0, e, lambda: [prior])
            held = law._Y + law._probe_now
            acc += e / rot
            phase += 2 * math.pi / samples
        out.append(float(np.linalg.norm(2 * acc / samples)))
    return np.array(out)


def test_the_law_converges_where_its_nominal_model_is_120_degrees_off():
    rng = np.random.default_rng(7)
    T = _plant(rng)
    prior = T * np.exp(1j * math.radians(120.0))
    d = T @ (30.0 * np.exp(1j * rng.uniform(0, 2 * math.pi, 4)))
    law = SelfTuningLaw((1,), 4, 6, force_limit=400.0, **OPTIONS)
    err = _closed_loop(law, T, d, prior, periods=150, noise_rms=1e-3 * np.abs(d).mean(), rng=rng)
    assert err[-10:].mean() < 0.1 * err[0]                  # 20 dB down
    assert not law.supervisor.off


def test_a_fixed_model_120_degrees_off_runs_away_on_the_same_plant():
    """The same loop without identification (the prior held: no prior spread to learn with) diverges:
    what the identification buys."""
    rng = np.random.default_rng(7)
    T = _plant(rng)
    prior = T * np.exp(1j * math.radians(120.0))
    d = T @ (30.0 * np.exp(1j * rng.uniform(0, 2 * math.pi, 4)))
    frozen = dict(OPTIONS, prior_spread=1e-9, g_walk=0.0, probe_limit=0.0, caution=0.0)
    law = SelfTuningLaw((1,), 4, 6, force_limit=400.0, **frozen)
    law.supervisor.review = lambda *a, **k: False          # no supervisor either
    err = _closed_loop(law, T, d, prior, periods=60)
    assert err[-5:].mean() > err[0]


def test_the_law_follows_a_dead_actuator_and_logs_the_supervisor():
    rng = np.random.default_rng(3)
    T = _plant(rng)
    d = T @ (30.0 * np.exp(1j * rng.uniform(0, 2 * math.pi, 4)))
    T_dead = T.copy()
    T_dead[:, 0] = 0.0
    law = SelfTuningLaw((1,), 4, 6, force_limit=400.0, **OPTIONS)
    err = _closed_loop(law, T, d, T, periods=300, change=(100, T_dead), noise_rms=1e-3 * np.abs(d).mean(), rng=rng)
    best = np.linalg.norm(d - T_dead[:, 1:] @ np.linalg.lstsq(T_dead[:, 1:], d, rcond=None)[0])
    assert err[-10:].mean() < max(3.0 * best, 0.1 * err[0])
    assert law.identifiers[0].path[:, 0].__abs__().max() < 0.1 * np.abs(T).max()
    assert all({"t_s", "reason", "action"} <= set(e) for e in law.interventions)


def test_a_dead_sensor_gets_no_weight():
    rng = np.random.default_rng(5)
    T = _plant(rng)
    d = T @ (30.0 * np.exp(1j * rng.uniform(0, 2 * math.pi, 4)))
    law = SelfTuningLaw((1,), 4, 6, force_limit=400.0, **OPTIONS)
    phase = 0.0
    for _ in range(5 * 60):
        e = (d * np.exp(1j * phase)).real + 1e-4 * rng.normal(size=6)
        e[2] = 0.0
        law.step(phase, 17.0, e, lambda: [T])
        phase += 2 * math.pi / 60
    assert law.dead.tolist() == [False, False, True, False, False, False]
    assert law.weights_e[2] == 0.0 and np.all(law.weights_e[[0, 1, 3, 4, 5]] == 1.0)


def test_bad_options_are_refused():
    with pytest.raises(ValueError, match="probe_limit"):
        SelfTuningLaw((1,), 4, 6, force_limit=400.0, **dict(OPTIONS, probe_limit=0.2))
    with pytest.raises(ValueError, match="gain"):
        SelfTuningLaw((1,), 4, 6, force_limit=400.0, **dict(OPTIONS, gain=0.0))
