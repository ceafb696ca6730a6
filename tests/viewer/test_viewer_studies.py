"""The viewer shows a placement's chosen sensors on the model and the robustness spread."""
from __future__ import annotations

import json

import numpy as np

from davi.viewer.app import ViewerApp
from davi.viewer.artifacts import load_scene
from davi.viewer.studies import load_studies, placed_positions, studies_markdown
from viewer_synthetic import open_case


def _write_studies(case):
    scene = load_scene(case[0])
    loop = case[1]
    named = str(scene.sensor_names[0])
    placement = {"sensors": [{"name": named, "channel": f"{named}:z"},
                             {"name": "placed_2_s2", "channel": "placed_2_s2:z", "coordinates": [1.0, 0.2, 0.1],
                              "node": 7, "snapped_position": [1.01, 0.21, 0.1], "snap_distance_m": 0.014}],
                 "bound_global_change_pct": -91.5, "seed_sets_bound_global_change_pct": {"1": -80.0, "3": -95.0},
                 "loop_global_change_pct": -60.25, "count": 2, "candidates": "mesh"}
    (loop.parent / "placement.json").write_text(json.dumps(placement))      # placement --out P, study in P/loop
    robustness = {"samples": 5, "controllers": {"3": {"diverged_fraction": 0.2,
                                                      "global_change_pct": {"p5": -70.0, "p50": -50.0, "p95": -10.0},
                                                      "max_force_n": {"p50": 80.0, "p95": 120.0},
                                                      "worse_than_passive_fraction": 0.4,
                                                      "path_phase_error_deg": {"p50": 97.2, "p95": 130.0, "max": 141.6}},
                                                "1": {"diverged_fraction": None,
                                                      "global_change_pct": {"p5": None, "p50": None, "p95": None},
                                                      "max_force_n": {"p50": None, "p95": None}}}}
    (loop / "robustness.json").write_text(json.dumps(robustness))
    return scene, named


def test_placed_sensors_are_marked_and_the_figures_listed(case):
    scene, named = _write_studies(case)
    studies, problems = load_studies(case[1])
    assert not problems and set(studies) == {"placement", "robustness"}
    names, pos = placed_positions(studies["placement"], scene)
    assert names == [f"{named}:z", "placed_2_s2:z"]
    assert np.allclose(pos[0], scene.sensor_positions[0]) and np.allclose(pos[1], [1.01, 0.21, 0.1])
    text = studies_markdown(studies)
    assert "-91.5 %" in text and "in the loop -60.2" in text and "| 3 | 20 % | -70.0 / -50.0 / -10.0 | +80.0 / +120.0 | 40 % | 97 / 142 |" in text
    assert "| 1 | — | — / — / — | — / — | — | — |" in text          # a summary without the phase error
    _, results, _ = open_case(case)
    app = ViewerApp(scene, results, port=0, plain=True, studies=studies)
    try:
        cloud = app.placed[0]
        assert np.allclose(np.asarray(cloud.points), pos, atol=1e-6)
        assert len(app.placed) == 3          # the cloud and one label per sensor
    finally:
        app.stop()


def test_a_damaged_summary_is_a_problem_not_a_crash(case):
    (case[1] / "robustness.json").write_text("{not json")
    studies, problems = load_studies(case[1])
    assert "robustness" not in studies and "robustness.json: not a davi robustness summary" in problems[0]
