"""The seed's Fig. 10 case: a fixed tone, the controller switched on at t_on (attenuation, convergence)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from davi.control.metrics import moving_rms
from davi.model.params_base import ParameterError
from davi.model.results import SimulationResult

FRONT, REAR = (0, 1), (2, 3)     # FR FL | RR RL


def zone_attenuation(res: SimulationResult, zones: dict[str, list[str]], switch_on: float,
                     window: float = 1.0) -> dict[str, float]:
    """Per zone (name -> its accelerometers): 10 log10 of the zone's mean square (mean over its points of
    |a|², three axes) over the last ``window`` s against the ``window`` s before switch-on [dB]: every
    accelerometer of the zone, not only the error sensors, as the zones report them (true accelerations)."""
    t = res.time
    before = (t >= switch_on - window) & (t < switch_on)
    after = t >= t[-1] - window
    out = {}
    for zone, points in zones.items():
        a = res.sensor_acc[:, [res.sensor_names.index(p) for p in points]]
        power = np.sum(a * a, axis=-1).mean(axis=1)                  # (T,) mean over the points of |a|²
        out[zone] = float(10.0 * np.log10(np.mean(power[after]) / np.mean(power[before])))
    return out


def true_error_signals(res: SimulationResult) -> np.ndarray:
    """(T, E) the error channels as the structure moves them: each accelerometer channel from the
    result's accelerations, each strut channel from its strut force, without the measurement noise or
    the sensor faults of what the controller read (``res.error_signals``)."""
    from davi.model.channels import parse_channel
    cols = []
    for ch in res.error_sensor_names:
        kind, name, axis = parse_channel(ch, res.sensor_names)
        cols.append(res.strut_force[:, res.actuator_names.index(name)] if kind == "strut"
                    else res.sensor_acc[:, res.sensor_names.index(name), axis])
    return np.stack(cols, axis=1) if cols else np.zeros((len(res.time), 0))


def tone_figures(res: SimulationResult, switch_on: float, window: float = 1.0, zones=None) -> dict:
    """Attenuation [dB] per error channel of the true signals (:func:`true_error_signals`; last
    ``window`` s vs the ``window`` s before switch-on; ``read_attenuation_db``: the same of what the
    controller read, measurement noise and faults included),
    per zone over all its accelerometers (``zone_attenuation_db``, :func:`zone_attenuation`, with ``zones``),
    the times to -20 dB after switch-on (:func:`time_to_drop`: of the bΩ component, ``time_to_20db_s``,
    and of the raw error level, ``time_to_20db_raw_s``), the weights' settling time, and the ratio
    of front to rear actuator force amplitude at the end."""
    t, e, read = res.time, true_error_signals(res), res.error_signals
    if switch_on - window < 0 or t[-1] - window <= switch_on:
        raise ParameterError(f"tone run of {t[-1]:.2f} s too short for switch-on at {switch_on} s and a {window} s window")
    before = (t >= switch_on - window) & (t < switch_on)
    after = t >= t[-1] - window
    rms_b = np.sqrt(np.mean(e[before] ** 2, axis=0))
    rms_a = np.sqrt(np.mean(e[after] ** 2, axis=0))
    tone_level, raw_level = error_levels(res, e)
    amp = np.sqrt(2) * np.sqrt(np.mean(res.actuator_force[after] ** 2, axis=0))
    out = {"channels": list(res.error_sensor_names),
           "attenuation_db": (20 * np.log10(rms_a / rms_b)).tolist(),
           "read_attenuation_db": _db_ratio(np.mean(read[after] ** 2, axis=0), np.mean(read[before] ** 2, axis=0)),
           "time_to_20db_s": time_to_drop(t, tone_level, switch_on, window),
           "time_to_20db_raw_s": time_to_drop(t, raw_level, switch_on, window),
           "weights_settling_time_s": weights_settling_time(res, switch_on),
           "force_amplitude_n": dict(zip(res.actuator_names, amp.tolist())),
           "front_to_rear_force_ratio": float(amp[list(FRONT)].mean() / max(amp[list(REAR)].mean(), 1e-300))}
    if zones is not None:
        out["zone_attenuation_db"] = zone_attenuation(res, zones, switch_on, window)
    return out


def _db_ratio(after: np.ndarray, before: np.ndarray) -> list:
    """10 log10(after / before) per channel [dB]; None where either power is zero (a dead channel)."""
    return [float(10 * np.log10(a / b)) if a > 0 and b > 0 else None for a, b in zip(after, before)]


def error_levels(res: SimulationResult, e: np.ndarray, periods: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """(bΩ level (T,), raw level (T,)) of the error signals ``e`` (T, E): Σ over the error sensors of
    |bΩ phasor|² (demodulated over ``periods`` periods of rotor phase centred on each sample), and the
    mean power Σ e² over the same centred windows, periods of the run's median bΩ."""
    from davi.control.metrics import demodulate_signals
    t = res.time
    tone = np.sum(np.abs(demodulate_signals(res.phase, e, 1, periods)) ** 2, axis=1)
    f_hz = float(np.median(res.frequency_hz))
    n = max(int(round(periods / f_hz / (t[1] - t[0]))), 1)
    power = np.sum(e ** 2, axis=1)
    cum = np.concatenate([[0.0], np.cumsum(power)])
    idx = np.arange(len(t))
    lo, hi = np.clip(idx - n // 2, 0, len(t)), np.clip(idx - n // 2 + n, 0, len(t))
    return tone, (cum[hi] - cum[lo]) / np.maximum(hi - lo, 1)


def time_to_drop(t: np.ndarray, level: np.ndarray, switch_on: float, window: float = 1.0,
                 drop_db: float = 20.0) -> float | None:
    """Time after ``switch_on`` [s] from which ``level`` (a power) stays ``drop_db`` below its mean over the
    ``window`` s before switch-on, to the end of the run; None if it is not below at the end."""
    ref = np.mean(level[(t >= switch_on - window) & (t < switch_on)])
    above = (t >= switch_on) & (level > ref * 10.0 ** (-drop_db / 10.0))
    if not above.any():
        return 0.0
    last = np.flatnonzero(above)[-1]
    if last == len(t) - 1:
        return None
    return float(t[last + 1] - switch_on)


def weights_settling_time(res: SimulationResult, switch_on: float, fraction: float = 0.1) -> float:
    """Time after switch-on from which the weight vector stays within ``fraction`` of its final value [s]."""
    if not len(res.controller_time):
        return float("nan")
    w = res.controller_state
    dist = np.linalg.norm(w - w[-1], axis=1) / max(np.linalg.norm(w[-1]), 1e-300)
    outside = np.flatnonzero(dist > fraction)
    return float(res.controller_time[outside[-1]] - switch_on) if len(outside) else 0.0


def format_tone(figs: dict) -> str:
    """Console table of :func:`tone_figures`."""
    lines = [f"  {'error channel':18s}  {'attenuation [dB]':>16s}"]
    lines += [f"  {ch:18s}  {db:+16.2f}" for ch, db in zip(figs["channels"], figs["attenuation_db"])]
    def when(x):
        return f"{x:8.2f}" if x is not None else f"{'never':>8s}"

    lines += ["", f"  {'convergence after switch-on':44s}  {'time [s]':>8s}",
              f"  {'bΩ component of the errors 20 dB down':44s}  {when(figs['time_to_20db_s'])}",
              f"  {'raw error level 20 dB down':44s}  {when(figs['time_to_20db_raw_s'])}",
              f"  {'weights within 10 % of their final value':44s}  {when(figs['weights_settling_time_s'])}",
              "", f"  {'actuator':8s}  {'force amplitude [N]':>19s}"]
    lines += [f"  {k:8s}  {v:19.1f}" for k, v in figs["force_amplitude_n"].items()]
    lines.append(f"  front/rear force ratio {figs['front_to_rear_force_ratio']:.2f}")
    if "zone_attenuation_db" in figs:
        lines += ["", f"  {'zone (every accelerometer)':28s}  {'attenuation [dB]':>16s}"]
        lines += [f"  {z:28s}  {db:+16.2f}" for z, db in figs["zone_attenuation_db"].items()]
    return "\n".join(lines)


LEVEL_PERIODS = 3        # moving-RMS window of the tone plot, in periods of the tone


def tone_plot(res: SimulationResult, switch_on: float, path: Path) -> Path:
    """Write the PNG of :func:`tone_figure` to ``path``."""
    from davi.control.figure_style import save_figure
    return save_figure(tone_figure(res, switch_on), path)


def tone_figure(res: SimulationResult, switch_on: float):
    """Fig. 10: error levels in dB (a), FXLMS weights (b), actuator force amplitudes (c); switch-on marked."""
    from davi.control.figure_style import RUN_COLORS, RUN_DASHES, pyplot
    plt = pyplot()
    f_hz = float(np.median(res.frequency_hz)) if len(res.frequency_hz) else 17.0
    window = LEVEL_PERIODS / f_hz
    t = res.time
    before = (t >= switch_on - 1.0) & (t < switch_on)
    fig, ax = plt.subplots(3, 1, figsize=(11, 10), sharex=True)
    for i, name in enumerate(res.error_sensor_names):
        e = res.error_signals[:, i]
        ref = np.sqrt(np.mean(e[before] ** 2)) if before.any() else 1.0
        level = 20 * np.log10(np.maximum(moving_rms(t, e, window), 1e-300) / ref)
        ax[0].plot(t, level, lw=1.3, color=RUN_COLORS[i % 7], ls=RUN_DASHES[i % 7], label=name)
    ax[0].set_ylabel("error level [dB re the last\n1 s before switch-on]")
    ax[0].set_title(f"(a) error signals: moving RMS over {LEVEL_PERIODS} periods ({window * 1000:.0f} ms)",
                    fontsize=10, loc="left")
    if len(res.controller_time):
        w = res.controller_state
        for k in range(w.shape[1]):
            act = res.actuator_names[k // 2] if k // 2 < len(res.actuator_names) else f"#{k // 2}"
            part = "cos" if k % 2 == 0 else "sin"
            ax[1].plot(res.controller_time, w[:, k], lw=1.2, color=RUN_COLORS[(k // 2) % 7],
                       ls="-" if k % 2 == 0 else "--", label=f"{act} {part} component")
    ax[1].set_ylabel("FXLMS weight [N]")
    ax[1].set_title("(b) FXLMS weights: cos and sin components of each actuator's command "
                    "y = w_cos cos(phase) + w_sin sin(phase)", fontsize=10, loc="left")
    for i, name in enumerate(res.actuator_names):
        amp = np.sqrt(2) * moving_rms(t, res.actuator_force[:, i], window)
        ax[2].plot(t, amp, lw=1.6 if i % 2 == 0 else 1.2, color=RUN_COLORS[i % 7], ls=RUN_DASHES[i % 7],
                   label=f"{name}")
    ax[2].set_ylabel("force amplitude [N]")
    ax[2].set_title(f"(c) actuator force amplitudes (√2 × moving RMS over {LEVEL_PERIODS} periods); "
                    "FR and FL nearly coincide by symmetry", fontsize=10, loc="left")
    ax[2].set_xlabel("time [s]")
    for a in ax:
        a.axvline(switch_on, color="k", lw=1.0, ls=":", label=f"controller switched on, t = {switch_on:g} s")
        a.legend(fontsize=8, ncol=3, loc="upper left" if a is ax[1] else "best")
        a.grid(alpha=0.3)
    cid = res.meta.get("controller_id")
    who = f"controller {cid} ({res.meta.get('controller_label', '')})" if cid else res.meta.get("label", "")
    fig.suptitle(f"Switch-on on a fixed {f_hz:g} Hz bΩ tone, {who}, {res.meta.get('preset', '')} preset",
                 fontsize=12)
    fig.tight_layout()
    return fig
