"""RMS acceleration maps over the fuselage for each result, absolute or relative to passive."""
from __future__ import annotations

import numpy as np

from . import geometry, plots

RMS_ABS = "RMS acceleration [m/s²]"
RMS_CHANGE = "change vs passive [%]"
ABS_CMAP, CHANGE_CMAP = "viridis", "RdBu_r"


class RmsMaps:
    """Per-vertex RMS of every result; colours, colour bars and GLBs built on demand and cached.

    values: result index -> (Nv,) [m/s²]; the absolute map shares one colour range over
    all results so that runs compare; the change map is symmetric about 0 %.
    """

    def __init__(self, scene, results):
        self.scene = scene
        self.labels = [r.label for r in results]
        self.values = [geometry.rms_from_second_moment(scene.fuselage_C, r.qdd_second_moment)
                       for r in results]
        self.passive = self.labels.index("passive") if "passive" in self.labels else None
        self._cache: dict = {}

    @property
    def kinds(self) -> list[str]:
        return [RMS_ABS] if self.passive is None else [RMS_ABS, RMS_CHANGE]

    def field(self, index: int, kind: str) -> np.ndarray:
        """(Nv,) values shown for result ``index``: RMS [m/s²] or change vs passive [%]."""
        if kind == RMS_CHANGE:
            return geometry.percent_change(self.values[index], self.values[self.passive])
        return self.values[index]

    def color_range(self, kind: str) -> tuple[float, float, str]:
        """(vmin, vmax, colormap) shared by all results for ``kind``."""
        if kind == RMS_CHANGE:
            peaks = [np.nanmax(np.abs(self.field(i, kind)), initial=0.0)
                     for i in range(len(self.values))]
            span = float(min(max(max(peaks, default=0.0), 1.0), 100.0))
            return -span, span, CHANGE_CMAP
        vmax = max((float(v.max(initial=0.0)) for v in self.values), default=1.0)
        return 0.0, vmax, ABS_CMAP

    def glb(self, index: int, kind: str) -> bytes:
        key = ("glb", index, kind)
        if key not in self._cache:
            vmin, vmax, cmap = self.color_range(kind)
            colors = geometry.rms_colors(self.field(index, kind), vmin, vmax, cmap)
            self._cache[key] = geometry.colored_glb(self.scene.fuselage_vertices,
                                                    self.scene.fuselage_faces, colors)
        return self._cache[key]

    def colorbar(self, kind: str) -> np.ndarray:
        key = ("bar", kind)
        if key not in self._cache:
            vmin, vmax, cmap = self.color_range(kind)
            self._cache[key] = plots.colorbar_image(vmin, vmax, cmap, kind)
        return self._cache[key]

    def summary(self, index: int, kind: str) -> str:
        """Markdown line: mean and max of the shown field, and the passive reference."""
        values = self.field(index, kind)
        unit = "%" if kind == RMS_CHANGE else "m/s²"
        text = (f"**{self.labels[index]}**: mean {np.nanmean(values):.3g} {unit}, "
                f"max {np.nanmax(values):.3g} {unit} over {len(values)} vertices")
        if self.passive is not None and index != self.passive:
            ratio = np.mean(self.values[index]) / max(np.mean(self.values[self.passive]), 1e-300)
            text += f"; mean RMS vs passive {100 * (ratio - 1):+.1f} %"
        return text
