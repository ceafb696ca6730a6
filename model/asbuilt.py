"""Closed-form estimates of what the as-built parts add (checked against the built plant by the tests and
``benchmarks/bench_asbuilt.py``), and the stop's impact on a two-body rig.

- :func:`hub_rocking_hz`: the hub's pitch rocking on the mast. Planar model: MGB (its mass and pitch
  inertia) and hub + mast (its own) joined at the mast foot by the mast spring's rotational stiffness (its
  translation rigid), the MGB held horizontally at the fitting pads by the four leaf springs' in-plane
  stiffness and otherwise free (the suspension's pitch stiffness is three orders below the mast's).
- :func:`hub_yaw_hz`: the same two bodies about the rotor axis: mast torsion in series with the leaf
  springs' tangential stiffness at the pads' radius.
- :func:`strut_spin_hz`: a strut's spin on its two rod ends (:mod:`unit_parts`).
- The geometric stiffness of the preloaded pinned strut on the arm is :func:`sarib.geometric_stiffness`.
- :func:`stop_rebound`: a bob of mass m hitting the stop element of the plant at v₀, the rebound ratio.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from .unit_parts import strut_spin_hz  # noqa: F401 (an estimate of this module's list)


def _two_body_hz(m1, j1, d1, m2, j2, d2, k_joint, k_pad, z_pad) -> np.ndarray:
    """Frequencies [Hz] of (u, θ1, θ2): the joint's horizontal motion u, MGB and hub rotations; MGB centre d1
    below the joint, hub centre d2 above it, a horizontal spring k_pad at z_pad below the joint."""
    mass = np.array([[m1 + m2, -m1 * d1, m2 * d2], [-m1 * d1, m1 * d1 ** 2 + j1, 0.0], [m2 * d2, 0.0, m2 * d2 ** 2 + j2]])
    k = np.zeros((3, 3))
    k[1:, 1:] = k_joint * np.array([[1.0, -1.0], [-1.0, 1.0]])
    r = np.array([1.0, -z_pad, 0.0])
    k += k_pad * np.outer(r, r)
    w2 = sla.eigh(k, mass, eigvals_only=True)
    return np.sqrt(np.clip(w2, 0.0, None)) / (2 * np.pi)


def _mast_geometry(s):
    g = s.gearbox
    foot = g.mgb_cg_height + 0.5 * g.mgb_size[2]             # above the pads
    return foot - g.mgb_cg_height, g.hub_height - foot, foot


def hub_rocking_hz(s) -> float:
    """The hub's pitch rocking on the mast [Hz] (planar two-body estimate, see the module docstring)."""
    g = s.gearbox
    d1, d2, foot = _mast_geometry(s)
    f = _two_body_hz(g.mgb_mass, g.mgb_inertia[1], d1, g.hub_mass, g.hub_inertia[1], d2, g.mast_stiffness[1],
                     4 * s.sarib.leaf_translation_stiffness[0], foot)
    return float(f[f > 1.0].min())


def hub_yaw_hz(s, pad_radius: float) -> float:
    """MGB + hub yawing [Hz]: hub on the mast's torsion, MGB on the leaf springs (tangential, at ``pad_radius``)."""
    g = s.gearbox
    j = np.diag([g.mgb_inertia[2], g.hub_inertia[2]])
    k_t, k_l = g.mast_stiffness[1], 4 * s.sarib.leaf_translation_stiffness[0] * pad_radius ** 2
    k = np.array([[k_t + k_l, -k_t], [-k_t, k_t]])
    return float(np.sqrt(sla.eigh(k, j, eigvals_only=True).min()) / (2 * np.pi))


def stop_rebound(stiffness: float, damping: float, mass: float, speed: float, step_size: float,
                 spectral_radius: float = 0.8) -> float:
    """Rebound ratio -v_after / v_before of a bob of ``mass`` [kg] thrown at ``speed`` [m/s] onto the plant's
    stop element (:func:`unit_parts.add_stop`, ``stiffness`` [N/m], ``damping`` [N s/m]) from an anchor body
    of 1e4 x its mass, integrated by Exudyn's generalized-alpha at ``step_size`` [s] as the plant is."""
    from types import SimpleNamespace

    from .build import rigid_body
    from .exu import load_exudyn
    from .unit_parts import add_stop
    exu = load_exudyn(True)
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    anchor, _ = rigid_body(mbs, exu, "anchor", np.zeros(3), 1e4 * mass, np.eye(3) * 1e4 * mass)
    import exudyn.rigidBodyUtilities as rbu
    bob = mbs.CreateRigidBody(referencePosition=[0.0, 0.0, 0.0], initialVelocity=[0.0, 0.0, speed],
                              inertia=rbu.RigidBodyInertia(mass=mass, inertiaTensor=np.eye(3) * mass, com=np.zeros(3)),
                              nodeType=exu.NodeType.RotationRxyz, returnDict=True)["bodyNumber"]
    clearance, travel = 5e-4, 2e-3            # the upper stop 0.5 mm away, the lower one 2 mm behind the start
    stop, _, _ = add_stop(mbs, exu, SimpleNamespace(stop_stiffness=stiffness, stop_damping=damping),
                               anchor, [0, 0, 0], bob, [0, 0, 0])
    v_sensor = mbs.AddSensor(exu.itemInterface.SensorObject(objectNumber=stop, storeInternal=True,
                                                            outputVariableType=exu.OutputVariableType.Velocity))
    mbs.Assemble()
    mbs.SetObjectParameter(stop, "limitStopsLower", -travel)
    mbs.SetObjectParameter(stop, "limitStopsUpper", clearance)
    end = clearance / speed + 1.2 * np.pi * np.sqrt(mass / stiffness)     # past the contact, before the other stop
    settings = exu.SimulationSettings()
    settings.timeIntegration.numberOfSteps = int(round(end / step_size))
    settings.timeIntegration.endTime = settings.timeIntegration.numberOfSteps * step_size
    settings.timeIntegration.generalizedAlpha.spectralRadius = spectral_radius
    settings.timeIntegration.verboseMode = 0
    settings.solution.file.write = False
    mbs.SolveDynamic(settings)
    v = np.asarray(mbs.GetSensorStoredData(v_sensor))[:, 1]
    return float(-v[-1] / speed)
