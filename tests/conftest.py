"""Shared fixtures: the coarse plant, built once per test session (reduction cached in DAVI_CACHE)."""
from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def coarse_scenario():
    from davi.model.params import load_scenario
    return load_scenario("coarse")


@pytest.fixture(scope="session")
def coarse_plant(coarse_scenario):
    from davi.model.build import build
    return build(coarse_scenario, log=lambda m: None)


@pytest.fixture(scope="session")
def coarse_linear(coarse_plant):
    from davi.model.linear import linearize
    return linearize(coarse_plant)


@pytest.fixture(scope="session")
def coarse_tone_17(coarse_plant):
    """Passive nonlinear run with the 8 kN hub tone at 17 Hz (4 s, 1 s fade-in)."""
    from davi.model.checks import tone_run
    return tone_run(coarse_plant, 17.0, duration=4.0)
