"""The compiled stretches between tachometer pulses (control/laws/estimator/stretch.py) against the same
runs in the linear engine's Python block loop: the same numbers to round-off, most steps taken in
stretches, the amplifier's limits (the block where one acts goes back to the Python path) and a
run whose estimate passes its bound inside a stretch (the same stop, at the same time)."""
import dataclasses
import re
import sys

import numpy as np
import pytest

from davi.control.config import load_control
from davi.control.laws.estimator.controller import EstimatorController
from davi.control.laws.estimator.stretch import eligible
from davi.control.laws.estimator.load_estimator import LoadEstimator
from davi.control.runs import make_controller
from davi.model.engine_linear import LinearEngine
from davi.model.simulate import simulate
from davi.model.step_logic import SimulationError, StepLogic
from short_runs import short

KEYS = ("sensor_acc", "actuator_force", "voltage", "current", "error_signals", "strut_force", "controller_state")


def _with_and_without(plant, engine, make, monkeypatch):
    """(run without stretches, run with them, share of the steps taken in stretches, whether a stretch
    stopped the run); each run a result or the SimulationError it raised."""
    original = StepLogic.stretch
    steps, failed = [], []

    def counted(self, *args):
        out = original(self, *args)
        if out is not None:
            steps.append(out.steps)
            failed.append(out.failure is not None)
        return out

    monkeypatch.setattr(StepLogic, "stretch", counted)
    runs = []
    for on in (False, True):
        with monkeypatch.context() as m:
            if not on:
                m.setattr(EstimatorController, "stretches", lambda self, plant: None)
            try:
                runs.append(simulate(plant, make(), label="stretch", engine="linear", linear_model=engine))
            except SimulationError as exc:
                runs.append(exc)
    n = len(runs[0].time if not isinstance(runs[0], SimulationError) else runs[0].partial.time) - 1
    return runs[0], runs[1], sum(steps) / n, any(failed)


def _assert_same(a, b, rtol=1e-9):
    for key in KEYS:
        x, y = np.asarray(getattr(a, key)), np.asarray(getattr(b, key))
        assert x.shape == y.shape, key
        np.testing.assert_allclose(y, x, rtol=rtol, atol=rtol * max(np.abs(x).max(initial=0.0), 1e-300), err_msg=key)


@pytest.mark.parametrize("controller", ["3", "6"])
def test_stretches_are_the_python_blocks(coarse_plant, coarse_linear, monkeypatch, controller):
    """Four and all channels: the same run, the controller's history included, with most steps in stretches."""
    plant, sc = short(coarse_plant)
    engine = LinearEngine.for_plant(plant, coarse_linear)
    make = lambda: make_controller(coarse_linear, sc, load_control(), controller)    # noqa: E731
    assert eligible(make())
    off, on, share, _ = _with_and_without(plant, engine, make, monkeypatch)
    _assert_same(off, on)
    assert on.meta["status"] == off.meta["status"] == "completed"
    assert share > 0.7, share


def test_amplifier_limits_leave_the_stretch(coarse_plant, coarse_linear, monkeypatch):
    """A 5 V supply (a quarter of the steps saturated): blocks where the voltage would pass it are
    taken by the Python path (one step at a time), the rest in stretches; the same run, the same
    saturation."""
    plant, sc = short(coarse_plant, supply_voltage_v=5.0, amplifier_limits=True)
    engine = LinearEngine.for_plant(plant, coarse_linear)
    off, on, share, _ = _with_and_without(plant, engine, lambda: make_controller(coarse_linear, sc, load_control(), "3"),
                                       monkeypatch)
    _assert_same(off, on)
    assert max(on.meta["saturation_fraction"].values()) > 0.1
    assert on.meta["saturation_fraction"] == pytest.approx(off.meta["saturation_fraction"])
    assert 0.2 < share < 0.95, share


def test_a_bound_passed_in_a_stretch_stops_as_the_python_path(coarse_plant, coarse_linear, monkeypatch):
    """An estimate bound of 1 kN, passed at the first update after the warm-up (inside a stretch):
    the same error at the same time, the same partial run."""
    plant, sc = short(coarse_plant, 1.0)
    engine = LinearEngine.for_plant(plant, coarse_linear)

    def make():
        ctl = make_controller(coarse_linear, sc, load_control(), "3")
        ctl.law.max_source = 1e3
        return ctl

    off, on, share, in_stretch = _with_and_without(plant, engine, make, monkeypatch)
    assert in_stretch
    assert isinstance(off, SimulationError) and isinstance(on, SimulationError)
    said = [re.fullmatch(r"(.*hub-load estimate \|F\| \(N\) = )([0-9.e+]+)( \(bound .*)", str(e)) for e in (off, on)]
    assert said[0] and said[1], (str(off), str(on))
    assert said[1].group(1, 3) == said[0].group(1, 3)                  # the same words, time and bound,
    assert float(said[1].group(2)) == pytest.approx(float(said[0].group(2)), rel=1e-9)   # the value to round-off
    assert on.t_reached == off.t_reached < 1.0
    _assert_same(off.partial, on.partial)


def test_what_the_stretches_leave_to_the_python_path(coarse_linear, coarse_scenario):
    """Two harmonics, a computation delay, the exact reference, FXLMS: no stretches."""
    base = load_control()
    for changes in ({"harmonics": (1, 2)}, {"computation_delay_samples": 1}, {"reference": "exact"},
                    {"algorithm": "fxlms"}):
        law = {"algorithm": changes.pop("algorithm")} if "algorithm" in changes else {}
        control = dataclasses.replace(base, **law, fxlms=dataclasses.replace(base.fxlms, **changes))
        assert not eligible(make_controller(coarse_linear, coarse_scenario, control, "3")), changes


def test_an_update_without_cholesky_is_finished_as_the_python_path(coarse_plant, coarse_linear, monkeypatch):
    """A negative source regularisation (not a setting a user can give: set on the controller) makes
    every update's matrix indefinite: the kernel stops after the normal equations and the estimator
    finishes the update with LU, as its own update does; the same run, up to where the estimate
    passes its bound inside such an update."""
    plant, sc = short(coarse_plant, 1.0)
    engine = LinearEngine.for_plant(plant, coarse_linear)
    finished = []                  # (solved, finished by a stretch) of each update
    original = LoadEstimator.finish_update

    def counted(self, *args):
        finished.append((args[-1], sys._getframe(1).f_globals["__name__"] == "davi.control.laws.estimator.stretch"))
        return original(self, *args)

    monkeypatch.setattr(LoadEstimator, "finish_update", counted)

    def make():
        ctl = make_controller(coarse_linear, sc, load_control(), "3")
        ctl.law.source_reg = -0.5
        return ctl

    off, on, share, _ = _with_and_without(plant, engine, make, monkeypatch)
    assert finished and not any(solved for solved, _ in finished)          # every update went to LU
    assert sum(by_stretch for _, by_stretch in finished) > 5                # the stretches' among them
    assert share > 0.3, share
    # the estimate then runs away (-0.5: measured, past its bound at 0.35 s): the same stop, the same partial run
    assert isinstance(off, SimulationError) and isinstance(on, SimulationError), (off, on)
    assert on.t_reached == off.t_reached and "hub-load estimate" in str(on)
    _assert_same(off.partial, on.partial, rtol=1e-7)
