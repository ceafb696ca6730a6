"""Accelerometers at arbitrary points of the fuselage: snapped to the reduced body's nodes after the cache.

A placed sensor (``[controllers.NAME.sensors]`` of a control file, or a placement candidate)
moves with the nearest node of the fuselage's outer surface. Its acceleration rows come from
the cached Craig-Bampton basis (``model.linear.CoordinateMap.fuselage_rows``), so no new mesh
and no new reduction is needed, and nothing in the mesh or reduction cache keys changes.
Placed sensors exist in the linearised plant: they run on the linear engine.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from davi.model.params_base import ParameterError


def surface_nodes(red) -> np.ndarray:
    """Indices of the nodes on the fuselage's outer surface (the candidates of a placement)."""
    return np.unique(np.asarray(red.surface_faces))


def snap(red, xyz) -> tuple[int, float]:
    """(nearest surface node, its distance [m]) to the point ``xyz`` [m]."""
    nodes = surface_nodes(red)
    d = np.linalg.norm(red.node_positions[nodes] - np.asarray(xyz, dtype=float), axis=1)
    i = int(np.argmin(d))
    return int(nodes[i]), float(d[i])


def acceleration_rows(plant, nodes) -> np.ndarray:
    """(3 k, n) acceleration rows (x, y, z per node) of fuselage mesh nodes about the plant's
    equilibrium (set as the Current configuration first: after a run it is that run's last state)."""
    from davi.model.linear import CoordinateMap
    if plant.equilibrium is not None:
        from davi.model.equilibrium import at_rest
        at_rest(plant.mbs, plant.exu, plant.equilibrium.q0, ("Current",))
    return CoordinateMap(plant).fuselage_rows(np.asarray(nodes, dtype=int))


def with_sensors(plant, lp, sensors: dict):
    """(plant, linearised plant, snapped) with the placed ``sensors`` (name -> (x, y, z) [m]) added to
    the accelerometers; ``snapped``: name -> {target, node, position, distance_m}."""
    if not sensors:
        return plant, lp, {}
    clash = sorted(set(sensors) & set(lp.sensor_names))
    if clash:
        raise ParameterError(f"placed sensor {clash[0]!r} has the name of a named fuselage point; rename it")
    red = plant.reduced
    snapped = {}
    for name, xyz in sensors.items():
        node, dist = snap(red, xyz)
        snapped[name] = {"target": [float(v) for v in xyz], "node": node,
                         "position": red.node_positions[node].tolist(), "distance_m": dist}
    rows = acceleration_rows(plant, [s["node"] for s in snapped.values()])
    lp2 = dataclasses.replace(lp, C_acc=np.vstack([lp.C_acc, rows]), sensor_names=tuple(lp.sensor_names) + tuple(sensors))
    fus = dataclasses.replace(plant.fuselage, sensors={**plant.fuselage.sensors, **{n: None for n in sensors}})
    return dataclasses.replace(plant, fuselage=fus), lp2, snapped
