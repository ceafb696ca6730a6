"""The viewer is tolerant (one bad file is skipped, named) and lazy (a run is read when it is shown);
a stopped run plays its finite part; the RMS panel's zone figures are the study table's."""
from __future__ import annotations

import json

import numpy as np
import pytest

import viewer_synthetic
from davi.viewer.app import ViewerApp
from davi.viewer.artifacts import load_result, load_scene
from davi.viewer.results_store import KEEP_RESULTS, ResultStore, read_headers, result_paths, scan_results_dir
from davi.viewer.rms import RMS_CHANGE, zone_change_pct


def _with_meta(arrays, **changes):
    meta = json.loads(str(arrays["meta"]))
    meta.update(changes)
    return dict(arrays, meta=np.array(json.dumps(meta)))


def test_a_bad_meta_or_a_damaged_file_is_skipped_and_the_viewer_starts(case, scene_arrays):
    scene_path, results = case
    good, _ = viewer_synthetic.make_result(scene_arrays, "controller 2", seed=3)
    viewer_synthetic.save(results / "abc.npz", _with_meta(good, n_coordinates="abc", label="abc"))
    viewer_synthetic.save(results / "label.npz", _with_meta(good, label=["not", "a", "string"]))
    (results / "garbage.npz").write_bytes(b"PK\x03\x04 this is not a zip archive")
    (results / "half.npz").write_bytes((results / "controller_1.npz").read_bytes()[:4000])
    scene = load_scene(scene_path)
    headers, problems = scan_results_dir(results, scene)
    assert [h.label for h in headers] == ["passive", "controller 1"]
    text = "\n".join(problems)
    assert len(problems) == 4, text
    assert "abc.npz: key 'meta': field 'n_coordinates' = 'abc': expected an integer >= 0" in text
    assert "label.npz: key 'meta': field 'label'" in text
    assert "garbage.npz: unreadable or damaged npz" in text and "half.npz: unreadable or damaged npz" in text
    app = ViewerApp(scene, ResultStore(headers, scene), problems, port=0, plain=True)
    try:
        assert "abc.npz" in app.panels.problems.content and app.panels.problems.visible
        app.panels.view.value = "run playback"
        assert app.tick(0.0)
    finally:
        app.stop()


@pytest.fixture
def many(tmp_path):
    """A scene and 40 small results (passive and 39 controllers), 0.1 s each."""
    arrays = viewer_synthetic.make_scene()
    scene_path = viewer_synthetic.save(tmp_path / "scene_synthetic.npz", arrays)
    folder = tmp_path / "results"
    folder.mkdir()
    for i in range(40):
        label = "passive" if i == 0 else f"controller {i}"
        raw, _ = viewer_synthetic.make_result(arrays, label, 1.0 / (1 + i), duration=0.1, n_err=2, seed=i)
        viewer_synthetic.save(folder / f"run_{i:03d}.npz", raw)
    return load_scene(scene_path), folder


def test_results_are_read_only_when_shown_and_few_are_kept(many):
    scene, folder = many
    headers, problems = scan_results_dir(folder, scene)
    assert len(headers) == 40 and not problems and headers[0].label == "passive"
    store = ResultStore(headers, scene)
    app = ViewerApp(scene, store, port=0, plain=True)
    try:
        assert store.loads == 0 and store.loaded() == []       # listed, not read
        for _ in range(3):
            app.tick(0.05)                                      # the modes view reads no run
        assert store.loads == 0
        app.panels.view.value = "run playback"                  # shows run 0 (passive)
        assert store.loaded() == [0]
        app.panels.run.value = "controller 7"
        assert store.loaded() == [0, store.options.index("controller 7")] and store.loads == 2
        app.tick(0.05)
        assert store.loads == 2                                 # playing reads nothing more
        app.panels.view.value = "RMS map"
        app.panels.rms_result.value = "controller 9"
        app.panels.rms_kind.value = RMS_CHANGE
        assert store.loads == 3 and "controller 9" in app.panels.rms_info.content
        app.panels.view.value = "run playback"
        for i in range(10, 20):
            app.panels.run.value = f"controller {i}"
        assert len(store.loaded()) <= KEEP_RESULTS + 1          # the passive run and the last few
        assert store.loads == 13
        app.panels.run.value = "controller 19"                  # still in memory
        assert store.loads == 13
    finally:
        app.stop()


def test_a_long_listing_goes_on_while_serving(many):
    scene, folder = many
    (folder / "zz_bad.npz").write_bytes(b"not a zip")
    paths, _ = result_paths(folder)
    assert paths[0].name == "run_000.npz" or paths[0].stem == "passive"
    headers, problems, rest = read_headers(paths, scene, deadline=0.0)     # stops after the first file
    assert len(headers) == 1 and not problems and len(rest) == 40
    store = ResultStore(headers, scene)
    app = ViewerApp(scene, store, port=0, plain=True)
    try:
        app.list_in_background(rest, chunk_s=0.05).join(timeout=60)
        assert len(store) == 40 and len(app.panels.run.options) == 40 and store.loads == 0
        assert "zz_bad.npz: unreadable or damaged npz" in app.panels.problems.content
        assert not app.panels.listing.visible
        app.panels.view.value = "run playback"
        app.panels.run.value = store.options[-1]
        assert app.state.run == 39 and store.loads == 2          # the view showed run 0, then the chosen
    finally:
        app.stop()


def test_the_command_serves_before_a_long_listing_ends(many, monkeypatch, capsys):
    from davi.viewer import cli
    scene, folder = many
    monkeypatch.setattr(cli, "LISTING_BUDGET_S", 0.0)
    assert cli.main(["--scene", str(scene.path), "--results", str(folder), "--port", "0", "--plain",
                     "--duration", "1.5"]) == 0
    out = capsys.readouterr().out
    assert "1 result(s)" in out and "listing 39 more while serving" in out and "serving on" in out


def test_a_run_damaged_after_the_listing_is_reported_when_chosen(many):
    scene, folder = many
    headers, _ = scan_results_dir(folder, scene)
    store = ResultStore(headers, scene)
    app = ViewerApp(scene, store, port=0, plain=True)
    try:
        app.panels.view.value = "run playback"
        path = headers[store.options.index("controller 5")].path
        raw = dict(np.load(path))
        raw["time"] = raw["time"][::-1].copy() * np.nan        # all histories non-finite from t0
        viewer_synthetic.save(path, raw)
        app.panels.run.value = "controller 5"
        assert app.state.run == 0                               # stays on the run it showed
        assert "run_005.npz: key 'time': no sample in which every history is finite" in app.panels.problems.content
    finally:
        app.stop()


def test_a_stopped_run_plays_its_finite_part(case, scene_arrays):
    scene_path, results = case
    raw, _ = viewer_synthetic.make_result(scene_arrays, "controller 4", seed=4)
    stop = 300
    for key in ("q", "sensor_acc", "actuator_force", "error_signals"):
        raw[key] = raw[key].astype(np.float64)
        raw[key][stop:] = np.inf
    raw["q"] = raw["q"].astype(np.float32)
    raw["qdd_second_moment"] = np.full_like(raw["qdd_second_moment"], np.inf)
    viewer_synthetic.save(results / "controller_4.npz",
                          _with_meta(raw, status="stopped: the state became non-finite at t = 0.6 s"))
    scene = load_scene(scene_path)
    result = load_result(results / "controller_4.npz", scene)
    assert len(result.time) == stop and np.all(np.isfinite(result.q)) and np.all(np.isfinite(result.sensor_acc))
    assert result.time[-1] == pytest.approx(raw["time"][stop - 1])
    assert "stopped" in result.note and not result.rms_ok
    headers, problems = scan_results_dir(results, scene)
    assert "controller 4" in [h.label for h in headers] and not problems
    store = ResultStore(headers, scene)
    app = ViewerApp(scene, store, port=0, plain=True)
    try:
        app.panels.view.value = "run playback"
        app.panels.run.value = "controller 4"
        assert app.panels.run_note.visible and "finite part" in app.panels.run_note.content
        assert app.panels.run_time.max == pytest.approx(result.time[-1])
        app.panels.run_playing.value = True
        for _ in range(40):
            app.tick(0.5)
            assert app.state.run_time <= result.time[-1]
        app.panels.view.value = "RMS map"
        app.panels.rms_result.value = "controller 4"
        assert "no RMS map" in app.panels.rms_info.content
        assert app.nodes.fuselage.visible and not app.nodes.fuselage_rms.visible
    finally:
        app.stop()


def test_zone_figures_equal_the_study_table(tmp_path, scene_arrays):
    """The viewer's zone changes are those of davi.control.metrics (the study table) on the same files,
    including the statistics over every solver step that a compact file keeps."""
    from davi.control.metrics import rms_change_pct, zone_rms
    from davi.model.results import SimulationResult

    scene = load_scene(viewer_synthetic.save(tmp_path / "scene_synthetic.npz", scene_arrays))
    zones = {"cockpit": ["pilot", "copilot"], "cabin": ["cabin floor"],
             "global": [str(s) for s in scene_arrays["sensor_names"]]}
    saved = {}
    for label, gain, seed in (("passive", 1.0, 1), ("controller 1", 0.3, 2)):
        raw, _ = viewer_synthetic.make_result(scene_arrays, label, gain, duration=0.5, dt=5e-4, seed=seed)
        res = viewer_synthetic.simulation_result(raw)
        saved[label] = res.save(tmp_path / f"{label.replace(' ', '_')}.npz")       # compact: thinned
    table = rms_change_pct(*(zone_rms(SimulationResult.load(saved[k]), zones) for k in ("controller 1", "passive")))
    ours = zone_change_pct(load_result(saved["controller 1"], scene), load_result(saved["passive"], scene), zones)
    assert set(ours) == set(table)
    for zone in table:
        assert ours[zone] == pytest.approx(table[zone], abs=1e-6)
    passive = load_result(saved["passive"], scene)
    passive.arrays["stat.mean_square.sensor_acc"] *= 4.0     # the statistic, not the stored samples, is used
    doubled = zone_change_pct(load_result(saved["controller 1"], scene), passive, zones)
    assert doubled["global"] == pytest.approx(100 * ((1 + table["global"] / 100) / 2 - 1), abs=1e-6)
