"""The study's report figures: Fig. 9 RMS maps on the fuselage skins (the sweep's time histories:
control/time_histories.py)."""
from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from davi.control.figure_style import VIEWS, facing_faces, project, pyplot, save_figure
from davi.control.metrics import vertex_rms

ZONES = ("cockpit", "cabin", "global")
LOAD_NAMES = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")


def _controllers(study: dict):
    return [(k, v) for k, v in study["controllers"].items() if k != "passive"]


def load_case_text(study: dict) -> str:
    """'hub Fz 8 kN at bΩ, swept 15 -> 19 Hz in 10 s' from study.json's load_case."""
    lc = study["load_case"]
    parts = [f"{name} {a / 1000:g} kN" if i < 3 else f"{name} {a / 1000:g} kN m"
             for i, (name, a) in enumerate(zip(LOAD_NAMES, lc["hub_amplitudes"])) if a]
    if "sweep_hz" not in lc:          # tone or speed profile
        lo, hi = lc["bomega_range_hz"]
        span = f"{lo:g} Hz" if lo == hi else f"{lo:g}-{hi:g} Hz ({lc['case']})"
        return f"hub {', '.join(parts) or 'no load'} at bΩ = {span} for {lc['duration_s']:g} s"
    lo, hi = lc["sweep_hz"]
    return f"hub {', '.join(parts) or 'no load'} at bΩ, swept {lo:g} -> {hi:g} Hz in {lc['duration_s']:g} s"


def run_title(label: str, entry: dict | None) -> str:
    """'passive suspension' or 'controller 3 (suspension fittings: fitting_FR:z, ...)'."""
    if entry is None:
        return "passive suspension"
    sensors = entry["error_sensors"]
    listed = ", ".join(sensors) if len(sensors) <= 4 else f"{len(sensors)} channels, every accelerometer z"
    return f"controller {label.removeprefix('controller_')} ({entry['label']}: {listed})"


def _error_points(entry: dict | None, names: list[str], positions: np.ndarray):
    """(accelerometer positions (k, 3), strut positions at their fittings (m, 3)) of a controller."""
    acc, strut = [], []
    for ch in (entry or {}).get("error_sensors", []):
        name = ch.split(":")[0]
        if name.startswith("strut_") and "fitting_" + name[6:] in names:
            strut.append(positions[names.index("fitting_" + name[6:])])
        elif name in names:
            acc.append(positions[names.index(name)])
    return np.reshape(acc, (-1, 3)), np.reshape(strut, (-1, 3))


SKIN_GAP_M = 0.6     # vertical gap between the two skins drawn in one panel [m]


class SkinGeometry:
    """The drawing of the fuselage skins that does not depend on a run: per pair of views stacked in a
    panel (e.g. top skin above bottom skin) the skins' shifts and the panel's extent (:meth:`panel`),
    and the panel's faces seen at each pixel (:meth:`face_image`). Made once per scene and shared by
    every panel of a figure (:func:`scene_skins`)."""

    def __init__(self, verts: np.ndarray, faces: np.ndarray):
        self.verts, self.faces = verts, faces
        self.panels: dict[tuple, list] = {}
        self.images: dict[tuple, np.ndarray] = {}

    def panel(self, views: tuple) -> list[dict]:
        """[{view, shift, xy, offset} per view] of a panel stacking ``views`` (the last with "end")."""
        if views not in self.panels:
            offset, out = 0.0, []
            for view in views:
                xy = project(self.verts, view)
                shift = np.array([0.0, offset - xy[:, 1].max()])
                out.append({"view": view, "shift": shift, "xy": xy, "offset": offset})
                offset -= np.ptp(xy[:, 1]) + SKIN_GAP_M
            out[-1]["end"] = offset
            self.panels[views] = out
        return self.panels[views]

    def limits(self, views: tuple) -> tuple[tuple, tuple]:
        """(x limits, y limits) [m] of a panel stacking ``views``: the skins, their names on the right."""
        panel = self.panel(views)
        xy = panel[0]["xy"]
        return (xy[:, 0].min() - 0.2, xy[:, 0].max() + 2.2), (panel[-1]["end"] + SKIN_GAP_M - 0.1, 0.1)

    def face_image(self, views: tuple, width: int, height: int) -> np.ndarray:
        """(height, width) index of the face seen at each pixel of the panel (-1: none), over its
        :meth:`limits` (:meth:`render_faces`), rendered once per panel size."""
        key = (tuple(views), width, height)
        if key not in self.images:
            self.images[key] = self.render_faces(*key)
        return self.images[key]

    def render_faces(self, views: tuple, width: int, height: int) -> np.ndarray:
        """:meth:`face_image` drawn: the panel's polygons far to near, without antialiasing, each in a
        colour that encodes its index (so a run's map is a look-up of its face colours, and the
        polygons are filled once per scene and panel size instead of once per panel)."""
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.collections import Collection, PolyCollection
        from matplotlib.figure import Figure
        fig = Figure(figsize=(width, height), dpi=1, facecolor=(0, 0, 0, 0))
        FigureCanvasAgg(fig)
        ax = fig.add_axes((0, 0, 1, 1))
        ax.set_axis_off()
        xlim, ylim = self.limits(views)
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        for part in self.panel(views):
            view = part["view"]
            order, _ = facing_faces(self.verts, self.faces, view)
            paths = PolyCollection(project(self.verts[self.faces[order]], view) + part["shift"]).get_paths()
            code = order + 1                    # 24 bits: R + 256 G + 65536 B
            rgb = np.stack([code & 255, (code >> 8) & 255, (code >> 16) & 255], axis=1)
            coll = PolyCollection([], facecolors=np.column_stack([(rgb + 0.5) / 256, np.ones(len(code))]),
                                  linewidths=0, antialiased=False)
            Collection.set_paths(coll, paths)
            ax.add_collection(coll, autolim=False)
        fig.canvas.draw()
        rgba = np.asarray(fig.canvas.buffer_rgba()).astype(np.int64)
        ids = rgba[..., 0] + 256 * rgba[..., 1] + 65536 * rgba[..., 2] - 1
        return np.where(rgba[..., 3] == 255, ids, -1).astype(np.int32)


_SCENES: dict = {}


def scene_skins(scene_file: Path) -> tuple[SkinGeometry, tuple, list[str], np.ndarray]:
    """(skin geometry, (fuselage_C's columns that are not all zero, their indices), sensor names,
    sensor positions) of a scene file, read once per process and file version (a study prepares it
    while its runs are computed)."""
    key = (str(scene_file), Path(scene_file).stat().st_mtime_ns)
    if key not in _SCENES:
        with np.load(scene_file) as z:
            verts, faces, c = z["fuselage_vertices"], z["fuselage_faces"], z["fuselage_C"]
            names, positions = [str(s) for s in z["sensor_names"]], z["sensor_positions"]
        columns = np.flatnonzero(np.any(c != 0.0, axis=0))
        _SCENES.clear()
        rows = np.ascontiguousarray(c[:, columns], dtype=np.float32)    # the maps' colours: float32 products
        _SCENES[key] = (SkinGeometry(verts, faces), (rows, columns), names, positions)
    return _SCENES[key]


def prepare(scene_file: Path) -> None:
    """Do the figures' run-independent work ahead: matplotlib, the scene, the skins' panels."""
    pyplot()
    skins = scene_skins(scene_file)[0]
    for views in (("top", "bottom"), ("left", "right")):
        skins.panel(views)


def _panel_pixels(ax, skins: SkinGeometry, views: tuple) -> tuple[int, int]:
    """(width, height) in pixels of the panel ``ax`` with the limits of ``views`` at equal aspect."""
    xlim, ylim = skins.limits(views)
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal")
    ax.apply_aspect()
    box, fig = ax.get_position(), ax.figure
    return tuple(max(int(round(v * fig.dpi)), 1) for v in (box.width * fig.get_figwidth(),
                                                            box.height * fig.get_figheight()))


def _skin_frame(ax, skins: SkinGeometry, views, acc, strut) -> list:
    """The run-independent part of a panel of two orthographic views of the fuselage stacked (e.g.
    top skin above the bottom skin): limits at equal aspect, the error sensors' markers (returned),
    the views' names, the x axis. :func:`_skin_image` draws the skins themselves (the panel's face
    image is made or read here, with the frame)."""
    views = tuple(views)
    xlim, ylim = skins.limits(views)
    skins.face_image(views, *_panel_pixels(ax, skins, views))
    markers = []
    for part in skins.panel(views):
        view, shift, xy, offset = part["view"], part["shift"], part["xy"], part["offset"]
        for points, marker in ((acc, "o"), (strut, "^")):
            if len(points):
                p = project(points, view) + shift
                markers.append(ax.scatter(p[:, 0], p[:, 1], s=36, marker=marker, facecolor="white",
                                          edgecolor="black", linewidths=1.1, zorder=5))
        ax.text(xy[:, 0].max() + 0.3, offset - 0.5 * np.ptp(xy[:, 1]), VIEWS[view][0].split("(")[-1].rstrip(")"),
                fontsize=8, va="center", ha="left")
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_yticks([])
    ax.tick_params(labelsize=7)
    ax.set_xlabel("x [m] (nose at 0)", fontsize=8, labelpad=1)
    for side in ("left", "right", "top"):
        ax.spines[side].set_visible(False)
    return markers


def _skin_image(ax, skins: SkinGeometry, values, views, norm, cmap):
    """The skins of a :func:`_skin_frame` panel, faces turned away from the eye culled, near faces over
    far ones, each face in the colour of the mean of its vertices' values (an image under the
    markers). Returns (the colour scale, the image)."""
    from matplotlib.cm import ScalarMappable
    views = tuple(views)
    xlim, ylim = skins.limits(views)
    ids = skins.face_image(views, *_panel_pixels(ax, skins, views))
    scale = ScalarMappable(norm=norm, cmap=cmap)
    colours = scale.to_rgba(values[skins.faces].mean(axis=1), bytes=True)
    image = np.vstack([colours, np.zeros((1, 4), np.uint8)])[ids]       # no face (-1): the last row, transparent
    return scale, ax.add_artist(panel_picture(image))


def panel_picture(image: np.ndarray):
    """An artist that draws the (H, W, 4) uint8 ``image`` (top row first), made at the size of its
    axes' box in pixels (:func:`_panel_pixels`), pixel for pixel over that box: what ``imshow`` with
    the axes' limits as extent shows, without its resampling and masking (4 ms a panel). Saved at
    another resolution, it takes the nearest of its pixels."""
    return _panel_picture_class()(image)


@functools.cache
def _panel_picture_class():
    """:func:`panel_picture`'s artist class (made once matplotlib is imported)."""
    from matplotlib.artist import Artist

    class PanelPicture(Artist):
        def __init__(self, image: np.ndarray):
            super().__init__()
            self.rows = np.ascontiguousarray(image[::-1])     # Agg's draw_image takes the bottom row first

        def get_array(self) -> np.ndarray:
            """The picture, top row first."""
            return self.rows[::-1]

        def draw(self, renderer):
            box, fig = self.axes.get_position(), self.figure
            height, width = (max(int(round(box.height * fig.bbox.height)), 1),
                             max(int(round(box.width * fig.bbox.width)), 1))
            rows = self.rows
            if (height, width) != rows.shape[:2]:       # saved at another resolution: the nearest pixels
                rows = rows[(2 * np.arange(height) + 1) * rows.shape[0] // (2 * height)][
                    :, (2 * np.arange(width) + 1) * rows.shape[1] // (2 * width)]
                rows = np.ascontiguousarray(rows)
            gc = renderer.new_gc()
            renderer.draw_image(gc, int(round(box.x0 * fig.bbox.width)), int(round(box.y0 * fig.bbox.height)), rows)
            gc.restore()
            self.stale = False
    return PanelPicture


def _change_limit(changes) -> float:
    """Symmetric colour limit [%] of the change maps: the 99th percentile of |change|, rounded up, 5..100."""
    if not changes:
        return 100.0
    q = float(np.percentile(np.abs(np.concatenate(changes)), 99))
    return float(min(100.0, max(5.0, 5.0 * np.ceil(q / 5.0))))


def _result(out: Path, results: dict | None, label: str):
    """The result of run ``label``: from ``results`` (already read) or its file in ``out``."""
    from davi.model.results import SimulationResult
    return results[label] if results and label in results else SimulationResult.load(out / f"{label}.npz")


def rms_maps(out: Path, study: dict, scene_file: Path, results: dict | None = None) -> Path:
    """Write ``out/rms_maps.png`` (:func:`rms_maps_figure`)."""
    return save_figure(rms_maps_figure(out, study, scene_file, results), out / "rms_maps.png", dpi=MAP_DPI, tight=False)


def rms_maps_figure(out: Path, study: dict, scene_file: Path, results: dict | None = None):
    """Fig. 9 over every fuselage vertex, one row per run: RMS |a| (top skin above the bottom skin) and its
    change vs passive; the passive row shows its RMS seen from both sides instead; error sensors marked."""
    frame = rms_maps_frame(study, scene_file)
    rms_maps_fill(frame, out, study, scene_file, results)
    return frame["figure"]


def _map_runs(study: dict) -> list[tuple[str, dict | None]]:
    return [("passive", None)] + [(f"controller_{k}", v) for k, v in _controllers(study)]


def rms_maps_frame(study: dict, scene_file: Path) -> dict:
    """The RMS maps' figure without what depends on the results (the skins' images and the colour
    bars, :func:`rms_maps_fill`): {"figure", "axes", "bars" (the colour bars' rectangles), "markers"
    (the error sensors' marker collections, drawn over the images)}."""
    plt = pyplot()
    from matplotlib.lines import Line2D
    skins, _, names, positions = scene_skins(scene_file)
    runs = _map_runs(study)
    fig, axes, bars = _rms_maps_layout(plt, len(runs))
    markers = []
    for row, (lab, entry) in zip(axes, runs):
        acc, strut = _error_points(entry, names, positions)
        title = run_title(lab, entry)
        markers += _skin_frame(row[0], skins, ("top", "bottom"), acc, strut)
        row[0].set_title(f"{title}\nRMS |a|: top skin seen from above, bottom skin seen from below", fontsize=10)
        if entry is None:
            markers += _skin_frame(row[1], skins, ("left", "right"), acc, strut)
            row[1].set_title(f"{title}\nRMS |a|: left (port) side above, right (starboard) side below", fontsize=10)
        else:
            markers += _skin_frame(row[1], skins, ("top", "bottom"), acc, strut)
            row[1].set_title(f"{title}\nRMS change vs passive: top skin above, bottom skin below", fontsize=10)
    fig.suptitle(f"RMS acceleration over the fuselage surface ({study['preset']} preset)\n{load_case_text(study)}",
                 fontsize=14, y=1.0 - 0.12 / fig.get_figheight(), va="top")
    handles = [Line2D([], [], marker="o", ls="", mfc="white", mec="black", label="error accelerometer"),
               Line2D([], [], marker="^", ls="", mfc="white", mec="black", label="strut-force sensor (at its fitting)")]
    fig.legend(handles=handles, loc="upper right", fontsize=10, ncol=1)
    return {"figure": fig, "axes": axes, "bars": bars, "markers": markers}


def map_rms(scene_file: Path, res) -> np.ndarray:
    """(Nv,) RMS |a| over the run of each skin vertex of the scene (what the maps show of a run)."""
    c_rows, columns = scene_skins(scene_file)[1]
    return vertex_rms(c_rows, res.qdd_second_moment, columns)


def rms_maps_fill(frame: dict, out: Path, study: dict, scene_file: Path, results: dict | None = None) -> tuple:
    """Add to an :func:`rms_maps_frame` of ``study`` the runs' skins and the colour bars; returns the
    artists added: (the images, the colour bars' axes)."""
    from matplotlib.colors import LogNorm, Normalize
    skins = scene_skins(scene_file)[0]
    fig, axes, bars = frame["figure"], frame["axes"], frame["bars"]
    runs = _map_runs(study)
    rms = {lab: map_rms(scene_file, _result(out, results, lab)) for lab, _ in runs}
    change = {lab: 100.0 * (rms[lab] / rms["passive"] - 1.0) for lab, entry in runs if entry is not None}
    every = np.concatenate(list(rms.values()))
    norm_abs = LogNorm(max(np.percentile(every, 1), 1e-9), np.percentile(every, 99.5), clip=True)
    limit = _change_limit(list(change.values()))
    norm_change = Normalize(-limit, limit, clip=True)
    abs_coll = change_coll = None
    added, bar_axes = [], []
    for row, (lab, entry) in zip(axes, runs):
        abs_coll, image = _skin_image(row[0], skins, rms[lab], ("top", "bottom"), norm_abs, "viridis")
        added.append(image)
        if entry is None:
            added.append(_skin_image(row[1], skins, rms[lab], ("left", "right"), norm_abs, "viridis")[1])
        else:
            change_coll, image = _skin_image(row[1], skins, change[lab], ("top", "bottom"), norm_change, "RdBu_r")
            added.append(image)
    bar = fig.colorbar(abs_coll, cax=fig.add_axes(bars[0]), label="RMS |a| over the run [m/s²] (log scale)",
                       orientation="horizontal")
    from matplotlib.ticker import FormatStrFormatter, LogLocator, NullFormatter
    bar.ax.xaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))   # 0.05, 0.1, 0.2, 0.5, ...
    bar.ax.xaxis.set_major_formatter(FormatStrFormatter("%g"))
    bar.ax.xaxis.set_minor_formatter(NullFormatter())
    bar_axes.append(bar.ax)
    if change_coll is not None:
        bar_axes.append(fig.colorbar(change_coll, cax=fig.add_axes(bars[1]), orientation="horizontal", extend="both",
                                     label=f"RMS change vs passive [%] (clipped at ±{limit:g} %)").ax)
    return added, bar_axes


# the rms_maps layout [in]: fixed (a layout engine's text measurements cost as much as the drawing)
MAP_DPI = 90                  # the saved resolution, also the figure's: a panel's pixels are known when drawn
MAP_ROW_IN, MAP_TOP_IN, MAP_TITLE_IN, MAP_GAP_IN, MAP_BOTTOM_IN = 2.9, 0.95, 0.42, 0.78, 1.15


def _rms_maps_layout(plt, rows: int):
    """(figure, axes (rows, 2), the two colour bars' rectangles) of the RMS maps: one row of panels per
    run, the suptitle above and the colour bars below each column, at fixed distances in inches."""
    height = MAP_ROW_IN * rows + 1.6
    top, bottom = 1.0 - (MAP_TOP_IN + MAP_TITLE_IN) / height, MAP_BOTTOM_IN / height
    panel = (height - MAP_TOP_IN - MAP_TITLE_IN - MAP_BOTTOM_IN - MAP_GAP_IN * (rows - 1)) / rows
    fig, axes = plt.subplots(rows, 2, figsize=(15, height), squeeze=False, dpi=MAP_DPI,
                             gridspec_kw=dict(left=0.02, right=0.98, top=top, bottom=bottom, wspace=0.08,
                                              hspace=MAP_GAP_IN / panel))
    bars = []
    for col in range(2):
        box = axes[-1, col].get_position()
        bars.append([box.x0 + 0.15 * box.width, 0.5 / height, 0.7 * box.width, 0.7 * box.width * 15 / 40 / height])
    return fig, axes, bars
