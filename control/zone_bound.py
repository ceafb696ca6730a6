"""Optimal harmonic control over a frequency sweep, from the linearised plant: the zones' RMS bound.

At each instantaneous bΩ the optimal tonal actuator amplitudes for a controller's error
channels, u_opt = -(GᴴG)⁻¹Gᴴd, are applied; the zones' mean-square acceleration is averaged
over the band (the sweep is linear in time, so a uniform frequency grid is a uniform time
grid) and compared with the passive one computed the same way.
"""
from __future__ import annotations

import numpy as np

from davi.control.harmonic_optimum import optimal_harmonic_control
from davi.control.secondary_path import channel_response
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
    u = np.array([optimal_harmonic_control(g_e[i], d_e[i]).u for i in range(len(freq_hz))])
    a_ctrl = d_all + np.einsum("fek,fk->fe", g_all, u)
    change = {}
    for zone, points in zones.items():
        idx = [3 * lp.sensor_names.index(p) + k for p in points for k in range(3)]
        ms_p = np.mean(np.abs(d_all[:, idx]) ** 2)
        ms_c = np.mean(np.abs(a_ctrl[:, idx]) ** 2)
        change[zone] = float(100.0 * (np.sqrt(ms_c / ms_p) - 1.0))
    return {"rms_change_pct": change, "force_amplitude_n": np.abs(u), "freq_hz": np.asarray(freq_hz)}
