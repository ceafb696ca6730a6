"""The study's time histories figure: zone RMS envelopes and actuator force versus time (and bΩ).

:class:`PreparedHistories` makes it in steps for a study's figure process: the axes and each run's
envelopes while the runs compute (as each result is saved), with the first of them the frame
(titles, time axes, bΩ axis: :func:`history_frame`) rendered or read from the cache; at the end
only the y axes, the lines, the spines and the legend are drawn over it (Agg blitting). The picture
is that of :func:`time_histories_figure` in one go.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from davi.control.figure_style import PASSIVE_STYLE, pyplot, run_style, save_figure, write_canvas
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


SAVE_DPI = 110                # the saved resolution, also the figure's: the prepared frame is drawn at it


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


def history_inputs(study: dict) -> tuple:
    """What of ``study`` the time histories' curves and styles depend on (two studies with the same share them)."""
    return (json.dumps(study["zones"], sort_keys=True),
            tuple((lab, run_title(lab, entry)) for lab, entry in _runs(study)),
            study["preset"], load_case_text(study))


class PreparedHistories:
    """The time histories of an expected study (its :func:`history_inputs`), prepared while the runs
    compute: the axes made now; each run's curves as its result comes (:meth:`add`); with the first
    ones, the frame (:func:`history_frame`, the time axis' limits) rendered without what depends on
    the runs' levels (the y axes, the lines, the spines over them, the legend over them), or its
    picture read from the cache (:func:`frame_picture`). :meth:`save` draws only those over it."""

    def __init__(self, study: dict):
        self.inputs, self.zones = history_inputs(study), study["zones"]
        self.head = {"preset": study["preset"], "load_case": study["load_case"]}     # what the frame's suptitle says
        self.controlled = {lab for lab, entry in _runs(study) if entry is not None}
        self.figure = history_axes(pyplot())
        self.runs = {lab: (k, entry) for k, (lab, entry) in enumerate(_runs(study))}
        self.curves: dict = {}
        self.lines: dict = {}      # {label: its lines}, drawn over the frame as each run comes
        self.frame = None          # (t_ref, f_ref, x limits, picture) once the first curves are in

    def add(self, label: str, res) -> None:
        """Reduce run ``label``'s result to its curves now (and, with the first, render the frame), and
        make its lines."""
        self.curves[label] = history_curves(res, self.zones, label in self.controlled)
        if self.frame is None:
            self.frame = self._render_frame(self.curves[label])
            for ax in self.figure[1]:            # the y axes' ticks made ahead (each drawing reuses them)
                ax.yaxis.get_major_ticks(12)
        if label in self.runs:
            k, entry = self.runs[label]
            self.lines[label] = run_lines(self.figure[1], k, label, entry, self.curves[label])

    def _render_frame(self, run: dict):
        """(t_ref, f_ref, x limits, picture) of the frame on run ``run``'s time grid and bΩ (all runs
        share them): the x limits are those the run's lines give (every run's, when they span the
        same times), the picture is the frame without the y axes and spines."""
        fig, axes = self.figure
        t, f = np.asarray(run["time"]), np.asarray(run["frequency_hz"])
        probe = [ax.plot(t, level)[0] for ax, level in zip(axes, run["levels"])]
        xlim = axes[0].get_xlim()                # autoscaled on these lines, as on every run's
        for line in probe:
            line.remove()
        axes[0].set_xlim(*xlim)
        history_frame(fig, axes, self.head, t, f)
        return t, f, xlim, frame_picture(fig, axes, self.inputs, t, f)

    def fits(self, study: dict) -> bool:
        """Whether ``study``'s time histories have these axes and curves (the same runs, titles and zones)."""
        return history_inputs(study) == self.inputs

    def save(self, out: Path, study: dict, results: dict | None = None) -> Path:
        """Write ``out/time_histories.png`` of ``study`` (which :meth:`fits`) once; the figure is closed after.
        Over the frame's picture where the passive run has its time grid and bΩ and the lines give
        its x limits; else drawn in one go."""
        fig, axes = self.figure
        curves = _all_curves(out, study, results, self.curves)
        passive = curves["passive"]
        path = out / "time_histories.png"

        def in_one_go():                         # the lines again in the study's order, then the whole drawing
            for line in [ln for lines in self.lines.values() for ln in lines]:
                line.remove()
            if self.frame is None:
                history_frame(fig, axes, study, passive["time"], passive["frequency_hz"])
            history_lines(axes, study, curves)
            for ax in axes:
                ax.relim()
            return save_figure(fig, path, dpi=SAVE_DPI, tight=False)
        if self.frame is None:
            return in_one_go()
        t_ref, f_ref, xlim, picture = self.frame
        for lab, (k, entry) in self.runs.items():      # the runs not added (read here)
            if lab not in self.lines:
                self.lines[lab] = run_lines(axes, k, lab, entry, curves[lab])
        ordered = [self.lines[lab] for lab in self.runs]          # the study's order
        legend = history_legend(axes, [lines[0] for lines in ordered])
        for ax in axes:                          # the limits of the lines now there (not the frame's probe)
            ax.relim()
        axes[0].set_autoscalex_on(True)          # the limits every run's lines give, as the one-shot drawing
        same = (np.array_equal(passive["time"], t_ref) and np.array_equal(passive["frequency_hz"], f_ref)
                and axes[0].get_xlim() == xlim)
        if not same:                             # another frame: drawn in one go
            legend.remove()
            return in_one_go()
        np.asarray(fig.canvas.get_renderer().buffer_rgba())[...] = picture
        for ax in axes:
            ax.get_ylim()                        # autoscaled on the lines now there
            # in the one-shot drawing's order: by zorder, then lines (in the study's order), spines,
            # the y axis and the legend, as the axes' children come
            late = ([ln for lines in ordered for ln in lines if ln.axes is ax] + list(ax.spines.values())
                    + [ax.yaxis] + ([legend] if ax is axes[0] else []))
            for artist in sorted(late, key=lambda a: a.get_zorder()):
                fig.draw_artist(artist)
        return write_canvas(fig, path, SAVE_DPI)

    def close(self) -> None:
        """Close the figure (when it is not used)."""
        import matplotlib.pyplot as plt
        plt.close(self.figure[0])


def frame_picture(fig, axes, inputs: tuple, t_ref: np.ndarray, f_ref: np.ndarray) -> np.ndarray:
    """(H, W, 4) uint8 picture of the time histories' frame (:func:`history_frame` on the axes, their x
    limits set) without the axes' y axes and spines: rendered once per frame (its :func:`history_inputs`,
    time grid, bΩ and x limits, matplotlib's version, this code) and kept in the cache
    (``history-frame`` in ``$DAVI_CACHE``, about 8 MB): its text and axes cost about 0.15 s."""
    import hashlib
    import sys
    import matplotlib
    from davi.model.cache import get_or_compute
    hidden = [a for ax in axes for a in (ax.yaxis, *ax.spines.values())]

    def render() -> dict:
        for a in hidden:
            a.set_visible(False)
        try:
            fig.canvas.draw()
        finally:
            for a in hidden:
                a.set_visible(True)
        return {"rgba": np.asarray(fig.canvas.buffer_rgba()).copy()}
    grid = hashlib.sha256(np.ascontiguousarray(t_ref, dtype=float).tobytes()
                          + np.ascontiguousarray(f_ref, dtype=float).tobytes()).hexdigest()
    here = Path(__file__).parent
    key = {"histories": list(inputs), "grid": grid, "xlim": list(axes[0].get_xlim()),
           "matplotlib": matplotlib.__version__, "size_px": list(fig.canvas.get_width_height()), "dpi": fig.dpi}
    sources = [here / "time_histories.py", here / "study_figures.py", here / "figure_style.py"]
    return get_or_compute("history-frame", key, sources, render,
                          log=lambda m: print(m, file=sys.stderr, flush=True))["rgba"]
