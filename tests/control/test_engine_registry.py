"""The engines' registry is the one place an engine is declared: a new entry runs through
``simulate``, the runs and their checks without an edit there (coarse preset, cached linear model)."""
import dataclasses

import numpy as np
import pytest

from davi.control.config import load_control
from davi.control.runs import RunSpec, check_placed_engine, run_one
from davi.model import engines
from davi.model.engine_linear_run import LinearRun
from davi.model.params_base import ParameterError
from davi.model.results import SimulationResult


class CountingRun(LinearRun):
    """The linear engine under another name, counting its runs."""
    runs = 0

    def run(self, plant, logic, duration, label, plant_changes=()):
        CountingRun.runs += 1
        return super().run(plant, logic, duration, label, plant_changes)


@pytest.fixture
def counting_engine(monkeypatch):
    info = dataclasses.replace(engines.ENGINES["linear"], name="counting", load=lambda: CountingRun,
                               placed_sensors=False)
    monkeypatch.setitem(engines.ENGINES, "counting", info)
    CountingRun.runs = 0
    return info


def test_a_registered_engine_runs_without_edits_elsewhere(tmp_path, counting_engine):
    spec = dict(preset="coarse", stop_at=0.3, progress=False)
    mine = run_one(RunSpec("controller_3", "3", str(tmp_path / "c.npz"), engine="counting", **spec))
    ref = run_one(RunSpec("controller_3", "3", str(tmp_path / "l.npz"), engine="linear", **spec))
    assert mine["status"] == ref["status"] == "completed" and CountingRun.runs == 1
    a, b = SimulationResult.load(mine["path"]), SimulationResult.load(ref["path"])
    np.testing.assert_array_equal(a.sensor_acc, b.sensor_acc)
    np.testing.assert_array_equal(a.actuator_force, b.actuator_force)


def test_capabilities_come_from_the_registry(tmp_path, counting_engine):
    control = load_control(None)
    placed = dataclasses.replace(control, sensors={"3": {"s": (1.0, 0.0, 0.0)}})
    check_placed_engine(placed, "3", "linear")
    with pytest.raises(ParameterError, match=r"placed sensors .* they run on --engine linear only"):
        check_placed_engine(placed, "3", "counting")
    with pytest.raises(ParameterError, match=r"unknown engine 'nope': choose one of exudyn, linear, counting"):
        engines.check_engine("nope")
    assert engines.ENGINES["linear"].supports_plant_change and not engines.ENGINES["exudyn"].supports_plant_change
