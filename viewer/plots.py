"""Matplotlib figures rendered once to RGB arrays for ``gui.add_image`` (Agg, no pyplot state)."""
from __future__ import annotations

import dataclasses

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

MARK_COLOR = np.array([220, 30, 30], np.uint8)


def figure_image(fig: Figure) -> np.ndarray:
    """Render a figure to (H, W, 3) uint8."""
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[:, :, :3].copy()


def transfer_function_image(freq_hz, transmissibility, accelerance, antiresonance_hz) -> np.ndarray:
    """Passive transmissibility and mean cabin accelerance vs frequency, anti-resonance marked."""
    fig = Figure(figsize=(4.2, 3.6), dpi=100, layout="constrained")
    ax_tr, ax_acc = fig.subplots(2, 1, sharex=True)
    ax_tr.semilogy(freq_hz, np.abs(transmissibility), color="C0")
    ax_tr.set_ylabel("transmissibility [-]")
    ax_acc.semilogy(freq_hz, np.abs(accelerance), color="C1")
    ax_acc.set_ylabel("accelerance [m/s²/N]")
    ax_acc.set_xlabel("frequency [Hz]")
    for ax in (ax_tr, ax_acc):
        ax.axvline(antiresonance_hz, color="C3", ls="--", lw=1)
        ax.grid(True, which="both", alpha=0.3)
    ax_tr.set_title(f"passive; anti-resonance {antiresonance_hz:.2f} Hz", fontsize=9)
    return figure_image(fig)


def colorbar_image(vmin: float, vmax: float, cmap: str, label: str) -> np.ndarray:
    """A horizontal colour bar with its label (units)."""
    import matplotlib

    fig = Figure(figsize=(4.2, 0.9), dpi=100, layout="constrained")
    ax = fig.add_subplot()
    norm = matplotlib.colors.Normalize(vmin=vmin, vmax=vmax if vmax > vmin else vmin + 1.0)
    fig.colorbar(matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap), cax=ax,
                 orientation="horizontal", label=label)
    return figure_image(fig)


@dataclasses.dataclass(frozen=True)
class TimePlot:
    """A rendered time-history figure and where its time axis lies in pixels.

    image: (H, W, 3) uint8; t_range: (t0, t1) [s]; x_px: (x0, x1) pixel columns of
    t0 and t1; rows: list of (top, bottom) pixel rows of each axes.
    """

    image: np.ndarray
    t_range: tuple
    x_px: tuple
    rows: list
    title: str = ""


def _axes_pixels(fig: Figure, ax, t_range) -> tuple:
    """Pixel column of t0, t1 and the (top, bottom) rows of ``ax`` in the rendered image."""
    height = fig.canvas.get_width_height()[1]
    (x0, y0), (x1, y1) = ax.transData.transform([(t_range[0], ax.get_ylim()[0]),
                                                 (t_range[1], ax.get_ylim()[1])])
    return (x0, x1), (int(height - max(y0, y1)), int(height - min(y0, y1)))


def run_plot(result) -> TimePlot:
    """Actuator forces [N] and error signals [m/s²] of one result vs time; a run without actuator
    force (passive) shows the vertical acceleration of its first accelerometers instead."""
    t = result.time
    n_err = result.error_signals.shape[1]
    forced = bool(np.any(result.actuator_force))
    fig = Figure(figsize=(4.2, 3.8 if n_err else 2.4), dpi=100, layout="constrained")
    axes = fig.subplots(2 if n_err else 1, 1, sharex=True, squeeze=False)[:, 0]
    if forced:
        for j, name in enumerate(result.actuator_names):
            axes[0].plot(t, result.actuator_force[:, j], lw=0.7, label=name)
        axes[0].set_ylabel("actuator force [N]")
        title = result.label
    else:
        for j, name in enumerate(result.sensor_names[:4]):
            axes[0].plot(t, result.sensor_acc[:, j, 2], lw=0.6, label=name)
        axes[0].set_ylabel("vertical acc. [m/s²]")
        title = f"{result.label}: no actuator force (passive)"
    axes[0].set_title(title, fontsize=9)
    axes[0].legend(fontsize=7, ncol=4, loc="upper right")
    if n_err:
        step = max(1, n_err // 8)
        for j in range(0, n_err, step):
            axes[1].plot(t, result.error_signals[:, j], lw=0.6,
                         label=result.error_sensor_names[j])
        axes[1].set_ylabel("error [m/s²]")
        axes[1].legend(fontsize=6, ncol=4, loc="upper right")
    axes[-1].set_xlabel("time [s]")
    t_range = (float(t[0]), float(t[-1])) if len(t) else (0.0, 1.0)
    for ax in axes:
        ax.set_xlim(*t_range)
        ax.grid(True, alpha=0.3)
    FigureCanvasAgg(fig).draw()
    spans = [_axes_pixels(fig, ax, t_range) for ax in axes]
    image = figure_image(fig)
    return TimePlot(image=image, t_range=t_range, x_px=spans[0][0], rows=[s[1] for s in spans], title=title)


def mark_time(plot: TimePlot, t: float) -> np.ndarray:
    """Copy of the plot image with a vertical line at time t (cheap: pure numpy)."""
    image = plot.image.copy()
    (t0, t1), (x0, x1) = plot.t_range, plot.x_px
    frac = (t - t0) / (t1 - t0) if t1 > t0 else 0.0
    col = int(round(x0 + np.clip(frac, 0.0, 1.0) * (x1 - x0)))
    col = min(max(col, 0), image.shape[1] - 2)
    for top, bottom in plot.rows:
        image[max(top, 0):max(bottom, 0), col:col + 2] = MARK_COLOR
    return image
