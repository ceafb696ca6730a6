"""Shared fixtures: the coarse plant, built once per test session.

The tests use a cache of their own, never the user's ``~/.cache/davi`` (where a stale or
damaged entry could pass or fail them): a fresh private folder per session, removed at the
end, or ``$DAVI_TEST_CACHE`` when set (to keep the coarse reduction between local sessions).
Subprocesses started by the tests inherit it through ``DAVI_CACHE``. numba's compiled kernels
(model/jit.py) are kept across sessions either way: in ``$DAVI_TEST_CACHE/numba``, or else in
``~/.cache/davi-test-kernels`` (``NUMBA_CACHE_DIR``, unless set), keyed by the kernels' sources.
"""
from __future__ import annotations

import os
import shutil
import tempfile

import pytest

_OWN = not os.environ.get("DAVI_TEST_CACHE")
SESSION_CACHE = os.environ.get("DAVI_TEST_CACHE") or tempfile.mkdtemp(prefix="davi-test-cache-")
os.environ["DAVI_CACHE"] = SESSION_CACHE
if _OWN:
    os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(os.path.expanduser("~"), ".cache", "davi-test-kernels"))


def pytest_sessionfinish(session, exitstatus):
    if _OWN:
        shutil.rmtree(SESSION_CACHE, ignore_errors=True)


@pytest.fixture(scope="session")
def session_cache():
    from pathlib import Path
    return Path(SESSION_CACHE)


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
