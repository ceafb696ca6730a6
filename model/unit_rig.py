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

from .build import _rigid_body, _spring, add_unit
from .exu import load_exudyn
from .linear import rigid_point_rows
from .params import Scenario
from .sarib import tuned_leaf_stiffness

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


def build_rig(s: Scenario):
    """(mbs, exu, unit handles, block node) of the isolated-unit rig, assembled."""
    exu = load_exudyn(s.solver.fast_module)     # before anything else imports exudyn
    import exudyn.itemInterface as eii
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    ground = mbs.AddObject(eii.ObjectGround())
    pivot = np.array([s.gearbox.axis_x - 0.6, 0.0, 2.0])
    pad = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=ground, localPosition=list(pivot)))
    quarter = (s.gearbox.mgb_mass + s.gearbox.hub_mass) / 4
    com = np.array([s.gearbox.axis_x, 0.0, 2.0 + s.gearbox.mgb_cg_height])
    block, node = _rigid_body(mbs, exu, "mgb_quarter", com, quarter, np.diag(s.gearbox.mgb_inertia) / 4)
    guide = np.diag([GUIDE_STIFFNESS, GUIDE_STIFFNESS, 0.0] + [GUIDE_STIFFNESS] * 3)
    _spring(mbs, ground, com, block, [0, 0, 0], guide, np.zeros((6, 6)))
    unit = add_unit(mbs, exu, s, "FL", pad, pivot, block, com, tuned_leaf_stiffness(s.sarib))
    mbs.Assemble()
    return sc, mbs, exu, unit, node


def isolated_unit_antiresonance(s: Scenario) -> dict:
    """Anti-resonance of the isolated unit from the Exudyn rig and from the analytic formula [Hz]."""
    from .sarib import antiresonance_hz
    sc, mbs, exu, unit, node = build_rig(s)
    m, k, _ = (np.asarray(x) for x in mbs.ComputeLinearizedSystem())
    start = mbs.GetNodeODE2Index(node)
    b = np.zeros(len(m))
    b[start + 2] = 1.0
    c = s.sarib.fitting_stiffness[0] * rigid_point_rows(mbs, exu, unit.node, unit.geometry.pivot)[2]
    zeros = transfer_zeros_hz(m, k, b, c)
    analytic = antiresonance_hz(s.sarib, tuned_leaf_stiffness(s.sarib))
    model = float(zeros[np.argmin(np.abs(zeros - analytic))]) if len(zeros) else float("nan")
    return {"analytic": analytic, "model": model, "all_zeros_hz": zeros.tolist(),
            "k_theta": tuned_leaf_stiffness(s.sarib)}
