"""The linear engine (model/engine_linear.py) behind the :class:`~davi.model.engines.Engine` interface:
a run of a Plant (linearised here) or of its cached :class:`~davi.model.linear_model.LinearModel`."""
from __future__ import annotations

from typing import Sequence

import numpy as np

from . import interrupt
from .engine_linear import LinearEngine
from .engine_interface import PlantChange
from .linear_model import LinearModel
from .run_meta import plant_view, run_meta
from .step_logic import StepLogic
from .travel import installed_travel


class LinearRun:
    """``prepared``: a :class:`~davi.model.engine_linear.LinearEngine` of the run's plant and step to
    reuse between runs (its tables and its memo of the hub load's response), or None."""

    def __init__(self, prepared: LinearEngine | None = None):
        self.prepared = prepared

    def engine_of(self, plant) -> LinearEngine:
        if self.prepared is not None:
            return self.prepared
        return plant.engine() if isinstance(plant, LinearModel) else LinearEngine.for_plant(plant)

    def run(self, plant, logic: StepLogic, duration: float, label: str,
            plant_changes: Sequence[PlantChange] = ()) -> dict:
        if plant_changes:
            raise ValueError("the linear engine does not change its plant mid-run yet")
        _, _, q0, facts = plant_view(plant)
        installed = installed_travel(facts.get("installed_travel"))
        with interrupt.deferred():
            out = self.engine_of(plant).run(logic, duration)
        out["travel"] = out.pop("stroke") + installed.static_offset_m
        if q0 is not None:                     # the linear engine steps the motion about the equilibrium
            out["q"] = out["q"] + np.asarray(q0, dtype=out["q"].dtype)
        out["meta"] = {**run_meta(plant, label, duration, "linear", out.pop("wall_time_s")), **out["meta"]}
        return out
