"""RMS acceleration maps over the fuselage, absolute or relative to passive, and the zone figures of
the study table.

The maps are per mesh vertex (from each run's second moment of q̈); the zone figures are the
study table's: a zone's RMS is the square root of the mean over the zone's accelerometers and over
the run of |a|² (three axes), and its change is RMS_controlled / RMS_passive - 1.
"""
from __future__ import annotations

import numpy as np

from . import geometry, plots
from .results_store import LRU

RMS_ABS = "RMS acceleration [m/s²]"
RMS_CHANGE = "change vs passive [dB]"
ABS_CMAP, CHANGE_CMAP = "viridis", "coolwarm"   # coolwarm: its middle is grey, not the background white
CHANGE_SPAN_DB = (3.0, 40.0)      # the change map's symmetric range: the run's largest |change|, within these


def zone_rms(result, zones: dict | None = None) -> dict[str, float]:
    """{zone: RMS [m/s²]} as the study table computes it; ``zones`` maps a zone to its accelerometer
    names (default: "global", every accelerometer; names the run lacks are left out).

    The mean square is the run's statistic over every solver step (``stat.mean_square.sensor_acc``)
    when the file has a finite one, else the mean over its stored samples."""
    names = list(result.sensor_names)
    mean_square = result.arrays.get("stat.mean_square.sensor_acc")
    if mean_square is None or not np.all(np.isfinite(mean_square)):
        mean_square = np.mean(np.asarray(result.sensor_acc, dtype=np.float64) ** 2, axis=0)
    out = {}
    for zone, points in (zones or {"global": names}).items():
        idx = [names.index(p) for p in points if p in names]
        if idx:
            out[zone] = float(np.sqrt(np.mean(np.sum(mean_square[idx], axis=1))))
    return out


def zone_change_pct(result, passive, zones: dict | None = None) -> dict[str, float]:
    """{zone: 100 (RMS / RMS_passive - 1)} [%], the study table's rms_change_pct."""
    ours, ref = zone_rms(result, zones), zone_rms(passive, zones)
    return {z: 100.0 * (ours[z] / ref[z] - 1.0) for z in ref if z in ours and ref[z] > 0}


class RmsMaps:
    """Per-vertex RMS of the runs of a :class:`~davi.viewer.results_store.ResultStore`, computed
    when a run is first shown; colours, colour bars and GLBs made on demand (the last few kept).

    The absolute map's range is 0 to the larger peak of the shown run and the passive one, so a run
    compares with passive; the change map [dB] is symmetric about 0. ``zones``: the study's zones
    (study.json), for the table's figures.
    """

    def __init__(self, scene, store, zones: dict | None = None):
        self.scene, self.store, self.zones = scene, store, zones
        self._values = LRU(64)
        self._made = LRU(16)

    @property
    def labels(self) -> list[str]:
        return self.store.options

    @property
    def passive(self) -> int | None:
        return self.store.passive

    @property
    def kinds(self) -> list[str]:
        return [RMS_ABS] if self.passive is None else [RMS_ABS, RMS_CHANGE]

    def values(self, index: int) -> np.ndarray | None:
        """(Nv,) vertex RMS [m/s²] of run ``index``; None if its second moment is not finite."""
        def make():
            result = self.store.get(index)
            if not result.rms_ok:
                return None
            return geometry.rms_from_second_moment(self.scene.fuselage_C, result.qdd_second_moment)
        return self._values.get_or_make(index, make)

    def field(self, index: int, kind: str) -> np.ndarray | None:
        """(Nv,) values shown for run ``index``: RMS [m/s²] or change vs passive [dB] (None: no map)."""
        values = self.values(index)
        if kind != RMS_CHANGE or values is None:
            return values
        reference = self.values(self.passive)
        return None if reference is None else geometry.db_change(values, reference)

    def color_range(self, index: int, kind: str) -> tuple[float, float, str]:
        """(vmin, vmax, colormap) of run ``index``'s map."""
        field = self.field(index, kind)
        if kind == RMS_CHANGE:
            peak = float(np.nanmax(np.abs(field), initial=0.0)) if field is not None else 0.0
            span = float(np.clip(peak, *CHANGE_SPAN_DB))
            return -span, span, CHANGE_CMAP
        runs = [index] if self.passive is None else [index, self.passive]
        peaks = [float(v.max(initial=0.0)) for v in map(self.values, runs) if v is not None]
        return 0.0, max(peaks, default=0.0) or 1.0, ABS_CMAP

    def glb(self, index: int, kind: str) -> bytes | None:
        """The colour-mapped fuselage of run ``index`` (None when it has no map)."""
        def make():
            field = self.field(index, kind)
            if field is None:
                return None
            vmin, vmax, cmap = self.color_range(index, kind)
            colors = geometry.rms_colors(field, vmin, vmax, cmap)
            return geometry.colored_glb(self.scene.fuselage_vertices, self.scene.fuselage_faces, colors)
        return self._made.get_or_make(("glb", index, kind), make)

    def colorbar(self, index: int, kind: str) -> np.ndarray:
        vmin, vmax, cmap = self.color_range(index, kind)
        label = kind if kind == RMS_CHANGE or self.passive is None else f"{kind}, scale of this run and passive"
        return self._made.get_or_make(("bar", vmin, vmax, kind),
                                      lambda: plots.colorbar_image(vmin, vmax, cmap, label))

    def summary(self, index: int, kind: str) -> str:
        """Markdown: the study table's zone changes vs passive, then the map's mean and max."""
        result = self.store.get(index)
        lines = [f"**{self.labels[index]}**" + (f" — {result.note}" if result.note else "")]
        if self.passive is not None and index != self.passive:
            change = zone_change_pct(result, self.store.get(self.passive), self.zones)
            lines.append("RMS change vs passive, as in the study table: "
                         + ", ".join(f"{zone} {pct:+.1f} %" for zone, pct in change.items()))
        field = self.field(index, kind)
        if field is None:
            lines.append("no RMS map: the run's second moment of q̈ is not finite (a stopped run)")
        else:
            unit = "dB" if kind == RMS_CHANGE else "m/s²"
            lines.append(f"map (vertex RMS over the mesh): mean {np.nanmean(field):.3g} {unit}, "
                         f"max {np.nanmax(field):.3g} {unit} over {len(field)} vertices")
        return "  \n".join(lines)
