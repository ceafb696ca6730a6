"""The study's time histories figure: zone RMS envelopes and actuator force versus time (and bΩ).

:class:`PreparedHistories` makes it in two steps for a study's figure process: the axes and each
run's envelopes while the runs compute (as each result is saved), the lines and the drawing at
the end; the picture is that of :func:`time_histories_figure` in one go.
"""
from __future__ import annotations

import json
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


def time_histories(out: Path, study: dict, results: dict | None = None) -> Path:
    """Write ``out/time_histories.png`` (:func:`time_histories_figure`)."""
    return save_figure(time_histories_figure(out, study, results), out / "time_histories.png", dpi=110, tight=False)


def history_axes(plt):
    """(figure, axes) of the time histories: a row per zone and one for the forces, sharing time."""
    return plt.subplots(len(ZONES) + 1, 1, figsize=(WIDTH_IN, HEIGHT_IN), sharex=True,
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


def time_histories_figure(out: Path, study: dict, results: dict | None = None, prepared=None):
    """Zone RMS envelopes and the largest actuator force amplitude versus time (and bΩ) for every run;
    ``prepared``: a :class:`PreparedHistories` that :meth:`~PreparedHistories.fits` ``study`` (its axes
    and the curves it has)."""
    fig, axes = prepared.figure if prepared is not None else history_axes(pyplot())
    curves = prepared.curves if prepared is not None else {}
    t_ref = f_ref = None
    for k, (lab, entry) in enumerate(_runs(study)):
        run = curves.get(lab) or history_curves(_result(out, results, lab), study["zones"], entry is not None)
        style = dict(PASSIVE_STYLE if entry is None else run_style(k - 1), label=run_title(lab, entry))
        if t_ref is None:
            t_ref, f_ref = run["time"], run["frequency_hz"]
        for ax, level in zip(axes, run["levels"]):
            ax.plot(run["time"], level, **style)
        if entry is not None:
            axes[-1].plot(run["time"], run["force"], **style)
    for ax, zone in zip(axes, ZONES):
        ax.set_ylabel(f"{zone} RMS |a| [m/s²]")
        ax.set_title(f"{zone} zone: RMS over its points of |a|, moving RMS over {ENVELOPE_WINDOW_S:g} s",
                     fontsize=10, loc="left")
    axes[-1].set_ylabel("force amplitude [N]")
    axes[-1].set_title(f"largest of the four actuator force amplitudes (√2 × moving RMS over {ENVELOPE_WINDOW_S:g} s)",
                       fontsize=10, loc="left")
    axes[-1].set_xlabel("time [s]")
    _frequency_axis(axes[0], t_ref, f_ref)
    axes[0].legend(fontsize=8, ncol=2, loc="upper left")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(f"Sweep time histories ({study['preset']} preset): {load_case_text(study)}", fontsize=12,
                 y=1 - 0.12 / HEIGHT_IN, va="top")
    return fig


def history_inputs(study: dict) -> tuple:
    """What of ``study`` the time histories' curves and styles depend on (two studies with the same share them)."""
    return (json.dumps(study["zones"], sort_keys=True),
            tuple((lab, run_title(lab, entry)) for lab, entry in _runs(study)))


class PreparedHistories:
    """The time histories of an expected study (its :func:`history_inputs`), prepared while the runs
    compute: the axes made now, each run's curves as its result comes (:meth:`add`)."""

    def __init__(self, study: dict):
        self.inputs, self.zones = history_inputs(study), study["zones"]
        self.controlled = {lab for lab, entry in _runs(study) if entry is not None}
        self.figure = history_axes(pyplot())
        self.curves: dict = {}

    def add(self, label: str, res) -> None:
        """Reduce run ``label``'s result to its curves now."""
        self.curves[label] = history_curves(res, self.zones, label in self.controlled)

    def fits(self, study: dict) -> bool:
        """Whether ``study``'s time histories have these axes and curves (the same runs, titles and zones)."""
        return history_inputs(study) == self.inputs

    def save(self, out: Path, study: dict, results: dict | None = None) -> Path:
        """Write ``out/time_histories.png`` of ``study`` (which :meth:`fits`) once; the figure is closed after."""
        return save_figure(time_histories_figure(out, study, results, self), out / "time_histories.png", dpi=110,
                           tight=False)

    def close(self) -> None:
        """Close the figure (when it is not used)."""
        import matplotlib.pyplot as plt
        plt.close(self.figure[0])
