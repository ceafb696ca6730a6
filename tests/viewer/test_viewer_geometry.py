"""Pure functions of the viewer, checked against independent computations."""
from __future__ import annotations

import io
import json
import struct

import numpy as np
import trimesh

from davi.viewer import geometry, plots
from davi.viewer.artifacts import load_result, load_scene
from davi.viewer.rms import RMS_ABS, RMS_CHANGE, RmsMaps
from viewer_synthetic import open_case
from viewer_synthetic import make_result, make_scene


def test_deformed_vertices_exact():
    rest = np.array([[0.0, 0, 0], [1, 2, 3]])
    C = np.zeros((6, 2), np.float32)
    C[2, 0] = 1.0     # point 0 z <- q0
    C[3, 1] = 2.0     # point 1 x <- 2 q1
    out = geometry.deformed_vertices(rest, C, np.array([0.5, -1.0]), scale=2.0)
    np.testing.assert_array_equal(out, [[0, 0, 1.0], [-3.0, 2, 3]])


def test_mode_display_shape_peak_is_one_metre(case):
    scene = load_scene(case[0])
    stack = geometry.stack_scene(scene)
    shape = geometry.mode_display_shape(stack, 7.0 * scene.mode_shapes[:, 2])
    solid = shape[: stack.parts["body"].stop]
    assert abs(np.linalg.norm(solid, axis=1).max() - 1.0) < 1e-12
    parts = stack.split(stack.rest)
    np.testing.assert_array_equal(parts["lines"], scene.line_points)
    np.testing.assert_array_equal(parts["sensors"], scene.sensor_positions)
    assert not np.any(geometry.mode_display_shape(stack, np.zeros(scene.n)))


def test_rms_colors_min_max_nan():
    colors = geometry.rms_colors(np.array([0.0, 10.0, np.nan, -5.0, 99.0]), 0.0, 10.0, "viridis")
    assert colors.dtype == np.uint8 and colors.shape == (5, 3)
    np.testing.assert_array_equal(colors[0], [68, 1, 84])       # viridis(0)
    np.testing.assert_array_equal(colors[1], [253, 231, 37])    # viridis(1)
    np.testing.assert_array_equal(colors[2], geometry.NAN_COLOR)
    np.testing.assert_array_equal(colors[3], colors[0])         # clipped below
    np.testing.assert_array_equal(colors[4], colors[1])         # clipped above


def test_rms_from_second_moment_equals_direct_rms():
    scene = make_scene()
    arrays, qdd = make_result(scene, "passive")
    C = scene["fuselage_C"].astype(np.float64)
    acc = (C @ qdd.T).reshape(-1, 3, len(qdd))                  # (Nv, 3, T)
    direct = np.sqrt(np.mean(np.sum(acc ** 2, axis=1), axis=1))
    fast = geometry.rms_from_second_moment(scene["fuselage_C"], arrays["qdd_second_moment"])
    np.testing.assert_allclose(fast, direct, rtol=1e-6)


def test_db_change_and_rms_maps(case):
    np.testing.assert_allclose(geometry.db_change([2.0, 1.0, 5.0, 0.0], [1.0, 2.0, 0.0, 1.0]),
                               [20 * np.log10(2), 20 * np.log10(0.5), np.nan, -200.0])
    scene, store, _ = open_case(case)
    maps = RmsMaps(scene, store)
    assert maps.kinds == [RMS_ABS, RMS_CHANGE] and maps.passive == 0
    assert not np.any(maps.field(0, RMS_CHANGE))
    vmin, vmax, _ = maps.color_range(1, RMS_ABS)
    assert vmin == 0 and vmax == max(maps.values(0).max(), maps.values(1).max())
    vmin, vmax, _ = maps.color_range(1, RMS_CHANGE)
    assert vmin == -vmax and 3.0 <= vmax <= 40.0
    assert "vs passive" in maps.summary(1, RMS_ABS)


def test_part_submeshes_and_glb():
    faces = np.array([[0, 1, 2], [3, 4, 5], [2, 1, 6]])
    subs = geometry.part_submeshes(faces, np.array([0, 1, 0]), 2)
    np.testing.assert_array_equal(subs[0][0], [0, 1, 2, 6])
    np.testing.assert_array_equal(subs[0][0][subs[0][1]], faces[[0, 2]])
    box = trimesh.creation.box()
    colors = np.tile(np.array([[255, 0, 0]], np.uint8), (len(box.vertices), 1))
    glb = geometry.colored_glb(box.vertices, box.faces, colors)
    back = trimesh.load(io.BytesIO(glb), file_type="glb", force="mesh")
    assert len(back.faces) == 12
    (json_len,) = struct.unpack_from("<I", glb, 12)
    doc = json.loads(glb[20:20 + json_len])
    assert struct.unpack_from("<I", glb, 8)[0] == len(glb)
    assert doc["materials"][0]["pbrMetallicRoughness"]["metallicFactor"] == 0.0
    assert "COLOR_0" in doc["meshes"][0]["primitives"][0]["attributes"]


def test_camera_sees_everything():
    points = np.array([[0.0, -1, 0], [12, 1, 3]])
    position, look_at = geometry.camera_pose(points)
    np.testing.assert_allclose(look_at, [6, 0, 1.5])
    assert position[0] < look_at[0] and position[1] < 0 and position[2] > look_at[2]
    assert np.linalg.norm(position - look_at) > np.linalg.norm(points[1] - points[0]) / 2


def test_plots_render_and_time_marker(case):
    scene = load_scene(case[0])
    image = plots.transfer_function_image(scene.tf_freq_hz, scene.tf_transmissibility,
                                          scene.tf_accelerance, scene.antiresonance_hz)
    assert image.ndim == 3 and image.shape[2] == 3 and image.dtype == np.uint8
    bar = plots.colorbar_image(0.0, 2.0, "viridis", RMS_ABS)
    assert bar.shape[0] < bar.shape[1]
    plot = plots.run_plot(load_result(case[1] / "controller_1.npz", scene))
    assert plot.title == "controller 1"
    passive = plots.run_plot(load_result(case[1] / "passive.npz", scene))
    assert passive.title == "passive: no actuator force (passive)" and passive.rows
    early, late = plots.mark_time(plot, plot.t_range[0]), plots.mark_time(plot, plot.t_range[1])
    red = np.all(early == plots.MARK_COLOR, axis=2).any(axis=0)
    red_late = np.all(late == plots.MARK_COLOR, axis=2).any(axis=0)
    assert np.argmax(red) < np.argmax(red_late)
    assert not np.array_equal(plot.image, early)
