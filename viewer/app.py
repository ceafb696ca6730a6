"""The viser server of davi-view: state, GUI actions and the ~30 fps animation thread.

The scene and the GUI are server-level, so every browser tab gets the same
aircraft and controls. One background thread advances the animation and
pushes vertices inside ``server.atomic()``; ``stop()`` ends it and the server.
"""
from __future__ import annotations

import dataclasses
import sys
import threading
import time

import numpy as np
import viser

from . import geometry, plots
from .artifacts import ArtifactError
from .nodes import add_scene_nodes
from .panels import build_panels, first_elastic_mode
from .results_store import KEEP_RESULTS, LRU, ResultStore, read_headers
from .rms import RMS_ABS, RmsMaps
from .webgl import SceneLighting

PLOT_PERIOD_S = 0.25      # at most 4 time-marker redraws per second
SLIDER_PERIOD_S = 0.1     # time slider follows playback at 10 Hz
LABEL_PERIOD_S = 0.2      # sensor labels follow an animation at 5 Hz (~0.1 ms per label)
SOFTWARE_FPS = 10.0       # animation rate while a tab renders with software WebGL (each frame costs it)


def interpolate_q(time: np.ndarray, q: np.ndarray, t: float) -> np.ndarray:
    """q (n,) at time t, linear between the stored samples (compact results keep q at 250 Hz)."""
    if len(time) < 2:
        return q[0]
    j = int(np.clip(np.searchsorted(time, t), 1, len(time) - 1))
    w = float(np.clip((t - time[j - 1]) / (time[j] - time[j - 1]), 0.0, 1.0))
    return (1.0 - w) * q[j - 1] + w * q[j]


@dataclasses.dataclass
class ViewState:
    """Everything the GUI can change; guarded by ViewerApp.lock."""

    view: str = "modes"
    mode: int = 0
    amplitude: float = 0.3       # [m] peak fuselage/body displacement shown
    speed_hz: float = 0.8        # displayed oscillation rate [cycles/s]
    playing: bool = True
    phase: float = 0.0           # [rad]
    run: int = 0
    run_time: float = 0.0        # [s] within the run
    run_scale: float = 1.0       # exaggeration of q(t)
    run_speed: float = 0.05      # playback rate [x real time]
    run_playing: bool = False
    rms_result: int = 0
    rms_kind: str = RMS_ABS
    dirty: bool = True           # geometry must be resent
    plot_dirty: bool = False     # run plot time marker must be redrawn


class ViewerApp:
    """A running viewer over one scene and its results.

    results: a :class:`~davi.viewer.results_store.ResultStore` (runs read when chosen) or a list
    of results already read. host/port: where to serve (0: a free port; read ``port``).
    plain: the light scene for every tab (no environment map, no shadows); otherwise each tab
    gets it when its WebGL is a software renderer, the full one on a GPU (viewer/webgl.py).
    zones: the study's zones (study.json) for the table's RMS figures.
    """

    def __init__(self, scene, results=(), problems=(), host="127.0.0.1", port=8080,
                 plain=False, fps=30.0, studies=None, zones=None):
        self.scene, self.problems = scene, list(problems)
        self.store = results if isinstance(results, ResultStore) else ResultStore.of(results)
        self.studies = dict(studies or {})      # placement / robustness summaries (viewer/studies.py)
        self.fps = fps
        self.lock = threading.RLock()
        self.state = ViewState(mode=first_elastic_mode(scene))
        self.stack = geometry.stack_scene(scene)
        self._mode_shapes = {}
        self.rms = RmsMaps(scene, self.store, zones) if len(self.store) else None
        self._run_views = LRU(KEEP_RESULTS)     # run index -> (TimePlot, exaggeration)
        self.frames_sent = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="davi-view-anim", daemon=True)
        self._last_plot = self._last_slider = self._last_labels = 0.0
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.lighting = SceneLighting(self.server, plain)
        self.nodes = add_scene_nodes(self.server, scene, self.stack)
        if "placement" in self.studies:
            from .studies import add_placed_sensors
            self.placed = add_placed_sensors(self.server, self.studies["placement"], scene,
                                             float(self.nodes.label_offset[2]) / 1.5)
        self.panels = build_panels(self.server, self)

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def url(self) -> str:
        return f"http://{self.server.get_host()}:{self.port}"

    @property
    def results(self) -> ResultStore:
        return self.store

    def run_view(self, i: int) -> tuple:
        """(result, TimePlot, exaggeration) of run ``i``, read and drawn when first asked for."""
        result = self.store.get(i)
        plot, scale = self._run_views.get_or_make(
            i, lambda: (plots.run_plot(result), geometry.auto_scale(self.stack, result.q)))
        return result, plot, scale

    # ---- text -----------------------------------------------------------------
    def mode_text(self) -> str:
        k = self.state.mode
        f = self.scene.frequencies_hz[k]
        return (f"**Mode {k + 1}** — f = {0.0 if abs(f) < 0.5 else f:.3f} Hz  \n"
                f"{self.scene.mode_descriptions[k]}")

    def problems_text(self, shown: int = 8) -> str:
        more = len(self.problems) - shown
        return ("**problems** (files skipped, results flagged):\n\n"
                + "\n".join(f"- {p}" for p in self.problems[:shown])
                + (f"\n- … and {more} more (printed on the console)" if more > 0 else ""))

    def report(self, problem: str) -> None:
        """A problem met while serving (a run that cannot be read): console and problems panel."""
        print(f"davi-view: problem: {problem}", file=sys.stderr, flush=True)
        self.problems.append(problem)
        self.panels.problems.content = self.problems_text()
        self.panels.problems.visible = True

    # ---- a listing that goes on while serving -----------------------------------------
    def add_results(self, headers, problems=()) -> None:
        """More listed runs: into the store and the run and RMS menus; their problems reported."""
        with self.lock:
            self.store.add(headers)
            if self.panels.run is not None and headers:
                self.panels.run.options = list(self.store.options)
                self.panels.rms_result.options = list(self.store.options)
            for problem in problems:
                self.report(problem)

    def list_in_background(self, paths, chunk_s: float = 1.0) -> threading.Thread:
        """Read the headers of ``paths`` in a thread, adding the runs about every ``chunk_s`` seconds;
        the panel shows how far it got."""
        def work():
            remaining, total = list(paths), len(paths)
            while remaining and not self._stop.is_set():
                headers, problems, remaining = read_headers(remaining, self.scene,
                                                            deadline=time.monotonic() + chunk_s)
                self.add_results(headers, problems)
                self.panels.listing.content = (f"listing the results: {total - len(remaining)} of {total} "
                                               "more files read")
            self.panels.listing.visible = False
        self.panels.listing.visible = bool(paths)
        thread = threading.Thread(target=work, name="davi-view-listing", daemon=True)
        thread.start()
        return thread

    # ---- GUI actions (called from callbacks and tests) ---------------------------------
    def set_view(self, view: str) -> None:
        with self.lock:
            self.state.view = view
            self.state.dirty = True
            self.panels.show_view(view)
            if view == "run playback" and len(self.store):
                self.select_run(self.state.run)
            elif view == "RMS map" and self.rms is not None:
                self.select_rms()
            self._show_rms_mesh()

    def select_mode(self, k: int) -> None:
        with self.lock:
            self.state.mode = int(k)
            self.state.dirty = True
            self.panels.mode_info.content = self.mode_text()

    def set_mode_params(self, **values) -> None:
        """amplitude [m], speed_hz, playing."""
        with self.lock:
            self.state = dataclasses.replace(self.state, dirty=True, **values)

    def select_run(self, i: int) -> None:
        with self.lock:
            try:
                result, plot, scale = self.run_view(int(i))
            except ArtifactError as exc:
                self.report(str(exc))
                return
            self.state.run = int(i)
            self.state.run_time = float(result.time[0])
            self.state.dirty = self.state.plot_dirty = True
            self.panels.run_note.content = result.note
            self.panels.run_note.visible = bool(result.note)
            self.panels.run_time.max = max(float(result.time[-1]), 1e-3)
            self.panels.run_time.step = self.panels.run_time.max / 1000
            self.panels.run_scale.value = round(scale, 3)
            self.panels.run_time.value = self.state.run_time
            self.panels.run_plot.image = plot.image

    def set_run_params(self, **values) -> None:
        """run_time [s], run_scale, run_speed, run_playing."""
        with self.lock:
            self.state = dataclasses.replace(self.state, dirty=True, plot_dirty=True, **values)

    def select_rms(self, result: int | None = None, kind: str | None = None) -> None:
        with self.lock:
            previous = (self.state.rms_result, self.state.rms_kind)
            if result is not None:
                self.state.rms_result = int(result)
            if kind is not None:
                self.state.rms_kind = kind
            try:
                s = self.state
                self.panels.rms_bar.image = self.rms.colorbar(s.rms_result, s.rms_kind)
                self.panels.rms_info.content = self.rms.summary(s.rms_result, s.rms_kind)
            except ArtifactError as exc:
                self.state.rms_result, self.state.rms_kind = previous
                self.report(str(exc))
                return
            self._show_rms_mesh()

    def show_labels(self, visible: bool) -> None:
        with self.lock:
            self.nodes.show_labels(visible)

    def _show_rms_mesh(self) -> None:
        s = self.state
        glb = None
        if s.view == "RMS map" and self.rms is not None:
            try:
                glb = self.rms.glb(s.rms_result, s.rms_kind)
            except ArtifactError:          # reported by select_rms; the plain mesh stays
                pass
        self.nodes.show_rms(glb)

    # ---- animation --------------------------------------------------------------------
    def mode_shape(self, k: int) -> np.ndarray:
        """Normalised displacements (N, 3) of all points for mode k (cached)."""
        if k not in self._mode_shapes:
            self._mode_shapes[k] = geometry.mode_display_shape(
                self.stack, self.scene.mode_shapes[:, k])
        return self._mode_shapes[k]

    def current_points(self) -> np.ndarray:
        """Stacked points (N, 3) for the current state; paused modes show their peak."""
        s = self.state
        if s.view == "modes":
            factor = s.amplitude * (np.sin(s.phase) if s.playing else 1.0)
            return self.stack.rest + factor * self.mode_shape(s.mode)
        if s.view == "run playback" and len(self.store):
            result = self.store.get(s.run)
            return geometry.deformed_vertices(self.stack.rest, self.stack.C,
                                              interpolate_q(result.time, result.q, s.run_time), s.run_scale)
        return self.stack.rest

    def _advance(self, dt: float) -> bool:
        """Move time on by dt [s] of wall clock; True if the geometry must be resent."""
        s = self.state
        if s.view == "modes" and s.playing:
            s.phase = (s.phase + 2 * np.pi * s.speed_hz * dt) % (2 * np.pi)
            s.dirty = True
        elif s.view == "run playback" and s.run_playing and len(self.store):
            time_ = self.store.get(s.run).time
            t = s.run_time + s.run_speed * dt
            s.run_time = float(time_[0]) if t > time_[-1] else t
            s.dirty = s.plot_dirty = True
        return s.dirty

    def tick(self, dt: float) -> bool:
        """One animation step; returns True if a frame was sent."""
        with self.lock:
            changed = self.state.dirty          # by the GUI, not only by the animation clock
            if not self._advance(dt):
                return False
            points = self.current_points()
            self.state.dirty = False
            now = time.perf_counter()
            labels = changed or now - self._last_labels >= LABEL_PERIOD_S
            self._last_labels = now if labels else self._last_labels
            with self.server.atomic():
                self.nodes.update(points, labels=labels)
            self.frames_sent += 1
            self._sync_run_widgets()
        return True

    def _sync_run_widgets(self) -> None:
        now = time.perf_counter()
        s = self.state
        if not len(self.store) or s.view != "run playback":
            return
        if s.run_playing and now - self._last_slider >= SLIDER_PERIOD_S:
            self._last_slider = now
            self.panels.run_time.value = round(s.run_time, 6)
        if s.plot_dirty and now - self._last_plot >= PLOT_PERIOD_S:
            self._last_plot = now
            s.plot_dirty = False
            self.panels.run_plot.image = plots.mark_time(self.run_view(s.run)[1], s.run_time)

    def frame_period(self) -> float:
        """Seconds between animation frames: slower while a tab renders with software WebGL."""
        return 1.0 / (min(self.fps, SOFTWARE_FPS) if self.lighting.software else self.fps)

    def _loop(self) -> None:
        last = time.perf_counter()
        while not self._stop.wait(self.frame_period()):
            now = time.perf_counter()
            try:
                self.tick(now - last)
            except Exception as exc:  # keep serving; report once per failure
                print(f"davi-view: animation error: {type(exc).__name__}: {exc}", flush=True)
            last = now

    def start(self) -> "ViewerApp":
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the animation thread, then the server."""
        self._stop.set()
        self.lighting.stop()
        if self._thread.is_alive():
            self._thread.join(timeout=5)
        self.server.stop()
