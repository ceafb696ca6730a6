"""The study's time histories figure: zone RMS envelopes and actuator force versus time (and bΩ)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from davi.control.figure_style import PASSIVE_STYLE, pyplot, run_style, save_figure
from davi.control.metrics import moving_rms
from davi.control.study_figures import ZONES, _controllers, _result, load_case_text, run_title

ENVELOPE_WINDOW_S = 0.25      # moving-RMS window of the time histories
WIDTH_IN, HEIGHT_IN = 12.0, 13.0      # fixed margins [in] (no layout engine): suptitle, top bΩ axis, titles, labels


def _frequency_axis(ax, t: np.ndarray, f: np.ndarray) -> None:
    """Secondary x axis on top: bΩ(t) of the sweep (t -> f by the run's own frequency history)."""
    if len(t) < 2 or not np.all(np.diff(f) > 0):
        return

    def interp(x, xp, fp):       # linear inside, continued with the end slopes outside (the axis margins)
        x = np.asarray(x, dtype=float)
        y = np.interp(x, xp, fp)
        lo, hi = (fp[1] - fp[0]) / (xp[1] - xp[0]), (fp[-1] - fp[-2]) / (xp[-1] - xp[-2])
        return np.where(x < xp[0], fp[0] + lo * (x - xp[0]), np.where(x > xp[-1], fp[-1] + hi * (x - xp[-1]), y))

    sec = ax.secondary_xaxis("top", functions=(lambda x: interp(x, t, f), lambda y: interp(y, f, t)))
    sec.set_xlabel("bΩ [Hz]", fontsize=9)


SAVE_DPI = 110                # the saved resolution, also the figure's


def time_histories(out: Path, study: dict, results: dict | None = None) -> Path:
    """Write ``out/time_histories.png`` (:func:`time_histories_figure`)."""
    return save_figure(time_histories_figure(out, study, results), out / "time_histories.png", dpi=SAVE_DPI,
                       tight=False)


def history_axes(plt):
    """(figure, axes) of the time histories: a row per zone and one for the forces, sharing time."""
    return plt.subplots(len(ZONES) + 1, 1, figsize=(WIDTH_IN, HEIGHT_IN), sharex=True, dpi=SAVE_DPI,
                        gridspec_kw=dict(left=0.75 / WIDTH_IN, right=1 - 0.15 / WIDTH_IN, top=1 - 1.1 / HEIGHT_IN,
                                         bottom=0.55 / HEIGHT_IN, hspace=0.16))


def history_curves(res, zones: dict, controlled: bool) -> dict:
    """What the time histories draw of a run: its time, bΩ, each zone's envelope and (``controlled``)
    the largest actuator force amplitude."""
    levels = []
    for zone in ZONES:
        idx = [res.sensor_names.index(p) for p in zones[zone]]
        level = np.sqrt(np.mean(np.sum(res.sensor_acc[:, idx] ** 2, axis=2), axis=1))
        levels.append(moving_rms(res.time, level, ENVELOPE_WINDOW_S))
    force = (moving_rms(res.time, res.actuator_force, ENVELOPE_WINDOW_S).max(axis=1) * np.sqrt(2) if controlled
             else None)
    return {"time": res.time, "frequency_hz": res.frequency_hz, "levels": levels, "force": force}


def _runs(study: dict) -> list:
    return [("passive", None)] + [(f"controller_{k}", v) for k, v in _controllers(study)]


def history_frame(fig, axes, study: dict, t_ref: np.ndarray, f_ref: np.ndarray) -> None:
    """What the time histories draw besides the runs' lines: the titles and labels, the grid, the bΩ
    axis of the time grid ``t_ref`` with its bΩ ``f_ref`` (the passive run's), the suptitle."""
    for ax, zone in zip(axes, ZONES):
        ax.set_ylabel(f"{zone} RMS |a| [m/s²]")
        ax.set_title(f"{zone} zone: RMS over its points of |a|, moving RMS over {ENVELOPE_WINDOW_S:g} s",
                     fontsize=10, loc="left")
    axes[-1].set_ylabel("force amplitude [N]")
    axes[-1].set_title(f"largest of the four actuator force amplitudes (√2 × moving RMS over {ENVELOPE_WINDOW_S:g} s)",
                       fontsize=10, loc="left")
    axes[-1].set_xlabel("time [s]")
    _frequency_axis(axes[0], t_ref, f_ref)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(f"Sweep time histories ({study['preset']} preset): {load_case_text(study)}", fontsize=12,
                 y=1 - 0.12 / HEIGHT_IN, va="top")


def run_lines(axes, k: int, lab: str, entry: dict | None, run: dict) -> list:
    """The lines of the ``k``-th run of the study (label ``lab``, ``entry`` None when passive) from its
    :func:`history_curves`: one per zone, and the force (controlled runs)."""
    style = dict(PASSIVE_STYLE if entry is None else run_style(k - 1), label=run_title(lab, entry))
    lines = [ax.plot(run["time"], level, **style)[0] for ax, level in zip(axes, run["levels"])]
    if entry is not None:
        lines += axes[-1].plot(run["time"], run["force"], **style)
    return lines


def history_legend(axes, handles=None):
    """The legend of the runs (``handles``: the cockpit axes' lines in the study's order, when they
    were not drawn in that order)."""
    return axes[0].legend(handles=handles, fontsize=8, ncol=2, loc="upper left")


def history_lines(axes, study: dict, curves: dict):
    """Every run's lines ({label: :func:`history_curves`}) and the legend (returned)."""
    for k, (lab, entry) in enumerate(_runs(study)):
        run_lines(axes, k, lab, entry, curves[lab])
    return history_legend(axes)


def _all_curves(out: Path, study: dict, results: dict | None, have: dict) -> dict:
    """{label: curves} of every run of ``study``: those in ``have``, the others from ``results`` or ``out``."""
    return {lab: have.get(lab) or history_curves(_result(out, results, lab), study["zones"], entry is not None)
            for lab, entry in _runs(study)}


def time_histories_figure(out: Path, study: dict, results: dict | None = None):
    """Zone RMS envelopes and the largest actuator force amplitude versus time (and bΩ) for every run."""
    fig, axes = history_axes(pyplot())
    curves = _all_curves(out, study, results, {})
    history_frame(fig, axes, study, curves["passive"]["time"], curves["passive"]["frequency_hz"])
    history_lines(axes, study, curves)
    return fig
