"""Assemble the Exudyn multibody plant: fuselage (FFRF, Craig-Bampton), MGB + hub, four SARIB
units, two engines; every joint a 6x6 spring-damper (no constraints, as in the seed).

``build(scenario)`` returns a :class:`Plant` handle record of Exudyn indices; nothing is kept in
module state. All rigid bodies use Rxyz rotation nodes (rotation-vector nodes linearise wrongly).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import sarib as sr
from .exu import load_exudyn
from .fuselage_body import FuselageHandles, add_fuselage
from .layout import ENGINE_PADS, UNIT_NAMES
from .params import Scenario



@dataclass(frozen=True)
class UnitHandles:
    name: str
    geometry: sr.UnitGeometry
    body: object
    node: object
    strut: object             # connector index (axial force = strut force)
    fitting: object
    leaf: object
    load_bob: object          # LoadForceVector on the bob (+F e_z)
    load_mgb: object          # LoadForceVector on the MGB bracket (-F e_z)
    velocity_bob: object      # SensorMarker velocity of the bob point
    velocity_mgb: object      # SensorMarker velocity of the MGB bracket point
    strut_force: object       # SensorObject ForceLocal of the strut


@dataclass(frozen=True)
class Plant:
    scenario: Scenario
    exu: object
    system_container: object
    mbs: object
    reduced: object           # ReducedFuselage (mesh, points, pads)
    fuselage: FuselageHandles
    gearbox_body: object
    gearbox_node: object
    gearbox_com: np.ndarray
    hub_point: np.ndarray
    hub_force: object         # LoadForceVector at the hub
    hub_torque: object        # LoadTorqueVector at the hub
    units: tuple              # four UnitHandles, order UNIT_NAMES
    engines: dict             # "R"/"L" -> (body, node, com)
    k_theta: float            # tuned leaf-spring rotational stiffness [N m/rad]
    coordinate_sensors: tuple # (node, coordinates sensor, second-derivative sensor) per node

    @property
    def sensor_names(self) -> list[str]:
        return list(self.fuselage.sensors)


def _inertia(exu_rbu, mass: float, tensor_at_com: np.ndarray):
    return exu_rbu.RigidBodyInertia(mass=mass, inertiaTensor=np.asarray(tensor_at_com),
                                    com=np.zeros(3), inertiaTensorAtCOM=True)


def _rigid_body(mbs, exu, name: str, com: np.ndarray, mass: float, tensor: np.ndarray):
    import exudyn.rigidBodyUtilities as rbu
    d = mbs.CreateRigidBody(name=name, referencePosition=list(map(float, com)),
                            inertia=_inertia(rbu, mass, tensor), nodeType=exu.NodeType.RotationRxyz,
                            returnDict=True)
    return d["bodyNumber"], d["nodeNumber"]


def _spring(mbs, item0, p0_local, item1, p1_local, k6: np.ndarray, d6: np.ndarray, frame=np.eye(3)):
    return mbs.CreateRigidBodySpringDamper(itemNumbers=[item0, item1], localPosition0=list(map(float, p0_local)),
                                           localPosition1=list(map(float, p1_local)), stiffness=k6,
                                           damping=d6, rotationMatrixJoint=frame, useGlobalFrame=True,
                                           useIntrinsicFormulation=True, show=False)


def _iso6(k_t: float, k_r: float) -> np.ndarray:
    return np.diag([k_t] * 3 + [k_r] * 3)


def add_gearbox(mbs, exu, s: Scenario, z_pad: float):
    """MGB and hub as one rigid body (rigidly linked); returns (body, node, com, hub point)."""
    g = s.gearbox
    p_mgb = np.array([g.axis_x, 0.0, z_pad + g.mgb_cg_height])
    p_hub = np.array([g.axis_x, 0.0, z_pad + g.hub_height])
    mass = g.mgb_mass + g.hub_mass
    com = (g.mgb_mass * p_mgb + g.hub_mass * p_hub) / mass
    tensor = np.diag(g.mgb_inertia) + np.diag(g.hub_inertia)
    for m, p in ((g.mgb_mass, p_mgb), (g.hub_mass, p_hub)):
        r = p - com
        tensor = tensor + m * (np.dot(r, r) * np.eye(3) - np.outer(r, r))
    body, node = _rigid_body(mbs, exu, "gearbox", com, mass, tensor)
    return body, node, com, p_hub


def add_unit(mbs, exu, s: Scenario, name: str, pad_marker, pad_point: np.ndarray,
             mgb_body, mgb_com: np.ndarray, k_theta: float) -> UnitHandles:
    """One SARIB unit on its fitting pad: arm+bob body, strut, leaf spring, fitting, actuator pair."""
    import exudyn.itemInterface as eii
    p = s.sarib
    geo = sr.unit_geometry(name, pad_point, s.gearbox.axis_x, p)
    body, node = _rigid_body(mbs, exu, f"arm_{name}", geo.com, p.arm_mass + p.bob_mass,
                             sr.unit_inertia_at_com(p, geo))
    k = sr.joint_stiffness(p, k_theta)
    damp = {key: sr.proportional_damping(val, p.joint_damping_ratio, p.antiresonance_hz) for key, val in k.items()}
    fitting = _spring(mbs, pad_marker, [0, 0, 0], body, geo.pivot - geo.com, k["fitting"], damp["fitting"], geo.frame)
    leaf = _spring(mbs, mgb_body, geo.pivot - mgb_com, body, geo.pivot - geo.com, k["leaf"], damp["leaf"], geo.frame)
    strut = _spring(mbs, mgb_body, geo.strut_point - mgb_com, body, geo.strut_point - geo.com,
                    k["strut"], damp["strut"], geo.frame)
    m_bob = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=body, localPosition=list(geo.bob - geo.com)))
    m_mgb = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=mgb_body, localPosition=list(geo.bob - mgb_com)))
    load_bob = mbs.AddLoad(eii.LoadForceVector(markerNumber=m_bob, loadVector=[0.0, 0.0, 0.0]))
    load_mgb = mbs.AddLoad(eii.LoadForceVector(markerNumber=m_mgb, loadVector=[0.0, 0.0, 0.0]))
    vel = exu.OutputVariableType.Velocity
    v_bob = mbs.AddSensor(eii.SensorMarker(markerNumber=m_bob, outputVariableType=vel, storeInternal=True))
    v_mgb = mbs.AddSensor(eii.SensorMarker(markerNumber=m_mgb, outputVariableType=vel, storeInternal=True))
    f_strut = mbs.AddSensor(eii.SensorObject(objectNumber=strut, outputVariableType=exu.OutputVariableType.ForceLocal,
                                             storeInternal=True))
    return UnitHandles(name, geo, body, node, strut, fitting, leaf, load_bob, load_mgb, v_bob, v_mgb, f_strut)


def add_engine(mbs, exu, s: Scenario, side: str, pad_marker, pad_point: np.ndarray, mgb_body, mgb_com):
    """Engine on its fuselage mount pad, coupled to the MGB by the drive-shaft spring."""
    e = s.engines
    com = np.asarray(pad_point) + np.array([0.0, 0.0, e.cg_height])
    body, node = _rigid_body(mbs, exu, f"engine_{side}", com, e.mass, np.diag(e.inertia))
    beta = 2.0 * e.damping_ratio / (2.0 * np.pi * s.sarib.antiresonance_hz)
    k_mount, k_shaft = _iso6(*e.mount_stiffness), _iso6(*e.shaft_stiffness)
    _spring(mbs, pad_marker, [0, 0, 0], body, np.asarray(pad_point) - com, k_mount, beta * k_mount)
    _spring(mbs, mgb_body, com - mgb_com, body, [0, 0, 0], k_shaft, beta * k_shaft)
    return body, node, com


def build(s: Scenario, reduced=None, log=print) -> Plant:
    """Build and assemble the whole plant for scenario ``s`` (reduction loaded from the cache)."""
    exu = load_exudyn(s.solver.fast_module)     # before anything else imports exudyn
    import exudyn.itemInterface as eii
    from .craig_bampton import reduce_fuselage
    reduced = reduced if reduced is not None else reduce_fuselage(s.fuselage, log=log)
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    fus = add_fuselage(mbs, exu, reduced, s.fuselage.damping_ratio, log)
    pads = fus.attach_points
    z_pad = float(np.mean([pads[f"fitting_{u}"][2] for u in UNIT_NAMES]))
    mgb_body, mgb_node, mgb_com, hub = add_gearbox(mbs, exu, s, z_pad)
    k_theta = sr.tuned_leaf_stiffness(s.sarib)
    units = tuple(add_unit(mbs, exu, s, u, fus.markers[f"fitting_{u}"], pads[f"fitting_{u}"],
                           mgb_body, mgb_com, k_theta) for u in UNIT_NAMES)
    engines = {side: add_engine(mbs, exu, s, side, fus.markers[pad], pads[pad], mgb_body, mgb_com)
               for side, pad in ENGINE_PADS.items()}
    m_hub = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=mgb_body, localPosition=list(hub - mgb_com)))
    hub_force = mbs.AddLoad(eii.LoadForceVector(markerNumber=m_hub, loadVector=[0.0, 0.0, 0.0]))
    hub_torque = mbs.AddLoad(eii.LoadTorqueVector(markerNumber=m_hub, loadVector=[0.0, 0.0, 0.0]))
    nodes = [fus.node_rigid, fus.node_modal, mgb_node] + [u.node for u in units] + [e[1] for e in engines.values()]
    coords = tuple(_coordinate_sensors(mbs, exu, node) for node in nodes)
    mbs.Assemble()
    return Plant(s, exu, sc, mbs, reduced, fus, mgb_body, mgb_node, mgb_com, hub, hub_force, hub_torque,
                 units, engines, k_theta, coords)


def _coordinate_sensors(mbs, exu, node):
    """Stored histories of a node's coordinates and their second time derivatives."""
    import exudyn.itemInterface as eii
    kinds = (exu.OutputVariableType.Coordinates, exu.OutputVariableType.Coordinates_tt)
    return (node,) + tuple(mbs.AddSensor(eii.SensorNode(nodeNumber=node, outputVariableType=k, storeInternal=True))
                           for k in kinds)
