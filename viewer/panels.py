"""The GUI panels (server-level, shared by all tabs); callbacks are thin calls into ViewerApp."""
from __future__ import annotations

import dataclasses

import numpy as np

from . import plots
from .rms import RMS_ABS

VIEWS = ("modes", "run playback", "RMS map")
NO_RESULTS = ("no results yet — run `davi-simulate study --out DIR` then "
              "`davi-view --results DIR`")


@dataclasses.dataclass
class Panels:
    """Handles the app reads or writes (None where a panel is absent)."""

    view: object
    mode: object
    mode_info: object
    amplitude: object
    speed: object
    playing: object
    labels: object
    problems: object
    note: object = None
    rigid: object = None
    run: object = None
    run_time: object = None
    run_scale: object = None
    run_speed: object = None
    run_playing: object = None
    run_plot: object = None
    rms_result: object = None
    rms_kind: object = None
    rms_bar: object = None
    rms_info: object = None
    run_note: object = None
    listing: object = None
    folders: dict = dataclasses.field(default_factory=dict)    # view -> its folder

    def show_view(self, view: str) -> None:
        """Show the folder of ``view`` only, so that its controls (the colour bar) sit near the top."""
        for name, folder in self.folders.items():
            folder.visible = name == view


RIGID_HZ = 0.5    # modes below this are the free aircraft's rigid-body modes (shown as 0 Hz)


def is_rigid(f_hz: float) -> bool:
    return abs(float(f_hz)) < RIGID_HZ


def first_elastic_mode(scene) -> int:
    """Index of the first mode that is not a rigid-body mode (0 if all are)."""
    return next((k for k, f in enumerate(scene.frequencies_hz) if not is_rigid(f)), 0)


def mode_options(scene, rigid: bool = True) -> list[str]:
    """Dropdown entries "k: f Hz — description" (k from 1); rigid=False leaves the rigid-body modes out."""
    options = [f"{k + 1}: {0.0 if is_rigid(f) else f:.2f} Hz — {d}" for k, (f, d) in
               enumerate(zip(scene.frequencies_hz, scene.mode_descriptions)) if rigid or not is_rigid(f)]
    return options or mode_options(scene, rigid=True)


def mode_index(option: str) -> int:
    """Mode index (from 0) of a dropdown entry."""
    return int(option.split(":", 1)[0]) - 1


def _mode_panel(gui, app) -> dict:
    options = mode_options(app.scene, rigid=False)
    n_rigid = sum(is_rigid(f) for f in app.scene.frequencies_hz)
    with gui.add_folder("Modes") as folder:
        mode = gui.add_dropdown("mode", options,
                                initial_value=next(o for o in options if mode_index(o) == app.state.mode))
        rigid = gui.add_checkbox(f"list the {n_rigid} rigid-body modes", False, visible=n_rigid > 0)
        info = gui.add_markdown(app.mode_text())
        amplitude = gui.add_slider("amplitude [m]", 0.0, 2.0, 0.01, app.state.amplitude)
        speed = gui.add_slider("speed [cycles/s]", 0.05, 3.0, 0.05, app.state.speed_hz)
        playing = gui.add_checkbox("play (paused: peak)", app.state.playing)
    mode.on_update(lambda _: app.select_mode(mode_index(mode.value)))

    def list_rigid(_):
        current = mode.value
        mode.options = mode_options(app.scene, rigid=rigid.value)
        if current not in mode.options:
            mode.value = mode.options[0]
    rigid.on_update(list_rigid)
    amplitude.on_update(lambda _: app.set_mode_params(amplitude=amplitude.value))
    speed.on_update(lambda _: app.set_mode_params(speed_hz=speed.value))
    playing.on_update(lambda _: app.set_mode_params(playing=playing.value))
    return dict(mode=mode, mode_info=info, amplitude=amplitude, speed=speed, playing=playing, rigid=rigid,
                folders={"modes": folder})


PLACEHOLDER = np.full((8, 8, 3), 255, np.uint8)    # an image panel's content before a run is shown


def _runs_panel(gui, app) -> dict:
    labels = app.store.options
    with gui.add_folder("Runs", visible=False) as folder:
        run = gui.add_dropdown("run", labels, initial_value=labels[0])
        note = gui.add_markdown("", visible=False)
        run_time = gui.add_slider("time [s]", 0.0, 1.0, 1e-3, 0.0)
        run_scale = gui.add_number("exaggeration ×", app.state.run_scale, min=0.0, step=0.1)
        run_speed = gui.add_slider("playback speed [× real time]", 0.005, 1.0, 0.005,
                                   app.state.run_speed)
        run_playing = gui.add_checkbox("play run", False)
        run_plot = gui.add_image(PLACEHOLDER, label="actuator forces, errors")
    run.on_update(lambda _: app.select_run(app.store.options.index(run.value)))
    run_time.on_update(lambda _: app.set_run_params(run_time=run_time.value))
    run_scale.on_update(lambda _: app.set_run_params(run_scale=run_scale.value))
    run_speed.on_update(lambda _: app.set_run_params(run_speed=run_speed.value))
    run_playing.on_update(lambda _: app.set_run_params(run_playing=run_playing.value))
    return dict(run=run, run_note=note, run_time=run_time, run_scale=run_scale, run_speed=run_speed,
                run_playing=run_playing, run_plot=run_plot, folders={"run playback": folder})


def _rms_panel(gui, app) -> dict:
    labels = app.rms.labels
    with gui.add_folder("RMS maps", visible=False) as folder:
        bar = gui.add_image(PLACEHOLDER, label="colour bar")
        result = gui.add_dropdown("result", labels, initial_value=labels[0])
        kind = gui.add_dropdown("show", app.rms.kinds, initial_value=RMS_ABS)
        info = gui.add_markdown("")
    result.on_update(lambda _: app.select_rms(result=app.store.options.index(result.value)))
    kind.on_update(lambda _: app.select_rms(kind=kind.value))
    return dict(rms_result=result, rms_kind=kind, rms_bar=bar, rms_info=info, folders={"RMS map": folder})


def build_panels(server, app) -> Panels:
    """Create all GUI elements for ``app`` (a ViewerApp) and wire their callbacks."""
    gui = server.gui
    scene = app.scene
    gui.add_markdown(f"**davi viewer** — `{scene.path.name}`, n = {scene.n} coordinates, "
                     f"{len(scene.fuselage_vertices)} fuselage vertices")
    problems = gui.add_markdown(app.problems_text(), visible=bool(app.problems))
    listing = gui.add_markdown("", visible=False)
    view = gui.add_dropdown("view", VIEWS, initial_value=VIEWS[0])
    view.on_update(lambda _: app.set_view(view.value))
    labels = gui.add_checkbox("sensor labels", True)
    labels.on_update(lambda _: app.show_labels(labels.value))
    parts = _mode_panel(gui, app)
    note = None
    if len(app.store):             # the view folders first: the shown one sits under the view menu
        for panel in (_runs_panel(gui, app), _rms_panel(gui, app)):
            folders = parts.pop("folders") | panel.pop("folders")
            parts.update(panel, folders=folders)
    else:
        note = gui.add_markdown(NO_RESULTS)
    with gui.add_folder("Transfer functions (passive)", expand_by_default=False):
        gui.add_image(plots.transfer_function_image(
            scene.tf_freq_hz, scene.tf_transmissibility, scene.tf_accelerance,
            scene.antiresonance_hz), label="transmissibility, accelerance")
    from .studies import studies_panel
    studies_panel(gui, getattr(app, "studies", {}))
    return Panels(view=view, labels=labels, problems=problems, note=note, listing=listing, **parts)
