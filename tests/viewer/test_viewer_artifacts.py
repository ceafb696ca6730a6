"""The artifact reader accepts the contract and names file and key for every bad input."""
from __future__ import annotations

import json

import numpy as np
import pytest

from davi.viewer.artifacts import ArtifactError, load_result, load_scene
from davi.viewer.results_store import scan_results_dir as load_results_dir
from viewer_synthetic import make_result, make_scene, save


def test_valid_scene_and_results_load(case):
    scene_path, results = case
    scene = load_scene(scene_path)
    assert scene.n == 8 and scene.fuselage_C.dtype == np.float32
    assert scene.fuselage_faces.dtype == np.int32
    assert abs(scene.antiresonance_hz - 17.0) < 0.05
    found, problems = load_results_dir(results, scene)
    assert [r.label for r in found] == ["passive", "controller 1"] and problems == []
    loaded = [load_result(h.path, scene) for h in found]
    assert loaded[1].error_signals.shape[1] == 3 and loaded[0].error_signals.shape[1] == 0


@pytest.mark.parametrize("key, value, match", [
    ("fuselage_C", None, "missing key 'fuselage_C'"),
    ("fuselage_vertices", np.zeros((98, 2)), "key 'fuselage_vertices': expected shape"),
    ("fuselage_faces", np.zeros((192, 3)), "key 'fuselage_faces': expected dtype int"),
    ("fuselage_faces", np.full((192, 3), 500, np.int32), "key 'fuselage_faces': vertex index"),
    ("fuselage_C", np.zeros((3 * 98, 7), np.float32), "key 'fuselage_C': expected shape"),
    ("body_C", np.zeros((10, 8), np.float32), "key 'body_C'"),
    ("line_C", np.zeros((23, 8), np.float32), "key 'line_C'"),
    ("body_colors", np.zeros((2, 3)), "key 'body_colors': expected dtype uint8"),
    ("sensor_zones", np.zeros(6), "key 'sensor_zones': expected dtype str"),
    ("format", np.array("davi-scene-0"), "key 'format': expected 'davi-scene-1'"),
    ("frequencies_hz", np.arange(6.0)[::-1], "key 'frequencies_hz': not ascending"),
    ("mode_shapes", np.full((8, 6), np.nan), "key 'mode_shapes': contains NaN"),
    ("antiresonance_hz", np.array([17.0]), "key 'antiresonance_hz'"),
])
def test_bad_scene_names_file_and_key(tmp_path, key, value, match):
    arrays = make_scene()
    if value is None:
        del arrays[key]
    else:
        arrays[key] = value
    path = save(tmp_path / "scene_bad.npz", arrays)
    with pytest.raises(ArtifactError, match=match) as info:
        load_scene(path)
    assert str(path) in str(info.value)


def test_unreadable_files(tmp_path, case):
    scene_path, _ = case
    truncated = tmp_path / "trunc.npz"
    truncated.write_bytes(scene_path.read_bytes()[:5000])
    with pytest.raises(ArtifactError, match="trunc.npz: unreadable or damaged npz"):
        load_scene(truncated)
    with pytest.raises(ArtifactError, match="no such file"):
        load_scene(tmp_path / "absent.npz")
    pickled = tmp_path / "pickled.npz"
    np.savez(pickled, format=np.array([{"a": 1}], dtype=object))
    with pytest.raises(ArtifactError, match="pickled.npz: holds pickled Python objects.*refused") as info:
        load_scene(pickled)
    assert "allow_pickle" not in str(info.value)      # never numpy's invitation to load it unsafely


def _bad_result(tmp_path, scene_arrays, name, **changes):
    arrays, _ = make_result(scene_arrays, "controller 2")
    meta = json.loads(str(arrays["meta"]))
    meta.update(changes.pop("meta", {}))
    arrays["meta"] = np.array(json.dumps(meta))
    arrays.update(changes)
    return save(tmp_path / name, arrays)


def test_bad_results_are_skipped_with_messages(tmp_path, case, scene_arrays):
    scene_path, results = case
    scene = load_scene(scene_path)
    _bad_result(results, scene_arrays, "hash.npz", meta={"mesh_hash": "other"})
    _bad_result(results, scene_arrays, "ncoord.npz", meta={"n_coordinates": 9},
                q=np.zeros((500, 9), np.float32), qdd_second_moment=np.zeros((9, 9)))
    _bad_result(results, scene_arrays, "meta_count.npz", meta={"n_coordinates": 7})
    _bad_result(results, scene_arrays, "nverts.npz", meta={"n_fuselage_vertices": 5})
    _bad_result(results, scene_arrays, "shape.npz", actuator_force=np.zeros((500, 3)))
    _bad_result(results, scene_arrays, "nometa.npz", meta={}, format=np.array("davi-result-0"))
    (results / "trunc.npz").write_bytes((results / "passive.npz").read_bytes()[:3000])
    (results / "notes.png").write_bytes(b"not an npz, ignored")
    found, problems = load_results_dir(results, scene)
    assert [r.label for r in found] == ["passive", "controller 1"]
    text = "\n".join(problems)
    assert len(problems) == 7, text
    for needle in ("hash.npz: key 'meta': mesh_hash 'other'", "ncoord.npz: key 'q': 9 coordinates",
                   "meta_count.npz: key 'meta': n_coordinates = 7",
                   "nverts.npz: key 'meta': n_fuselage_vertices", "shape.npz: key 'actuator_force'",
                   "nometa.npz: key 'format'", "trunc.npz: unreadable"):
        assert needle in text


def test_result_meta_errors(tmp_path, scene_arrays):
    arrays, _ = make_result(scene_arrays, "x")
    arrays["meta"] = np.array("{not json")
    with pytest.raises(ArtifactError, match="key 'meta': not valid JSON"):
        load_result(save(tmp_path / "a.npz", arrays))
    arrays["meta"] = np.array(json.dumps({"label": "x"}))
    with pytest.raises(ArtifactError, match="missing field 'mesh_hash'"):
        load_result(save(tmp_path / "b.npz", arrays))


def test_missing_results_folder(case, tmp_path):
    scene = load_scene(case[0])
    found, problems = load_results_dir(tmp_path / "nowhere", scene)
    assert found == [] and "results folder does not exist" in problems[0]
    assert load_results_dir(None, scene) == ([], [])


def test_results_of_another_plant_are_flagged_and_temp_files_ignored(tmp_path, scene_arrays):
    arrays = dict(scene_arrays, plant_hash=np.array("plant-A"))
    scene = load_scene(save(tmp_path / "scene_p.npz", arrays))
    results = tmp_path / "results"
    results.mkdir()
    _bad_result(results, arrays, "same.npz", meta={"plant_hash": "plant-A", "label": "same"})
    _bad_result(results, arrays, "other.npz", meta={"plant_hash": "plant-B", "label": "other"})
    _bad_result(results, arrays, ".passive.123.ab12.tmp.npz")          # a writer's temporary file
    found, problems = load_results_dir(results, scene)
    assert sorted(r.label for r in found) == ["other", "same"]
    assert len(problems) == 1 and "other.npz: computed on another plant (plant_hash plant-B, the scene's plant-A)" in problems[0]
