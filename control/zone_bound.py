"""Optimal harmonic control over a frequency sweep, from the linearised plant: the zones' RMS bound.

At each instantaneous bΩ the optimal tonal actuator amplitudes for a controller's error
channels, u_opt = -(GᴴG)⁻¹Gᴴd, are applied; the zones' mean-square acceleration is averaged
over the band (the sweep is linear in time, so a uniform frequency grid is a uniform time
grid) and compared with the passive one computed the same way. :func:`optimal_harmonic_change`
is the bound per harmonic under the controller's own constraints (force limit, leak) over any profile.
"""
from __future__ import annotations

import numpy as np

from davi.control.harmonic_optimum import optimal_amplitudes
from davi.control.laws.common.secondary_path import channel_response
from davi.model.linear import LinearPlant


def all_accelerometers(lp: LinearPlant) -> list[str]:
    return [f"{n}:{a}" for n in lp.sensor_names for a in "xyz"]


def optimal_zone_change(lp: LinearPlant, channels, zones: dict[str, list[str]], hub_phasor: np.ndarray,
                        freq_hz: np.ndarray) -> dict:
    """Zone RMS change [%] with the optimal solution, and the optimal force amplitudes per frequency."""
    acc_channels = all_accelerometers(lp)
    d_all = channel_response(lp, acc_channels, freq_hz, lp.B_hub) @ hub_phasor         # (F, 3Ns)
    g_all = channel_response(lp, acc_channels, freq_hz, lp.B_act)                      # (F, 3Ns, 4)
    d_e = channel_response(lp, channels, freq_hz, lp.B_hub) @ hub_phasor               # (F, E)
    g_e = channel_response(lp, channels, freq_hz, lp.B_act)                            # (F, E, 4)
    u = optimal_amplitudes(g_e, d_e)
    a_ctrl = d_all + np.einsum("fek,fk->fe", g_all, u)
    change = {}
    for zone, points in zones.items():
        idx = [3 * lp.sensor_names.index(p) + k for p in points for k in range(3)]
        ms_p = np.mean(np.abs(d_all[:, idx]) ** 2)
        ms_c = np.mean(np.abs(a_ctrl[:, idx]) ** 2)
        change[zone] = float(100.0 * (np.sqrt(ms_c / ms_p) - 1.0))
    return {"rms_change_pct": change, "force_amplitude_n": np.abs(u), "freq_hz": np.asarray(freq_hz)}


def zone_mean_square(lp: LinearPlant, zones: dict[str, list[str]], acc: np.ndarray, weights: np.ndarray) -> dict:
    """Time-weighted mean over the zone's points and axes of |phasor|² / 2 ([m/s²]²) from (T, 3 Ns) phasors."""
    out = {}
    for zone, points in zones.items():
        idx = [3 * lp.sensor_names.index(p) + k for p in points for k in range(3)]
        out[zone] = float(np.sum(weights[:, None] * np.abs(acc[:, idx]) ** 2) / (2 * weights.sum() * len(idx)))
    return out


def optimal_harmonic_change(lp: LinearPlant, channels, zones: dict[str, list[str]], load, times: np.ndarray,
                            controlled=(1,), force_limit=None, effort_weights=None) -> dict:
    """The bound per harmonic under the controller's own constraints, over the run's time samples.

    At each time t_i (bΩ = ``load.frequency_hz(t_i)``; the times weigh equally, as in
    :func:`optimal_zone_change`, so the two bounds compare directly) the
    amplitudes of the ``controlled`` harmonics minimise the controller's cost Σ_h (|e_h|² + β_h |u_h|²)
    under Σ_h |u_hr| <= ``force_limit`` (:func:`constrained_harmonic_control`), with
    ``effort_weights(f)`` -> (β_h for h in controlled), the leak's effort weights; the other
    harmonics of the load stay uncontrolled. Returns ``{"harmonic_rms_change_pct": {h: {zone: %} or
    None (the load has no such harmonic)}, "rms_change_pct": {zone: %} of all harmonics together,
    "force_amplitude_n": (T, R) Σ_h |u_hr|}``.
    """
    from davi.control.harmonic_optimum import constrained_harmonic_control
    from davi.model.loads import HARMONICS
    acc = all_accelerometers(lp)
    f = np.array([load.frequency_hz(t) for t in times])
    w = np.ones(len(times))
    present = [h for h in HARMONICS if np.any(load.harmonic_phasor(h) != 0)]
    d_all, g_all, d_e, g_e = {}, {}, {}, {}
    for h in sorted(set(present) | set(controlled)):
        p = load.harmonic_phasor(h)
        d_all[h] = channel_response(lp, acc, h * f, lp.B_hub) @ p
        d_e[h] = channel_response(lp, channels, h * f, lp.B_hub) @ p
        if h in controlled:
            g_all[h] = channel_response(lp, acc, h * f, lp.B_act)
            g_e[h] = channel_response(lp, channels, h * f, lp.B_act)
    beta = None if effort_weights is None else np.array([effort_weights(x) for x in f])      # (T, H)
    u = constrained_harmonic_control(np.stack([g_e[h] for h in controlled], axis=1),           # (T, H, R)
                                     np.stack([d_e[h] for h in controlled], axis=1), force_limit,
                                     effort_weights=beta)
    per, ms_p, ms_c = {}, {z: 0.0 for z in zones}, {z: 0.0 for z in zones}
    for h in HARMONICS:
        if h not in present:
            per[str(h)] = None
            continue
        ctrl = d_all[h].copy()
        if h in controlled:
            ctrl += np.einsum("fek,fk->fe", g_all[h], u[:, list(controlled).index(h)])
        p, c = zone_mean_square(lp, zones, d_all[h], w), zone_mean_square(lp, zones, ctrl, w)
        per[str(h)] = {z: float(100.0 * (np.sqrt(c[z] / p[z]) - 1.0)) for z in zones}
        for z in zones:
            ms_p[z] += p[z]
            ms_c[z] += c[z]
    return {"harmonic_rms_change_pct": per,
            "rms_change_pct": {z: float(100.0 * (np.sqrt(ms_c[z] / ms_p[z]) - 1.0)) for z in zones},
            "force_amplitude_n": np.abs(u).sum(axis=1)}
