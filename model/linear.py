"""Linearised plant about the reference configuration (the seed's eq. 3 and eqs. 32-34).

M, K, D come from Exudyn (``ComputeLinearizedSystem``) in the ODE2 coordinates q. Inputs and
outputs are linear maps built from the model geometry: a point of a rigid body (Rxyz node at
zero rotation, where the rotation coordinates are the small global rotation vector) moves by
δp = δc + δθ × (p - c); a mesh node of the FFRF fuselage (frame at the origin) by
δp = δp_f + δθ_f × x + Ψ_x η. The tests check both against Exudyn's own outputs.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .build import Plant

HUB_INPUTS = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")


def _skew(r: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


@dataclass(frozen=True)
class LinearPlant:
    M: np.ndarray            # (n, n) mass matrix
    K: np.ndarray            # (n, n) stiffness
    D: np.ndarray            # (n, n) damping
    B_hub: np.ndarray        # (n, 6) generalized forces of unit hub Fx Fy Fz Mx My Mz
    B_act: np.ndarray        # (n, 4) unit actuator forces FR FL RR RL (+ bob up, MGB down)
    C_acc: np.ndarray        # (3 Ns, n) positions of the accelerometers (acceleration = C q̈)
    sensor_names: tuple
    C_strut: np.ndarray      # (4, n) strut axial elongation; force = k_b (1 + jω β) C_strut q
    C_act: np.ndarray        # (4, n) actuator stroke (bob minus MGB bracket, vertical)
    C_fitting: np.ndarray    # (4, n) vertical relative displacement arm - fuselage at each fitting
    fitting_stiffness: float
    fitting_damping: float
    strut_stiffness: float
    strut_damping: float
    mesh_hash: str

    @property
    def n(self) -> int:
        return self.M.shape[0]


def rigid_point_rows(mbs, exu, node, point: np.ndarray) -> np.ndarray:
    """(3, n): displacement of a body-fixed ``point`` [m] of the rigid body on Rxyz ``node``."""
    n = mbs.systemData.ODE2Size()
    start = mbs.GetNodeODE2Index(node)
    c = np.asarray(mbs.GetNodeOutput(node, exu.OutputVariableType.Position,
                                     configuration=exu.ConfigurationType.Reference))
    rows = np.zeros((3, n))
    rows[:, start:start + 3] = np.eye(3)
    rows[:, start + 3:start + 6] = -_skew(np.asarray(point) - c)
    return rows


class CoordinateMap:
    """Where each Exudyn node's coordinates sit in q, and linear point maps built from them."""

    def __init__(self, plant: Plant):
        mbs = plant.mbs
        self.n = mbs.systemData.ODE2Size()
        self.plant = plant
        self.fus_frame = mbs.GetNodeODE2Index(plant.fuselage.node_rigid)
        self.fus_modal = mbs.GetNodeODE2Index(plant.fuselage.node_modal)
        self.n_modes = plant.fuselage.n_modes

    def rigid_rows(self, node, point: np.ndarray) -> np.ndarray:
        """(3, n): displacement of a body-fixed ``point`` [m] of the rigid body on ``node``."""
        return rigid_point_rows(self.plant.mbs, self.plant.exu, node, point)

    def fuselage_rows(self, mesh_nodes) -> np.ndarray:
        """(3 k, n): displacements of fuselage mesh nodes (rows x0 y0 z0 x1 ...)."""
        red = self.plant.reduced
        basis = red.fem.modeBasis["matrix"]
        nodes = np.asarray(mesh_nodes, dtype=int)
        rows = np.zeros((3 * len(nodes), self.n))
        for i, node in enumerate(nodes):
            r = slice(3 * i, 3 * i + 3)
            rows[r, self.fus_frame:self.fus_frame + 3] = np.eye(3)
            rows[r, self.fus_frame + 3:self.fus_frame + 6] = -_skew(red.node_positions[node])
            rows[r, self.fus_modal:self.fus_modal + self.n_modes] = basis[3 * node:3 * node + 3]
        return rows


def _pad_rows(cmap: CoordinateMap, pad: str) -> np.ndarray:
    """(3, n): mean displacement of the marker nodes of a pad (the attachment point motion)."""
    nodes = cmap.plant.fuselage.marker_nodes[pad]
    return cmap.fuselage_rows(nodes).reshape(len(nodes), 3, -1).mean(axis=0)


def input_output_maps(plant: Plant) -> dict:
    """B_hub, B_act, C_acc, C_strut, C_act, C_fitting for ``plant`` (see :class:`LinearPlant`)."""
    cmap = CoordinateMap(plant)
    red = plant.reduced
    ez = np.array([0.0, 0.0, 1.0])
    hub = cmap.rigid_rows(plant.gearbox_node, plant.hub_point)                   # (3, n)
    b_hub = np.zeros((cmap.n, 6))
    b_hub[:, :3] = hub.T
    start = plant.mbs.GetNodeODE2Index(plant.gearbox_node)
    b_hub[start + 3:start + 6, 3:] = np.eye(3)
    b_act, c_strut, c_act, c_fit = [], [], [], []
    for u in plant.units:
        g = u.geometry
        bob = ez @ cmap.rigid_rows(u.node, g.bob)
        bracket = ez @ cmap.rigid_rows(plant.gearbox_node, g.bob)
        b_act.append(bob - bracket)
        c_act.append(bob - bracket)
        c_strut.append(ez @ (cmap.rigid_rows(plant.gearbox_node, g.strut_point)
                             - cmap.rigid_rows(u.node, g.strut_point)))
        c_fit.append(ez @ (cmap.rigid_rows(u.node, g.pivot) - _pad_rows(cmap, f"fitting_{u.name}")))
    names = tuple(red.points)
    c_acc = cmap.fuselage_rows([red.points[k] for k in names])
    return {"B_hub": b_hub, "B_act": np.array(b_act).T, "C_acc": c_acc, "sensor_names": names,
            "C_strut": np.array(c_strut), "C_act": np.array(c_act), "C_fitting": np.array(c_fit)}


def linearize(plant: Plant) -> LinearPlant:
    """Exudyn's linearisation at the reference configuration plus the input/output maps."""
    from .sarib import proportional_damping
    m, k, d = plant.mbs.ComputeLinearizedSystem()
    p = plant.scenario.sarib
    beta = proportional_damping(1.0, p.joint_damping_ratio, p.antiresonance_hz)
    return LinearPlant(np.asarray(m), np.asarray(k), np.asarray(d), **input_output_maps(plant),
                       fitting_stiffness=p.fitting_stiffness[0], fitting_damping=beta * p.fitting_stiffness[0],
                       strut_stiffness=p.strut_stiffness, strut_damping=beta * p.strut_stiffness,
                       mesh_hash=plant.reduced.cache_key)


def frequency_response(lp: LinearPlant, freq_hz: np.ndarray, inputs: np.ndarray) -> np.ndarray:
    """(F, n, k) complex displacement response q(jω) to unit harmonic inputs (columns of ``inputs``)."""
    out = np.empty((len(freq_hz), lp.n, inputs.shape[1]), dtype=complex)
    for i, f in enumerate(np.atleast_1d(freq_hz)):
        w = 2 * np.pi * f
        out[i] = np.linalg.solve(lp.K - w * w * lp.M + 1j * w * lp.D, inputs)
    return out


def accelerance(lp: LinearPlant, freq_hz, inputs: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """(F, r, k) complex accelerance rows·q̈ per unit input: -ω² C (K - ω²M + jωD)⁻¹ B (eq. 34)."""
    q = frequency_response(lp, freq_hz, inputs)
    w2 = (2 * np.pi * np.atleast_1d(freq_hz)) ** 2
    return -w2[:, None, None] * np.einsum("rn,fnk->frk", rows, q)
