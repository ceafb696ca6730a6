"""Assemble the Exudyn multibody plant: fuselage (FFRF, Craig-Bampton), MGB + hub, four SARIB
units, two engines; every joint a 6x6 spring-damper (no constraints, as in the seed).

``build(scenario)`` returns a :class:`Plant` handle record of Exudyn indices, settled at its static
equilibrium for the scenario's load factor (:mod:`equilibrium`); nothing is kept in module state.
All rigid bodies use Rxyz rotation nodes (rotation-vector nodes linearise wrongly).

Flight loads (:func:`add_flight_loads`): gravity on every mass (``LoadMassProportional``, the
fuselage's FE mass with its non-structural mass included), the rotor thrust as a follower force
on the hub (``LoadForceVector`` with ``bodyFixed``) and a temporary soft support of the fuselage
frame used only by the static solve. They are created here with zero values; the equilibrium
module sets the trimmed vectors.

:func:`rigid_body`, :func:`spring` and :func:`iso6` are the joint helpers other modules share.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import sarib as sr
from .exu import load_exudyn
from .fuselage_body import FuselageHandles, add_fuselage
from .layout import ENGINE_PADS, UNIT_NAMES
from .params import Scenario
from .unit_parts import add_stop, add_strut_body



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
    strut_body: object = None # the strut's rigid body and node (``[sarib] strut_bodies``), else None
    strut_node: object = None
    stop: object = None       # ConnectorCoordinateSpringDamperExt of the arm stops (bob travel along MGB z)
    stop_sensor: object = None  # its Displacement sensor (the bob's travel, in the connector's coordinate)
    stop_data: object = None  # its data node (contact state)
    rod_ends: tuple = ()      # the strut body's (bottom, top) rod-end connectors; () for a single-spring strut

    def springs(self, name: str) -> list:
        """(connector, 6x6 mask of the entries that ``[sarib]``'s stiffness of ``name`` sets): the leaf, the
        fitting, or the strut (its two rod ends' translations when it is a body, k_b each in series)."""
        if name == "strut" and self.rod_ends:
            mask = np.diag([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
            return [(c, mask) for c in self.rod_ends]
        return [(getattr(self, name), np.ones((6, 6)))]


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
    hub_body: object          # the hub + mast body (the gearbox's when ``[gearbox] hub_body`` is false)
    hub_node: object
    units: tuple              # four UnitHandles, order UNIT_NAMES
    engines: dict             # "R"/"L" -> (body, node, com)
    k_theta: float            # tuned leaf-spring rotational stiffness [N m/rad]
    coordinate_sensors: tuple # (node, coordinates sensor, second-derivative sensor) per node
    flight: "FlightLoads"     # gravity, thrust and temporary-support handles
    equilibrium: object = None  # equilibrium.Equilibrium once settled (None only inside build)
    installed: object = None  # travel.InstalledTravel: the stops about the 1 g position (None only inside build)

    @property
    def hub_local(self) -> np.ndarray:
        """The hub point in the hub body's local axes, from that body's centre of mass [m]."""
        com = self.hub_point if self.hub_body != self.gearbox_body else self.gearbox_com
        return np.asarray(self.hub_point - com, dtype=float)

    @property
    def sensor_names(self) -> list[str]:
        return list(self.fuselage.sensors)


@dataclass(frozen=True)
class MassItem:
    """One body of the mass budget: name, mass [kg], centre of mass at the reference [m], Exudyn body."""
    name: str
    mass: float
    com: np.ndarray
    body: object
    suspended: bool           # its weight reaches the fuselage through the four fittings


@dataclass(frozen=True)
class FlightLoads:
    masses: tuple             # MassItem per body, fuselage first
    gravity: tuple            # LoadMassProportional per MassItem (same order)
    thrust: object            # LoadForceVector, bodyFixed, at the hub marker
    support: object           # ObjectConnectorRigidBodySpringDamper ground - fuselage frame (static solve only)
    support_stiffness: tuple  # (N/m, N m/rad)


# The leaf spring (no vertical stiffness) and the strut (axial along e_z) measure the arm's motion in
# the MGB's frame: their axes belong to the MGB. Exudyn's intrinsic mid-rotation frame would turn the
# stiff in-plane leaf axis by half the arm rotation, so that the MGB's static stroke (about 7 mm per g)
# loads it: measured on the unit rig, +0.40 Hz of anti-resonance at 1 g and +2.1 Hz at 2.5 g, against
# +0.026 / +0.16 Hz with the MGB frame, which is the pinned strut's physical term (sarib.geometric_stiffness).
# At the unloaded reference both formulations give the same linearisation.
LEAF_INTRINSIC = False
STRUT_INTRINSIC = False
SUPPORT_STIFFNESS = (1.0e6, 1.0e8)   # N/m, N m/rad: soft next to the joints (>= 1e7), firm against round-off


def _inertia(exu_rbu, mass: float, tensor_at_com: np.ndarray):
    return exu_rbu.RigidBodyInertia(mass=mass, inertiaTensor=np.asarray(tensor_at_com),
                                    com=np.zeros(3), inertiaTensorAtCOM=True)


def rigid_body(mbs, exu, name: str, com: np.ndarray, mass: float, tensor: np.ndarray):
    import exudyn.rigidBodyUtilities as rbu
    d = mbs.CreateRigidBody(name=name, referencePosition=list(map(float, com)),
                            inertia=_inertia(rbu, mass, tensor), nodeType=exu.NodeType.RotationRxyz,
                            returnDict=True)
    return d["bodyNumber"], d["nodeNumber"]


def spring(mbs, item0, p0_local, item1, p1_local, k6: np.ndarray, d6: np.ndarray, frame=np.eye(3),
           intrinsic: bool = True):
    """6x6 spring-damper between two bodies; ``frame`` (3, 3) global joint axes at the reference.

    ``intrinsic``: Exudyn's intrinsic formulation (mid-point, mid-rotation frame); False measures the
    relative motion in the frame of body ``item0`` (its joint axes follow ``item0``).
    """
    return mbs.CreateRigidBodySpringDamper(itemNumbers=[item0, item1], localPosition0=list(map(float, p0_local)),
                                           localPosition1=list(map(float, p1_local)), stiffness=k6,
                                           damping=d6, rotationMatrixJoint=frame, useGlobalFrame=True,
                                           useIntrinsicFormulation=intrinsic, show=False)


def in_frame(k6: np.ndarray, old: np.ndarray, new: np.ndarray) -> np.ndarray:
    """A 6x6 joint matrix given in the axes ``old`` (3x3, columns) re-expressed in the axes ``new``."""
    r = old.T @ new
    t = np.zeros((6, 6))
    t[:3, :3] = t[3:, 3:] = r
    return t.T @ np.asarray(k6) @ t


def iso6(k_t: float, k_r: float) -> np.ndarray:
    return np.diag([k_t] * 3 + [k_r] * 3)


def mast_foot(s: Scenario, z_pad: float) -> np.ndarray:
    """The mast spring's point [m]: the mast foot on top of the MGB's box."""
    g = s.gearbox
    return np.array([g.axis_x, 0.0, z_pad + g.mgb_cg_height + 0.5 * g.mgb_size[2]])


def add_gearbox(mbs, exu, s: Scenario, z_pad: float):
    """The MGB and the hub: with ``[gearbox] hub_body`` two bodies joined at the mast foot by the mast
    spring, else one body (rigidly linked). Returns (MGB body, node, com, hub body, hub node, hub point)."""
    g = s.gearbox
    p_mgb = np.array([g.axis_x, 0.0, z_pad + g.mgb_cg_height])
    p_hub = np.array([g.axis_x, 0.0, z_pad + g.hub_height])
    if g.hub_body:
        body, node = rigid_body(mbs, exu, "gearbox", p_mgb, g.mgb_mass, np.diag(g.mgb_inertia))
        hub_body, hub_node = rigid_body(mbs, exu, "hub", p_hub, g.hub_mass, np.diag(g.hub_inertia))
        foot = mast_foot(s, z_pad)
        k6 = iso6(*g.mast_stiffness)
        beta = sr.proportional_damping(1.0, s.sarib.joint_damping_ratio, s.sarib.antiresonance_hz)
        spring(mbs, body, foot - p_mgb, hub_body, foot - p_hub, k6, beta * k6)
        return body, node, p_mgb, hub_body, hub_node, p_hub
    mass = g.mgb_mass + g.hub_mass
    com = (g.mgb_mass * p_mgb + g.hub_mass * p_hub) / mass
    tensor = np.diag(g.mgb_inertia) + np.diag(g.hub_inertia)
    for m, p in ((g.mgb_mass, p_mgb), (g.hub_mass, p_hub)):
        r = p - com
        tensor = tensor + m * (np.dot(r, r) * np.eye(3) - np.outer(r, r))
    body, node = rigid_body(mbs, exu, "gearbox", com, mass, tensor)
    return body, node, com, body, node, p_hub


def add_unit(mbs, exu, s: Scenario, name: str, pad_marker, pad_point: np.ndarray,
             mgb_body, mgb_com: np.ndarray, k_theta: float) -> UnitHandles:
    """One SARIB unit on its fitting pad: arm+bob body, strut, leaf spring, fitting, actuator pair."""
    import exudyn.itemInterface as eii
    p = s.sarib
    geo = sr.unit_geometry(name, pad_point, s.gearbox.axis_x, p)
    body, node = rigid_body(mbs, exu, f"arm_{name}", geo.com, p.arm_mass + p.bob_mass,
                             sr.unit_inertia_at_com(p, geo))
    k = sr.joint_stiffness(p, k_theta)
    damp = {key: sr.proportional_damping(val, p.joint_damping_ratio, p.antiresonance_hz) for key, val in k.items()}
    fitting = spring(mbs, pad_marker, [0, 0, 0], body, geo.pivot - geo.com, k["fitting"], damp["fitting"], geo.frame)
    # the MGB-frame springs measure rotations as Tait-Bryan angles: the hinge axis e_t goes first, where a
    # large arm rotation is no singularity (the second angle is); (e_t, -e_r, e_z) keeps the strut axis third
    hinge = np.column_stack([geo.e_t, -geo.e_r, geo.frame[:, 2]])
    leaf = spring(mbs, mgb_body, geo.pivot - mgb_com, body, geo.pivot - geo.com, in_frame(k["leaf"], geo.frame, hinge),
                  in_frame(damp["leaf"], geo.frame, hinge), hinge, intrinsic=LEAF_INTRINSIC)
    strut_body = strut_node = None
    rod_ends = ()
    if p.strut_bodies:
        beta = sr.proportional_damping(1.0, p.joint_damping_ratio, p.antiresonance_hz)
        strut_body, strut_node, rod_ends = add_strut_body(mbs, exu, name, p, geo, body, geo.com, mgb_body, mgb_com, beta)
        strut = rod_ends[1]
    else:
        strut = spring(mbs, mgb_body, geo.strut_point - mgb_com, body, geo.strut_point - geo.com,
                       in_frame(k["strut"], geo.frame, hinge), in_frame(damp["strut"], geo.frame, hinge), hinge,
                       intrinsic=STRUT_INTRINSIC)
    stop, stop_sensor, stop_data = add_stop(mbs, exu, p, mgb_body, geo.bob - mgb_com, body, geo.bob - geo.com)
    m_bob = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=body, localPosition=list(geo.bob - geo.com)))
    m_mgb = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=mgb_body, localPosition=list(geo.bob - mgb_com)))
    load_bob = mbs.AddLoad(eii.LoadForceVector(markerNumber=m_bob, loadVector=[0.0, 0.0, 0.0]))
    load_mgb = mbs.AddLoad(eii.LoadForceVector(markerNumber=m_mgb, loadVector=[0.0, 0.0, 0.0]))
    vel = exu.OutputVariableType.Velocity
    v_bob = mbs.AddSensor(eii.SensorMarker(markerNumber=m_bob, outputVariableType=vel, storeInternal=True))
    v_mgb = mbs.AddSensor(eii.SensorMarker(markerNumber=m_mgb, outputVariableType=vel, storeInternal=True))
    f_strut = mbs.AddSensor(eii.SensorObject(objectNumber=strut, outputVariableType=exu.OutputVariableType.ForceLocal,
                                             storeInternal=True))
    return UnitHandles(name, geo, body, node, strut, fitting, leaf, load_bob, load_mgb, v_bob, v_mgb, f_strut,
                       strut_body, strut_node, stop, stop_sensor, stop_data, rod_ends)


def add_engine(mbs, exu, s: Scenario, side: str, pad_marker, pad_point: np.ndarray, mgb_body, mgb_com):
    """Engine on its fuselage mount pad, coupled to the MGB by the drive-shaft spring."""
    e = s.engines
    com = np.asarray(pad_point) + np.array([0.0, 0.0, e.cg_height])
    body, node = rigid_body(mbs, exu, f"engine_{side}", com, e.mass, np.diag(e.inertia))
    beta = 2.0 * e.damping_ratio / (2.0 * np.pi * e.damping_reference_hz)
    k_mount, k_shaft = iso6(*e.mount_stiffness), iso6(*e.shaft_stiffness)
    spring(mbs, pad_marker, [0, 0, 0], body, np.asarray(pad_point) - com, k_mount, beta * k_mount)
    spring(mbs, mgb_body, com - mgb_com, body, [0, 0, 0], k_shaft, beta * k_shaft)
    return body, node, com


def add_flight_loads(mbs, exu, reduced, fus: FuselageHandles, gearbox: list, hub_marker,
                     units: tuple, engines: dict) -> FlightLoads:
    """Gravity on every body, the follower thrust at the hub and the (inactive) soft frame support.

    All vectors start at zero; :func:`equilibrium.settle` sets them for the load factor.
    """
    import exudyn.itemInterface as eii
    items = [MassItem("fuselage", float(reduced.mass), np.asarray(reduced.center_of_mass, dtype=float), fus.body,
                      False), *gearbox]
    items += [MassItem(f"unit {u.name}", float(u_mass), u.geometry.com, u.body, True) for u, u_mass in units]
    items += [MassItem(f"engine {side}", float(mass), com, body, False) for side, (body, mass, com) in engines.items()]
    gravity = tuple(mbs.AddLoad(eii.LoadMassProportional(
        markerNumber=mbs.AddMarker(eii.MarkerBodyMass(bodyNumber=it.body)), loadVector=[0.0, 0.0, 0.0]))
        for it in items)
    thrust = mbs.AddLoad(eii.LoadForceVector(markerNumber=hub_marker, loadVector=[0.0, 0.0, 0.0], bodyFixed=True))
    ground = mbs.AddObject(eii.ObjectGround())
    m_ground = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=ground, localPosition=[0.0, 0.0, 0.0]))
    m_frame = mbs.AddMarker(eii.MarkerNodeRigid(nodeNumber=fus.node_rigid))
    k6 = iso6(*SUPPORT_STIFFNESS)
    support = mbs.AddObject(eii.ObjectConnectorRigidBodySpringDamper(
        markerNumbers=[m_ground, m_frame], stiffness=k6.tolist(), damping=np.zeros((6, 6)).tolist(),
        activeConnector=False, visualization=eii.VObjectConnectorRigidBodySpringDamper(show=False)))
    return FlightLoads(tuple(items), gravity, thrust, support, SUPPORT_STIFFNESS)


def build(s: Scenario, reduced=None, log=print) -> Plant:
    """Build and assemble the whole plant for scenario ``s`` (reduction loaded from the cache) and settle
    it at the static equilibrium of ``s.flight.load_factor`` (cached; see :mod:`equilibrium`)."""
    exu = load_exudyn(s.solver.fast_module)     # before anything else imports exudyn
    import exudyn.itemInterface as eii
    from .craig_bampton import reduce_fuselage
    from .equilibrium import settle
    from .tuning import flight_tuned_leaf_stiffness
    reduced = reduced if reduced is not None else reduce_fuselage(s.fuselage, log=log)
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    fus = add_fuselage(mbs, exu, reduced, s.fuselage.damping_ratio, log)
    pads = fus.attach_points
    z_pad = float(np.mean([pads[f"fitting_{u}"][2] for u in UNIT_NAMES]))
    mgb_body, mgb_node, mgb_com, hub_body, hub_node, hub = add_gearbox(mbs, exu, s, z_pad)
    k_theta = flight_tuned_leaf_stiffness(s)
    units = tuple(add_unit(mbs, exu, s, u, fus.markers[f"fitting_{u}"], pads[f"fitting_{u}"],
                           mgb_body, mgb_com, k_theta) for u in UNIT_NAMES)
    engines = {side: add_engine(mbs, exu, s, side, fus.markers[pad], pads[pad], mgb_body, mgb_com)
               for side, pad in ENGINE_PADS.items()}
    hub_com = hub if hub_body != mgb_body else mgb_com
    m_hub = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=hub_body, localPosition=list(hub - hub_com)))
    hub_force = mbs.AddLoad(eii.LoadForceVector(markerNumber=m_hub, loadVector=[0.0, 0.0, 0.0]))
    hub_torque = mbs.AddLoad(eii.LoadTorqueVector(markerNumber=m_hub, loadVector=[0.0, 0.0, 0.0]))
    g = s.gearbox
    gearbox = [MassItem("gearbox", g.mgb_mass, mgb_com, mgb_body, True), MassItem("hub", g.hub_mass, hub, hub_body, True)] \
        if hub_body != mgb_body else [MassItem("gearbox", g.mgb_mass + g.hub_mass, mgb_com, mgb_body, True)]
    gearbox += [MassItem(f"strut {u.name}", s.sarib.strut_mass, 0.5 * (u.geometry.strut_point + u.geometry.strut_top),
                         u.strut_body, True) for u in units if u.strut_body is not None]
    flight = add_flight_loads(
        mbs, exu, reduced, fus, gearbox, m_hub,
        tuple((u, s.sarib.arm_mass + s.sarib.bob_mass) for u in units),
        {side: (e[0], s.engines.mass, e[2]) for side, e in engines.items()})
    nodes = [fus.node_rigid, fus.node_modal, mgb_node] + ([hub_node] if hub_node != mgb_node else []) \
        + [u.node for u in units] + [u.strut_node for u in units if u.strut_node is not None] + [e[1] for e in engines.values()]
    coords = tuple(_coordinate_sensors(mbs, exu, node) for node in nodes)
    mbs.Assemble()
    plant = Plant(s, exu, sc, mbs, reduced, fus, mgb_body, mgb_node, mgb_com, hub, hub_force, hub_torque,
                  hub_body, hub_node, units, engines, k_theta, coords, flight)
    from .travel import install_stops
    return install_stops(settle(plant, log=log), log=log)


def _coordinate_sensors(mbs, exu, node):
    """Stored histories of a node's coordinates and their second time derivatives."""
    import exudyn.itemInterface as eii
    kinds = (exu.OutputVariableType.Coordinates, exu.OutputVariableType.Coordinates_tt)
    return (node,) + tuple(mbs.AddSensor(eii.SensorNode(nodeNumber=node, outputVariableType=k, storeInternal=True))
                           for k in kinds)
