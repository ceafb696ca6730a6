"""What every result's metadata says of an Exudyn plant (model.build's Plant): its facts and the
struts' static forces."""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .travel import travel_facts

if TYPE_CHECKING:
    from .build import Plant


def static_strut_forces(plant: Plant) -> np.ndarray:
    """(4,) static strut tensions [N] at the plant's equilibrium (zero unloaded)."""
    eq = plant.equilibrium
    return np.zeros(len(plant.units)) if eq is None else np.asarray(eq.strut_force_n, dtype=float)


def plant_facts(plant: Plant) -> dict:
    """The plant's part of the metadata every result carries."""
    return {"mesh_hash": plant.reduced.cache_key, "n_coordinates": plant.mbs.systemData.ODE2Size(),
            "n_fuselage_vertices": int(len(np.unique(plant.reduced.surface_faces))),
            "static_strut_force_n": static_strut_forces(plant).tolist(),
            "installed_travel": travel_facts(plant.installed)}
