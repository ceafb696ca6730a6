"""The RMS maps drawn in two steps: what does not depend on the results while the runs compute, the
rest when they are done.

:class:`PreparedMaps` builds the figure's frame (:func:`~davi.control.study_figures.rms_maps_frame`:
layout, titles, axes, views' names, legend) and renders it once without the error sensors' markers;
:meth:`PreparedMaps.save` then restores that picture, adds the skins' images and the colour bars
(:func:`~davi.control.study_figures.rms_maps_fill`) and draws only them and the markers over it
(Agg blitting) before writing the PNG as ``savefig`` does. The picture is the one-shot drawing's
except where a frame artist lies under a skin's opaque pixels (none with the fixed layout). The
frame's picture is rendered once and cached (:func:`frame_picture`).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from davi.control.figure_style import write_canvas
from davi.control.study_figures import MAP_DPI, map_inputs, map_rms, rms_maps_fill, rms_maps_frame, scene_digest


class PreparedMaps:
    """The RMS maps of studies drawing :func:`map_inputs` of ``study``, their frame rendered ahead."""

    def __init__(self, study: dict, scene_file: Path):
        self.inputs, self.scene_file = map_inputs(study), scene_file
        self.rms: dict = {}              # {label: map_rms} of the runs given to add()
        self.frame = rms_maps_frame(study, scene_file)
        self.background = frame_picture(self.frame, self.inputs, scene_file)

    def add(self, label: str, res) -> None:
        """Reduce a run's result to its map values now (while the other runs compute)."""
        self.rms[label] = map_rms(self.scene_file, res)

    def fits(self, study: dict) -> bool:
        """Whether ``study``'s maps have this frame (the same runs, titles and load case)."""
        return map_inputs(study) == self.inputs

    def save(self, out: Path, study: dict, results: dict | None = None) -> Path:
        """Write ``out/rms_maps.png`` of ``study`` (which :meth:`fits`) once; the figure is closed after."""
        fig = self.frame["figure"]
        canvas = fig.canvas
        np.asarray(canvas.get_renderer().buffer_rgba())[...] = self.background
        images, bars = rms_maps_fill(self.frame, out, study, self.scene_file, results, self.rms)
        for artist in images + self.frame["markers"] + bars:       # in the one-shot drawing's order
            fig.draw_artist(artist)
        return write_canvas(fig, out / "rms_maps.png", MAP_DPI)


def frame_picture(frame: dict, inputs: tuple, scene_file: Path) -> np.ndarray:
    """(H, W, 4) uint8 picture of an :func:`rms_maps_frame` without its markers: rendered once per
    frame (its :func:`map_inputs`, the scene, matplotlib's version, this code) and kept in the cache
    (``rms-maps-frame`` in ``$DAVI_CACHE``, about 10 MB): the drawing of its text and axes costs
    0.4-0.6 s."""
    import sys
    import matplotlib
    from davi.model.cache import get_or_compute
    fig = frame["figure"]

    def render() -> dict:
        for m in frame["markers"]:
            m.set_visible(False)
        fig.canvas.draw()
        for m in frame["markers"]:
            m.set_visible(True)
        return {"rgba": np.asarray(fig.canvas.buffer_rgba()).copy()}
    here = Path(__file__).parent
    key = {"maps": list(inputs), "scene": scene_digest(Path(scene_file)), "matplotlib": matplotlib.__version__,
           "size_px": list(fig.canvas.get_width_height()), "dpi": fig.dpi}
    sources = [here / "prepared_maps.py", here / "study_figures.py", here / "figure_style.py"]
    return get_or_compute("rms-maps-frame", key, sources, render,
                          log=lambda m: print(m, file=sys.stderr, flush=True))["rgba"]
