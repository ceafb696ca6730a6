"""The metadata every result carries, whichever engine made it, and the plant's view both engines read
(a Plant of model.build or a :class:`~davi.model.linear_model.LinearModel`)."""
from __future__ import annotations

import numpy as np

from .linear_model import LinearModel
from .plant_facts import plant_facts
from .provenance import record_provenance


def plant_view(plant) -> tuple[list, list, np.ndarray | None, dict]:
    """(sensor names, unit names, equilibrium coordinates or None, plant facts) of a Plant or of a
    :class:`~davi.model.linear_model.LinearModel` (the linear engine without Exudyn)."""
    if isinstance(plant, LinearModel):
        return plant.sensors, list(plant.unit_names), plant.q0, plant.facts
    eq = plant.equilibrium
    return (list(plant.fuselage.sensors), [u.name for u in plant.units], None if eq is None else eq.q0,
            plant_facts(plant))


def run_meta(plant, label: str, duration: float, engine: str, wall_time_s: float) -> dict:
    """The metadata every result carries, whichever engine made it (``plant``: a Plant or a LinearModel)."""
    sc = plant.scenario
    facts = plant_view(plant)[3]
    meta = {"label": label, "preset": sc.preset, "mesh_hash": facts["mesh_hash"], "engine": engine,
            "n_coordinates": facts["n_coordinates"], "n_fuselage_vertices": facts["n_fuselage_vertices"],
            "wall_time_s": wall_time_s, "duration_s": duration, "step_size_s": sc.solver.step_size,
            "load_case": sc.rotor_load.case, "status": "completed", "load_factor": float(sc.flight.load_factor),
            "static_strut_force_n": facts["static_strut_force_n"]}
    return record_provenance(meta, sc)          # code_version, parameters_hash, plant_hash
