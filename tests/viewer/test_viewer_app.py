"""GUI logic on the server (no browser): GUI values set on the server run their callbacks."""
from __future__ import annotations

import socket
import time

import numpy as np
import pytest

from davi.viewer import geometry
from davi.viewer.app import ViewerApp
from davi.viewer.artifacts import load_scene
from davi.viewer.panels import NO_RESULTS, mode_options
from davi.viewer.rms import RMS_ABS, RMS_CHANGE
from viewer_synthetic import open_case


@pytest.fixture
def app(case):
    scene, store, problems = open_case(case)
    viewer = ViewerApp(scene, store, problems + ["x.npz: a test problem"], port=0, plain=True)
    yield viewer
    viewer.stop()


def fuselage(app):
    return np.array(app.nodes.fuselage.vertices, dtype=np.float64)


def test_mode_dropdown_and_sliders_drive_the_mesh(app):
    options = mode_options(app.scene)
    assert options[0].startswith("1: 3.10 Hz — synthetic mode 1")
    app.panels.playing.value = False
    app.tick(0.0)
    first = fuselage(app)
    app.panels.mode.value = options[3]
    assert app.state.mode == 3
    assert "f = 12.700 Hz" in app.panels.mode_info.content
    assert app.tick(0.0)
    second = fuselage(app)
    assert not np.allclose(first, second)
    expected = app.stack.rest + app.state.amplitude * app.mode_shape(3)
    np.testing.assert_allclose(second, expected[app.stack.parts["fuselage"]], atol=1e-5)
    peak = np.linalg.norm(second - app.scene.fuselage_vertices, axis=1).max()
    app.panels.amplitude.value = 1.0
    app.tick(0.0)
    assert np.linalg.norm(fuselage(app) - app.scene.fuselage_vertices, axis=1).max() > 2 * peak
    assert not app.tick(0.1)            # paused and unchanged: nothing resent


def test_playing_mode_moves_every_frame(app):
    app.panels.mode.value = mode_options(app.scene)[2]
    app.tick(0.05)
    a = fuselage(app)
    app.tick(0.05)
    assert not np.allclose(a, fuselage(app))
    bodies = np.array(app.nodes.bodies[0][0].vertices)
    assert not np.allclose(bodies, app.scene.body_vertices[app.nodes.bodies[0][1]])


def test_rms_view_swaps_glb(app):
    assert app.panels.folders["modes"].visible and not app.panels.folders["RMS map"].visible
    app.panels.view.value = "RMS map"
    assert app.nodes.fuselage_rms.visible and not app.nodes.fuselage.visible
    assert app.panels.folders["RMS map"].visible          # the colour bar under the view menu, alone
    assert not app.panels.folders["modes"].visible and not app.panels.folders["run playback"].visible
    abs_glb = app.nodes.fuselage_rms.glb_data
    assert abs_glb == app.rms.glb(0, RMS_ABS)
    bar = np.array(app.panels.rms_bar.image)
    app.panels.rms_result.value = "controller 1"
    assert app.nodes.fuselage_rms.glb_data != abs_glb
    app.panels.rms_kind.value = RMS_CHANGE
    assert app.nodes.fuselage_rms.glb_data == app.rms.glb(1, RMS_CHANGE)
    assert not np.array_equal(bar, np.array(app.panels.rms_bar.image))
    assert "vs passive" in app.panels.rms_info.content
    app.tick(0.0)
    np.testing.assert_allclose(fuselage(app), app.scene.fuselage_vertices, atol=1e-6)
    app.panels.view.value = "modes"
    assert app.nodes.fuselage.visible and not app.nodes.fuselage_rms.visible


def test_run_playback(app):
    app.panels.view.value = "run playback"
    app.panels.run.value = "controller 1"
    result, _, scale = app.run_view(1)
    assert app.state.run == 1 and app.panels.run_scale.value == pytest.approx(scale, rel=1e-3)
    t = 0.5 * (result.time[40] + result.time[41])       # between two stored samples: linear in between
    app.panels.run_time.value = t
    app.tick(0.0)
    expected = geometry.deformed_vertices(app.scene.fuselage_vertices, app.scene.fuselage_C,
                                          0.5 * (result.q[40] + result.q[41]), app.state.run_scale)
    np.testing.assert_allclose(fuselage(app), expected, atol=1e-5)
    image = np.array(app.panels.run_plot.image)
    app.panels.run_playing.value = True
    time.sleep(0.3)
    app.tick(1.0)
    assert app.state.run_time == pytest.approx(t + app.state.run_speed, abs=1e-9)
    assert app.panels.run_time.value == pytest.approx(app.state.run_time, abs=1e-3)
    assert not np.array_equal(image, np.array(app.panels.run_plot.image))
    for _ in range(30):                 # wraps around at the end of the run
        app.tick(1.0)
    assert 0.0 <= app.state.run_time <= result.time[-1]


def test_problems_panel(app):
    assert app.panels.problems.visible
    assert "x.npz: a test problem" in app.panels.problems.content


def test_no_results_still_serves_modes(case):
    app = ViewerApp(load_scene(case[0]), port=0, plain=True)
    try:
        assert app.panels.note.content == NO_RESULTS and app.panels.run is None
        assert not app.panels.problems.visible
        app.panels.view.value = "RMS map"   # nothing to colour: plain mesh at rest
        assert app.nodes.fuselage.visible
        app.panels.view.value = "modes"
        assert app.tick(0.1)
    finally:
        app.stop()


def test_busy_port_is_replaced_and_thread_stops(case):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        app = ViewerApp(load_scene(case[0]), port=port, plain=True).start()
        try:
            assert app.port != port and app.url.startswith("http://127.0.0.1:")
            time.sleep(0.5)
            assert app.frames_sent >= 5
        finally:
            app.stop()
        assert not app._thread.is_alive()


def test_software_webgl_is_recognised():
    from davi.viewer.webgl import is_software
    assert is_software("ANGLE (Google, Vulkan 1.3.0 (SwiftShader Device (Subzero)), SwiftShader driver)")
    assert is_software("llvmpipe (LLVM 15.0.6, 256 bits)") and is_software(None) and is_software("unavailable: x")
    assert not is_software("ANGLE (NVIDIA, NVIDIA GeForce RTX 3060 Direct3D11 vs_5_0 ps_5_0)")
