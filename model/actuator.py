"""Voice-coil inverse dynamics, the seed's eq. (11): F = K_f I,  U = L_a dI/dt + R I + K_s ẋ_act.

Given the commanded force history and the actuator's relative velocity (bob minus MGB
bracket, along the coil axis), this gives current, voltage and electrical power for every step.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import ActuatorParams


@dataclass(frozen=True)
class CoilSignals:
    current: np.ndarray   # (T, R) [A]
    voltage: np.ndarray   # (T, R) [V]
    power: np.ndarray     # (T, R) [W] instantaneous electrical input U I


def coil_signals(p: ActuatorParams, time: np.ndarray, force: np.ndarray, rel_velocity: np.ndarray) -> CoilSignals:
    """time: (T,) [s]; force: (T, R) [N]; rel_velocity: (T, R) [m/s] -> :class:`CoilSignals`.

    dI/dt by second-order finite differences on the (possibly non-uniform) time grid.
    """
    force = np.asarray(force, dtype=float)
    current = force / p.force_constant
    if len(time) > 2:
        di_dt = np.gradient(current, time, axis=0, edge_order=2)
    else:
        di_dt = np.zeros_like(current)
    voltage = p.inductance * di_dt + p.resistance * current + p.back_emf_constant * np.asarray(rel_velocity)
    return CoilSignals(current, voltage, voltage * current)


def coil_summary(p: ActuatorParams, s: CoilSignals) -> dict[str, np.ndarray]:
    """Per-actuator figures as in the seed's Tables 5-6 (each (R,)).

    ``power_w`` is the peak Joule power R I_max² (the seed's Table 5 matches R I_max² with
    R = 1.4 Ω); ``mean_power_w`` the mean electrical input power; ``voltage_v``/``current_a`` peaks.
    """
    return coil_figures(p, np.max(np.abs(s.current), axis=0), np.max(np.abs(s.voltage), axis=0),
                        np.mean(s.power, axis=0))


def coil_figures(p: ActuatorParams, current_peak: np.ndarray, voltage_peak: np.ndarray,
                 mean_power: np.ndarray) -> dict[str, np.ndarray]:
    """:func:`coil_summary` from the peaks of |I| [A], |U| [V] and the mean power [W] per actuator."""
    i_max = np.asarray(current_peak, dtype=float)
    return {"current_a": i_max, "voltage_v": np.asarray(voltage_peak, dtype=float),
            "power_w": p.resistance * i_max ** 2, "mean_power_w": np.asarray(mean_power, dtype=float)}
