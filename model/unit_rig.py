"""The isolated SARIB unit in Exudyn: one unit between a blocked base and a quarter of the MGB.

The MGB block is guided vertically by a spring to ground that is stiff in the horizontal
translations and all rotations and has no vertical stiffness, so the rig is the planar model
of :mod:`sarib` built with the very same ``add_unit`` as the full plant. The anti-resonance is
the zero of the undamped transfer from a vertical force on the block to the vertical fitting
force, found exactly as a finite eigenvalue of the bordered pencil
[[K, b], [c, 0]] - λ [[M, 0], [0, 0]].
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from .build import add_unit, rigid_body, spring
from .exu import load_exudyn
from .params import Scenario
from .sarib import tuned_leaf_stiffness
from .static_solve import linearized_system, solve_static

STANDARD_GRAVITY = 9.80665   # m/s², g_n

GUIDE_STIFFNESS = 1.0e10   # N/m and N m/rad: the vertical guide of the MGB block


def transfer_zeros_hz(m: np.ndarray, k: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Real positive zeros [Hz] of c (K - ω² M)⁻¹ b, ascending."""
    n = len(m)
    a = np.block([[k, b[:, None]], [c[None, :], np.zeros((1, 1))]])
    e = np.zeros((n + 1, n + 1))
    e[:n, :n] = m
    lam = sla.eigvals(a, e)
    lam = lam[np.isfinite(lam)]
    lam = lam[(np.abs(lam.imag) < 1e-6 * np.maximum(np.abs(lam.real), 1.0)) & (lam.real > 0)]
    return np.sort(np.sqrt(lam.real) / (2 * np.pi))


def build_rig(s: Scenario, k_theta: float, load_factor: float = 0.0):
    """(mbs, exu, unit handles, block node) of the isolated-unit rig, assembled and, for
    ``load_factor`` n > 0, settled at its static equilibrium under its share of the flight load:
    gravity n g on the block and the unit, and n g m_total / 4 lifting the block (a quarter of the
    trimmed thrust; the block is a quarter of MGB + hub)."""
    exu = load_exudyn(s.solver.fast_module)     # before anything else imports exudyn
    import exudyn.itemInterface as eii
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    ground = mbs.AddObject(eii.ObjectGround())
    pivot = np.array([s.gearbox.axis_x - 0.6, 0.0, 2.0])
    pad = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=ground, localPosition=list(pivot)))
    quarter = (s.gearbox.mgb_mass + s.gearbox.hub_mass) / 4
    com = np.array([s.gearbox.axis_x, 0.0, 2.0 + s.gearbox.mgb_cg_height])
    block, node = rigid_body(mbs, exu, "mgb_quarter", com, quarter, np.diag(s.gearbox.mgb_inertia) / 4)
    guide = np.diag([GUIDE_STIFFNESS, GUIDE_STIFFNESS, 0.0] + [GUIDE_STIFFNESS] * 3)
    spring(mbs, ground, com, block, [0, 0, 0], guide, np.zeros((6, 6)))
    unit = add_unit(mbs, exu, s, "FL", pad, pivot, block, com, k_theta)
    if load_factor > 0:
        g = load_factor * STANDARD_GRAVITY
        for body in (block, unit.body) + ((unit.strut_body,) if unit.strut_body is not None else ()):
            mbs.AddLoad(eii.LoadMassProportional(markerNumber=mbs.AddMarker(eii.MarkerBodyMass(bodyNumber=body)),
                                                 loadVector=[0.0, 0.0, -g]))
        lift = g * total_mass(s) / 4
        m_block = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=block, localPosition=[0.0, 0.0, 0.0]))
        mbs.AddLoad(eii.LoadForceVector(markerNumber=m_block, loadVector=[0.0, 0.0, lift]))
    mbs.Assemble()
    if load_factor > 0:
        solve_static(mbs, exu, load_factor, label="isolated SARIB unit")
    return sc, mbs, exu, unit, node


def total_mass(s: Scenario) -> float:
    """Aircraft mass [kg] from the parameters: fuselage FE (non-structural mass included), MGB + hub,
    four units (with their strut bodies), two engines (the built plant's mass budget; tests check they agree)."""
    return (s.fuselage.mass + s.gearbox.mgb_mass + s.gearbox.hub_mass
            + 4 * (s.sarib.arm_mass + s.sarib.bob_mass + (s.sarib.strut_mass if s.sarib.strut_bodies else 0.0))
            + 2 * s.engines.mass)


def _pivot_rise_row(mbs, exu, unit, eps: float = 1e-7) -> np.ndarray:
    """(n,) derivative of the arm pivot's vertical position with respect to q at the current state
    (times k_f: the vertical force the fitting passes to the base)."""
    sd, cur = mbs.systemData, exu.ConfigurationType.Current
    local = list(unit.geometry.pivot - unit.geometry.com)
    q0 = np.asarray(sd.GetODE2Coordinates(configuration=cur))
    row = np.zeros(len(q0))
    for j in range(len(q0)):
        for sign in (1.0, -1.0):
            q = q0.copy()
            q[j] += sign * eps
            sd.SetODE2Coordinates(q.tolist(), configuration=cur)
            z = mbs.GetObjectOutputBody(unit.body, exu.OutputVariableType.Position, local, configuration=cur)[2]
            row[j] += sign * z / (2 * eps)
    sd.SetODE2Coordinates(q0.tolist(), configuration=cur)
    return row


def rig_antiresonance(s: Scenario, k_theta: float, load_factor: float = 0.0) -> dict:
    """The preloaded rig at ``load_factor``: anti-resonance [Hz] of block force -> fitting force,
    linearised at the rig's equilibrium, with the static arm rotation [rad] and strut tension [N]."""
    sc, mbs, exu, unit, node = build_rig(s, k_theta, load_factor)
    m, k, _ = linearized_system(mbs, exu)
    start = mbs.GetNodeODE2Index(node)
    b = np.zeros(len(m))
    b[start + 2] = 1.0
    zeros = transfer_zeros_hz(m, k, b, s.sarib.fitting_stiffness[0] * _pivot_rise_row(mbs, exu, unit))
    target = s.sarib.antiresonance_hz
    model = float(zeros[np.argmin(np.abs(zeros - target))]) if len(zeros) else float("nan")
    cur = exu.ConfigurationType.Current
    arm = np.asarray(mbs.GetNodeOutput(unit.node, exu.OutputVariableType.Coordinates, configuration=cur))
    rotation = float(np.dot(arm[3:6], unit.geometry.e_t))      # Rxyz about one horizontal axis: the angle
    tension = -float(np.asarray(mbs.GetObjectOutput(unit.strut, exu.OutputVariableType.ForceLocal))[2])
    return {"model_hz": model, "all_zeros_hz": zeros.tolist(), "arm_rotation_rad": rotation,
            "strut_tension_n": tension, "load_factor": load_factor, "k_theta": k_theta}


def isolated_unit_antiresonance(s: Scenario, k_theta: float | None = None, load_factor: float = 0.0) -> dict:
    """Anti-resonance of the isolated unit [Hz]: the Exudyn rig preloaded at ``load_factor`` and the
    closed form of :mod:`sarib` with the geometric stiffness of that preload.

    ``k_theta`` defaults to the unloaded closed-form tuning (:func:`sarib.tuned_leaf_stiffness`).
    """
    from .sarib import loaded_antiresonance_hz
    k_theta = tuned_leaf_stiffness(s.sarib) if k_theta is None else k_theta
    rig = rig_antiresonance(s, k_theta, load_factor)
    analytic = loaded_antiresonance_hz(s.sarib, k_theta, rig["strut_tension_n"], rig["arm_rotation_rad"],
                                       load_factor)
    return {"analytic": analytic, "model": rig["model_hz"], "all_zeros_hz": rig["all_zeros_hz"],
            "k_theta": k_theta, "load_factor": load_factor, "arm_rotation_rad": rig["arm_rotation_rad"],
            "strut_tension_n": rig["strut_tension_n"]}
