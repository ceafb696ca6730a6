"""The seed's Fig. 10 case: a fixed tone, the controller switched on at t_on (attenuation, convergence)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from davi.control.study_report import moving_rms
from davi.model.params_base import ParameterError
from davi.model.results import SimulationResult

FRONT, REAR = (0, 1), (2, 3)     # FR FL | RR RL


def tone_figures(res: SimulationResult, switch_on: float, window: float = 1.0) -> dict:
    """Attenuation [dB] per error channel (last ``window`` s vs the ``window`` s before switch-on),
    convergence time [s] after switch-on (total error level within 1 dB of its final value from
    then on), and the ratio of front to rear actuator force amplitude at the end."""
    t, e = res.time, res.error_signals
    if switch_on - window < 0 or t[-1] - window <= switch_on:
        raise ParameterError(f"tone run of {t[-1]:.2f} s too short for switch-on at {switch_on} s and a {window} s window")
    before = (t >= switch_on - window) & (t < switch_on)
    after = t >= t[-1] - window
    rms_b = np.sqrt(np.mean(e[before] ** 2, axis=0))
    rms_a = np.sqrt(np.mean(e[after] ** 2, axis=0))
    level = 10 * np.log10(moving_rms(t, np.sum(e ** 2, axis=1), 1.0 / 17.0 * 3) + 1e-300)
    final = 10 * np.log10(np.mean(np.sum(e[after] ** 2, axis=1)))
    on = t >= switch_on
    outside = on & ~(np.abs(level - final) <= 1.0)
    converged = float(t[np.flatnonzero(outside)[-1]] - switch_on) if outside.any() else 0.0
    amp = np.sqrt(2) * np.sqrt(np.mean(res.actuator_force[after] ** 2, axis=0))
    return {"channels": list(res.error_sensor_names),
            "attenuation_db": (20 * np.log10(rms_a / rms_b)).tolist(),
            "convergence_time_s": converged,
            "weights_settling_time_s": weights_settling_time(res, switch_on),
            "force_amplitude_n": dict(zip(res.actuator_names, amp.tolist())),
            "front_to_rear_force_ratio": float(amp[list(FRONT)].mean() / max(amp[list(REAR)].mean(), 1e-300))}


def weights_settling_time(res: SimulationResult, switch_on: float, fraction: float = 0.1) -> float:
    """Time after switch-on from which the weight vector stays within ``fraction`` of its final value [s]."""
    if not len(res.controller_time):
        return float("nan")
    w = res.controller_state
    dist = np.linalg.norm(w - w[-1], axis=1) / max(np.linalg.norm(w[-1]), 1e-300)
    outside = np.flatnonzero(dist > fraction)
    return float(res.controller_time[outside[-1]] - switch_on) if len(outside) else 0.0


def tone_plot(res: SimulationResult, switch_on: float, path: Path) -> Path:
    """Fig. 10: error signals (a), weights (b), command forces (c)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    for i, name in enumerate(res.error_sensor_names):
        ax[0].plot(res.time, res.error_signals[:, i], lw=0.5, label=name)
    ax[0].set_ylabel("error signal [m/s² or N]")
    if len(res.controller_time):
        for k in range(res.controller_state.shape[1]):
            ax[1].plot(res.controller_time, res.controller_state[:, k], lw=0.8,
                       label=f"w {res.actuator_names[k // 2]},{k % 2}")
    ax[1].set_ylabel("FXLMS weights [N]")
    for i, name in enumerate(res.actuator_names):
        ax[2].plot(res.time, res.actuator_force[:, i], lw=0.5, label=name)
    ax[2].set_ylabel("actuator force [N]")
    ax[2].set_xlabel("time [s]")
    for a in ax:
        a.axvline(switch_on, color="k", lw=0.8, ls="--")
        a.legend(fontsize=7, ncol=4, loc="upper left")
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
