"""What a linear-engine run needs of the plant, kept in the cache: a run without building Exudyn.

A :class:`LinearModel` holds the linearised plant (``model.linear.linearize`` at the equilibrium),
the indices of the rotation coordinates (the large-motion check), the equilibrium coordinates,
the unit names and the plant facts every result's metadata carries
(:func:`davi.model.plant_facts.plant_facts`). :func:`cached_linear_model` stores it as a cache entry
(model/cache.py) keyed on every parameter table that makes the plant and on the sources of the
modules that build and linearise it: a study's tasks load a few hundred kB of matrices instead
of building the multibody model, meshing or loading the reduction, and solving the equilibrium.
:func:`davi.model.simulate.simulate` takes a LinearModel in place of the Plant for the linear
engine.
"""
from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass

import numpy as np

from .linear import LinearPlant
from .params import Scenario, to_table

ENTRY = "linear-plant"
# the scenario's tables that do not make the plant (a run replaces them)
NOT_PLANT = ("rotor_load", "solver", "preset")
_FLOATS = ("fitting_stiffness", "fitting_damping", "strut_stiffness", "strut_damping")


@dataclass(frozen=True)
class LinearModel:
    scenario: Scenario
    lp: LinearPlant
    rotation_index: np.ndarray       # indices in q of every rotation coordinate (rigid bodies, fuselage frame)
    q0: np.ndarray | None            # (n,) coordinates of the equilibrium, None without one
    unit_names: tuple
    facts: dict                      # plant facts of a result's metadata (plant_facts.plant_facts)

    @property
    def sensors(self) -> list[str]:
        return list(self.lp.sensor_names)

    @classmethod
    def of_plant(cls, plant, lp: LinearPlant | None = None) -> "LinearModel":
        """The linear model of an Exudyn plant (linearised here unless ``lp`` is given)."""
        from .engine_linear import LinearEngine
        from .linear import linearize
        from .plant_facts import plant_facts
        eq = plant.equilibrium
        return cls(plant.scenario, linearize(plant) if lp is None else lp, LinearEngine.rotations(plant),
                   None if eq is None else np.asarray(eq.q0, dtype=float), tuple(u.name for u in plant.units),
                   plant_facts(plant))

    def engine(self, step_size: float | None = None):
        """Its :class:`~davi.model.engine_linear.LinearEngine` at ``step_size`` (default: the scenario's)."""
        from .engine_linear import LinearEngine
        h = self.scenario.solver.step_size if step_size is None else step_size
        return LinearEngine(self.lp, h, self.rotation_index)

    def with_scenario(self, scenario: Scenario) -> "LinearModel":
        """The same plant with a run's scenario (load case, solver); the plant tables must be the same."""
        if plant_inputs(scenario) != plant_inputs(self.scenario):
            raise ValueError("with_scenario: the scenario describes another plant (its plant tables differ)")
        return dataclasses.replace(self, scenario=scenario)

    def arrays(self) -> dict:
        lp = self.lp
        out = {f.name: np.asarray(getattr(lp, f.name)) for f in dataclasses.fields(lp)
               if f.name not in ("sensor_names", "mesh_hash") + _FLOATS}
        out.update({k: np.float64(getattr(lp, k)) for k in _FLOATS})
        out["sensor_names"] = np.array(json.dumps(list(lp.sensor_names)))
        out["mesh_hash"] = np.array(lp.mesh_hash)
        out["rotation_index"] = np.asarray(self.rotation_index, dtype=np.int64)
        out["q0"] = np.zeros(0) if self.q0 is None else np.asarray(self.q0, dtype=float)
        out["unit_names"] = np.array(json.dumps(list(self.unit_names)))
        out["facts"] = np.array(json.dumps(self.facts))
        return out

    @classmethod
    def from_arrays(cls, scenario: Scenario, a: dict) -> "LinearModel":
        names = [f.name for f in dataclasses.fields(LinearPlant)]
        values = {k: np.asarray(a[k]) for k in names if k not in ("sensor_names", "mesh_hash") + _FLOATS}
        values.update({k: float(a[k]) for k in _FLOATS})
        lp = LinearPlant(sensor_names=tuple(json.loads(str(a["sensor_names"]))), mesh_hash=str(a["mesh_hash"]),
                         **values)
        q0 = np.asarray(a["q0"], dtype=float)
        if q0.size not in (0, lp.n):
            raise ValueError(f"linear model cache entry: q0 has {q0.size} coordinates for a plant of {lp.n}")
        return cls(scenario, lp, np.asarray(a["rotation_index"], dtype=np.int64), q0 if q0.size else None,
                   tuple(json.loads(str(a["unit_names"]))), json.loads(str(a["facts"])))


def plant_inputs(scenario: Scenario) -> dict:
    """Every parameter table of ``scenario`` that makes the plant (all but the load case and solver)."""
    return {f.name: to_table(getattr(scenario, f.name)) for f in dataclasses.fields(scenario)
            if f.name not in NOT_PLANT}


def cached_linear_model(scenario: Scenario, log=lambda m: None) -> LinearModel:
    """The :class:`LinearModel` of ``scenario``'s plant from the cache; on a miss the plant is built
    (reduction, equilibrium: their own cache entries), linearised and stored."""
    from .cache import get_or_compute, source_files
    sources = source_files("davi.model.build", "davi.model.linear", "davi.model.linear_model",
                           "davi.model.engine_linear", "davi.model.simulate")

    def compute() -> dict:
        from .build import build
        return LinearModel.of_plant(build(scenario, log=log)).arrays()

    inputs = {"plant": json.loads(json.dumps(plant_inputs(scenario), sort_keys=True, default=str))}
    return LinearModel.from_arrays(scenario, get_or_compute(ENTRY, inputs, sources, compute, log=log))
