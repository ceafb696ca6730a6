"""Named points come from data/sensors.toml and snap after the reduction's cache: moving one re-meshes nothing."""
from __future__ import annotations

import numpy as np
import pytest

from davi.model.params_base import ParameterError


def test_moving_a_named_point_needs_no_new_mesh(tmp_path, red, params, session_cache, monkeypatch):
    from davi.model import craig_bampton as cb
    from davi.model.paths import data_dir
    moved = tmp_path / "sensors.toml"
    moved.write_text((data_dir() / "sensors.toml").read_text().replace("[6.5, 0.8, 0.12]", "[5.9, 0.5, 0.12]"))
    monkeypatch.setattr(cb, "_compute", lambda *a: pytest.fail("re-meshed for a moved sensor"))
    again = cb.reduce_fuselage(params, cache_dir=session_cache, log=lambda m: None, points_file=moved)
    assert again.cache_key == red.cache_key
    assert again.points["deck_7"] != red.points["deck_7"]
    assert np.linalg.norm(again.node_positions[again.points["deck_7"]] - [5.9, 0.5, 0.12]) < 0.3
    assert {k: v for k, v in again.points.items() if k != "deck_7"} == {k: v for k, v in red.points.items() if k != "deck_7"}


def test_bad_point_entries_name_the_file_and_key(tmp_path):
    from davi.model.layout import point_targets
    path = tmp_path / "sensors.toml"
    for text, match in (('[points]\nx1 = { position = [1.0, 2.0], zones = ["cabin"] }\n', "points.x1.position"),
                        ('[points]\nx1 = { position = [1.0, 0.0, 0.1], zones = ["galley"] }\n', "points.x1 needs zones"),
                        ('[points]\nfitting_FR = { position = [1.0, 0.0, 0.1], zones = ["cabin"] }\n', "pads' names")):
        path.write_text(text)
        with pytest.raises(ParameterError, match=match):
            point_targets(path)
