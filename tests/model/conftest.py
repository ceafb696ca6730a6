"""Fixtures shared by the fuselage tests: the coarse preset's parameters and its cached reduction."""
import pytest

from davi.model import craig_bampton as cb
from davi.model import fuselage as fz


@pytest.fixture(scope="session")
def params():
    return fz.load_fuselage_params(preset="coarse")


@pytest.fixture(scope="session")
def red(params, session_cache):
    return cb.reduce_fuselage(params, cache_dir=session_cache, log=lambda msg: None)
