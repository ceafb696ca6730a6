"""The self-tuning law on the coarse linear plant: a perturbed aircraft on which the nominal estimator
runs away, and what the controller can reach (it must not hold the true aircraft)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from davi.control.robustness_metrics import runaway_parts

pytestmark = pytest.mark.slow

# a draw of data/robustness.toml (seed 0) with a light cabin (-2055 kg of payload and fuel): the
# nominal model's phase error reaches ~120° in the band and the estimator runs away
SEED, SAMPLE = 0, 2


def _sample(algorithm: str) -> dict:
    from davi.control.robustness import run_sample
    return run_sample("coarse", None, None, None, json.dumps({"algorithm": algorithm}, sort_keys=True),
                      SEED, SAMPLE, ("1",))["controllers"]["1"]


def test_the_self_tuning_law_does_not_run_away_where_the_estimator_does():
    estimator, selftuning = _sample("estimator"), _sample("selftuning")
    assert runaway_parts(estimator)["diverged"] and estimator["global_change_pct"] > 100.0
    parts = runaway_parts(selftuning)
    assert not parts["diverged"] and not parts["worse_than_passive"]
    assert selftuning["global_change_pct"] < -30.0
    assert selftuning["supervisor_interventions"] >= 1          # it took over from the estimator
    assert selftuning["probe_global_rms_pct"] < 1.0


def _arrays(obj, seen=None, depth=0):
    """Every numpy array reachable from ``obj`` through attributes, containers and closures."""
    seen = set() if seen is None else seen
    if id(obj) in seen or depth > 40:
        return
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        yield obj
        return
    if isinstance(obj, (str, bytes, int, float, complex, bool, type(None), type)):
        return
    children = []
    if isinstance(obj, dict):
        children = list(obj.values())
    elif isinstance(obj, (list, tuple, set, frozenset)):
        children = list(obj)
    else:
        if hasattr(obj, "__dict__"):
            children += list(vars(obj).values())
        for slot in getattr(type(obj), "__slots__", ()):
            if hasattr(obj, slot):
                children.append(getattr(obj, slot))
        if callable(obj) and getattr(obj, "__closure__", None):
            children += [cell.cell_contents for cell in obj.__closure__]
    for child in children:
        yield from _arrays(child, seen, depth + 1)


def test_the_controller_cannot_reach_the_true_plant():
    """The controller built on the nominal model holds no array of the perturbed aircraft (its matrices,
    its secondary-path table); the same search finds the table in a controller built on the perturbed
    aircraft itself (the check can fail)."""
    from davi.control.config import load_control
    from davi.control.laws.common.secondary_path import SecondaryPath
    from davi.control.robustness import _context
    from davi.control.runs import make_controller
    from davi.model import perturb
    from davi.model.actuator import CurrentAmplifier
    c = _context("coarse", None, None, None, json.dumps({"algorithm": "selftuning"}, sort_keys=True))
    true = perturb.perturbed_plant(c["lp"], c["sens"], c["zm"], perturb.draw(c["ranges"], SEED, SAMPLE))
    control = load_control(None, None, "selftuning")

    lag = CurrentAmplifier(c["scenario"].actuator, c["scenario"].solver.step_size).lag

    def holds_true_plant(ctrl) -> bool:
        table = SecondaryPath(true, ctrl.channels, control.fxlms.band_hz, control.fxlms.band_points,
                              harmonics=control.fxlms.harmonics, actuator_lag=lag).table
        secret = [true.M, true.K, true.D, table]
        return any(a.shape == s.shape and np.array_equal(a, s) for a in _arrays(ctrl) for s in secret)
    assert not holds_true_plant(make_controller(c["lp"], c["scenario"], control, "1"))
    assert holds_true_plant(make_controller(true, c["scenario"], control, "1"))
