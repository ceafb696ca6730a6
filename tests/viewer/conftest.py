"""Fixtures of the viewer tests: synthetic scene and results written to tmp_path."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
import viewer_synthetic  # noqa: E402


@pytest.fixture
def case(tmp_path):
    """(scene path, results folder) of the small synthetic aircraft."""
    return viewer_synthetic.write_case(tmp_path)


@pytest.fixture
def scene_arrays():
    return viewer_synthetic.make_scene()
