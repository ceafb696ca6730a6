"""The viewer opens on the first elastic mode (rigid-body modes behind a checkbox) and plays compact results."""
from __future__ import annotations

import numpy as np
import pytest

import viewer_synthetic
from davi.viewer.app import ViewerApp, interpolate_q
from davi.viewer.artifacts import load_result, load_scene
from davi.viewer.panels import mode_index


@pytest.fixture
def free_scene(tmp_path):
    """The synthetic scene with its first two modes made rigid-body modes (numerically +-0.00x Hz)."""
    arrays = viewer_synthetic.make_scene()
    arrays["frequencies_hz"] = np.r_[-0.002, 0.001, arrays["frequencies_hz"][2:]]
    return load_scene(viewer_synthetic.save(tmp_path / "scene_free.npz", arrays)), arrays


def test_opens_on_the_first_elastic_mode_and_lists_rigid_modes_on_request(free_scene):
    scene, _ = free_scene
    app = ViewerApp(scene, port=0, plain=True)
    try:
        assert app.state.mode == 2 and mode_index(app.panels.mode.value) == 2
        assert all(mode_index(o) >= 2 for o in app.panels.mode.options)
        assert "f = 8.200 Hz" in app.panels.mode_info.content
        app.panels.rigid.value = True
        assert [o.split(" —")[0] for o in app.panels.mode.options[:2]] == ["1: 0.00 Hz", "2: 0.00 Hz"]
        app.panels.mode.value = app.panels.mode.options[0]
        assert app.state.mode == 0 and "f = 0.000 Hz" in app.panels.mode_info.content
        app.panels.rigid.value = False            # the rigid mode shown leaves the list: back to an elastic one
        assert app.state.mode == 2
    finally:
        app.stop()


def test_a_compact_result_validates_and_plays_back(free_scene, tmp_path):
    scene, arrays = free_scene
    raw, _ = viewer_synthetic.make_result(arrays, "controller 1", duration=0.5, dt=5e-4)
    res = viewer_synthetic.simulation_result(raw)
    result = load_result(res.save(tmp_path / "controller_1.npz"), scene)     # compact by default
    assert result.q.shape == (len(raw["time"][::8]), raw["q"].shape[1]) and result.meta["store"] == "compact"
    t = 0.5 * (result.time[10] + result.time[11])
    np.testing.assert_allclose(interpolate_q(result.time, result.q, t), 0.5 * (result.q[10] + result.q[11]),
                               rtol=1e-6)
    app = ViewerApp(scene, [result], port=0, plain=True)
    try:
        app.panels.view.value = "run playback"
        app.panels.run_time.value = float(result.time[5])
        assert app.tick(0.0)
    finally:
        app.stop()
