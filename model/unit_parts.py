"""The as-built parts of a SARIB unit beyond the arm: the strut as a rigid body on two rod ends, and the
arm's elastomer stops (Exudyn items; the geometry comes from :mod:`sarib`).

Strut. A steel bar of ``strut_mass`` between the arm (point A) and the MGB (A + strut_length e_z), each end
an elastomeric rod-end bearing: a 6x6 spring, stiff in translation (2 k_b each, so that the two in series
give the strut's axial k_b) and soft in rotation (``rod_end_torsion_stiffness`` about every axis). Pinned
in effect: under the static tension F the strut adds the pendulum's lateral stiffness F / L at the arm
(:func:`sarib.geometric_stiffness`), and its spin about its own axis is a mode at
sqrt(2 k_rod / J_axial), not a zero-frequency one.

Stops. The bob's travel relative to the MGB bracket, along the coil axis (MGB z), is Exudyn's
``MarkerBodiesRelativeTranslationCoordinate`` (MGB, arm); an ``ObjectConnectorCoordinateSpringDamperExt``
with only its limit stops acts on it: outside [lower, upper] a Kelvin-Voigt elastomer of
``stop_stiffness`` and ``stop_damping``, zero inside (a built-in element: no Python per residual; Exudyn
switches the contact state in its discontinuous iteration after each Newton solve). The limits are set
about the 1 g installed position once the plant is settled (:func:`set_stop_limits`); until then they are
wide open, so the static solve and the linearisation see no stop.
"""
from __future__ import annotations

import math

import numpy as np

STEEL_DENSITY = 7850.0     # kg/m³
OPEN = 1.0                 # m: stop limits before they are set (no contact anywhere)


def strut_inertia(mass: float, length: float) -> tuple[np.ndarray, float]:
    """((3, 3) inertia at the centre [kg m²] of a solid steel bar along z, its radius [m])."""
    radius = math.sqrt(mass / (STEEL_DENSITY * length) / math.pi)
    j_axial = 0.5 * mass * radius ** 2
    j_lateral = mass * (length ** 2 / 12.0 + radius ** 2 / 4.0)
    return np.diag([j_lateral, j_lateral, j_axial]), radius


def rod_end_stiffness(p) -> np.ndarray:
    """6x6 rod-end spring [N/m, N m/rad]: 2 k_b in every translation, the elastomer's torsion in every rotation."""
    return np.diag([2.0 * p.strut_stiffness] * 3 + [p.rod_end_torsion_stiffness] * 3)


def strut_spin_hz(p) -> float:
    """The strut's spin about its own axis on its two rod ends [Hz]: sqrt(2 k_rod / J_axial) / 2π."""
    tensor, _ = strut_inertia(p.strut_mass, p.strut_length)
    return math.sqrt(2.0 * p.rod_end_torsion_stiffness / tensor[2, 2]) / (2 * math.pi)


def add_strut_body(mbs, exu, name: str, p, geo, arm_body, arm_com, mgb_body, mgb_com, beta: float):
    """The strut body and its two rod ends; returns (body, node, (bottom, top) rod-end connectors)."""
    from .build import rigid_body, spring
    com = 0.5 * (geo.strut_point + geo.strut_top)
    tensor, _ = strut_inertia(p.strut_mass, p.strut_length)
    body, node = rigid_body(mbs, exu, f"strut_{name}", com, p.strut_mass, tensor)
    k6 = rod_end_stiffness(p)
    bottom = spring(mbs, arm_body, geo.strut_point - arm_com, body, geo.strut_point - com, k6, beta * k6)
    # the top rod end: MGB first, like the single-spring strut, so that ForceLocal z is compression +
    top = spring(mbs, mgb_body, geo.strut_top - mgb_com, body, geo.strut_top - com, k6, beta * k6)
    return body, node, (bottom, top)


def add_stop(mbs, exu, p, mgb_body, bracket_local, arm_body, bob_local):
    """The arm's stops on the bob's travel along the MGB's z; returns (connector, its displacement sensor, data node)."""
    import exudyn.itemInterface as eii
    ground = mbs.AddNode(eii.NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0]))
    m0 = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=ground, coordinate=0))
    m1 = mbs.AddMarker(eii.MarkerBodiesRelativeTranslationCoordinate(
        bodyNumbers=[mgb_body, arm_body], localPosition0=list(map(float, bracket_local)),
        localPosition1=list(map(float, bob_local)), axis0=[0.0, 0.0, 1.0]))
    data = mbs.AddNode(eii.NodeGenericData(initialCoordinates=[0.0, 0.0, 0.0], numberOfDataCoordinates=3))
    stop = mbs.AddObject(eii.ObjectConnectorCoordinateSpringDamperExt(
        markerNumbers=[m0, m1], nodeNumber=data, stiffness=0.0, damping=0.0, useLimitStops=True,
        limitStopsLower=-OPEN, limitStopsUpper=OPEN, limitStopsStiffness=p.stop_stiffness,
        limitStopsDamping=p.stop_damping, visualization=eii.VObjectConnectorCoordinateSpringDamperExt(show=False)))
    sensor = mbs.AddSensor(eii.SensorObject(objectNumber=stop, outputVariableType=exu.OutputVariableType.Displacement,
                                            storeInternal=True))
    return stop, sensor, data
