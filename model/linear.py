"""Linearised plant about the reference configuration (the seed's eq. 3 and eqs. 32-34).

M, K, D come from Exudyn (``ComputeLinearizedSystem``) in the ODE2 coordinates q. Inputs and
outputs are linear maps built from the model geometry: a point of a rigid body (Rxyz node at
zero rotation, where the rotation coordinates are the small global rotation vector) moves by
δp = δc + δθ × (p - c); a mesh node of the FFRF fuselage (frame at the origin) by
δp = δp_f + δθ_f × x + Ψ_x η. The tests check both against Exudyn's own outputs.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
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
    rigid: np.ndarray | None = None   # (n, 6) the whole aircraft's rigid translations and rotations (rigid_motions)

    @property
    def n(self) -> int:
        return self.M.shape[0]


def rigid_point_rows(mbs, exu, node, point: np.ndarray) -> np.ndarray:
    """(3, n): displacement of a body-fixed ``point`` [m] (given at the reference) of the rigid body on
    Rxyz ``node``, about the Current configuration: δp = δc - [A r]ₓ G δθ, with A the rotation, r the
    point's body-fixed offset and G (from Exudyn's angular velocity per unit rotation-coordinate rate)
    the Rxyz kinematics; at the reference A = G = I."""
    n = mbs.systemData.ODE2Size()
    start = mbs.GetNodeODE2Index(node)
    ref, cur = exu.ConfigurationType.Reference, exu.ConfigurationType.Current
    c_ref = np.asarray(mbs.GetNodeOutput(node, exu.OutputVariableType.Position, configuration=ref))
    a = np.asarray(mbs.GetNodeOutput(node, exu.OutputVariableType.RotationMatrix, configuration=cur)).reshape(3, 3)
    rows = np.zeros((3, n))
    rows[:, start:start + 3] = np.eye(3)
    rows[:, start + 3:start + 6] = -_skew(a @ (np.asarray(point) - c_ref)) @ rotation_rate_map(mbs, exu, node)
    return rows


def rotation_rate_map(mbs, exu, node) -> np.ndarray:
    """(3, 3) G: global angular velocity per unit rate of the node's three rotation coordinates (Current)."""
    sd, cur = mbs.systemData, exu.ConfigurationType.Current
    start = mbs.GetNodeODE2Index(node)
    saved = np.asarray(sd.GetODE2Coordinates_t(configuration=cur))
    g = np.zeros((3, 3))
    try:
        for k in range(3):
            v = np.zeros_like(saved)
            v[start + 3 + k] = 1.0
            sd.SetODE2Coordinates_t(v.tolist(), configuration=cur)
            g[:, k] = mbs.GetNodeOutput(node, exu.OutputVariableType.AngularVelocity, configuration=cur)
    finally:
        sd.SetODE2Coordinates_t(saved.tolist(), configuration=cur)
    return g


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
        """(3 k, n): displacements of fuselage mesh nodes (rows x0 y0 z0 x1 ...) about the Current
        configuration: δp = δp_f - [A u]ₓ G δθ_f + A Ψ δη with u = x + Ψ η the deformed body-fixed
        position, A and G the frame's rotation and Rxyz rate map (identity at the reference)."""
        plant, red = self.plant, self.plant.reduced
        mbs, exu = plant.mbs, plant.exu
        cur = exu.ConfigurationType.Current
        node_f = plant.fuselage.node_rigid
        a = np.asarray(mbs.GetNodeOutput(node_f, exu.OutputVariableType.RotationMatrix, configuration=cur)).reshape(3, 3)
        g = rotation_rate_map(mbs, exu, node_f)
        eta = np.asarray(mbs.GetNodeOutput(plant.fuselage.node_modal, exu.OutputVariableType.Coordinates,
                                           configuration=cur))
        basis = red.fem.modeBasis["matrix"]
        nodes = np.asarray(mesh_nodes, dtype=int)
        rows = np.zeros((3 * len(nodes), self.n))
        for i, node in enumerate(nodes):
            r = slice(3 * i, 3 * i + 3)
            psi = basis[3 * node:3 * node + 3]
            rows[r, self.fus_frame:self.fus_frame + 3] = np.eye(3)
            rows[r, self.fus_frame + 3:self.fus_frame + 6] = -_skew(a @ (red.node_positions[node] + psi @ eta)) @ g
            rows[r, self.fus_modal:self.fus_modal + self.n_modes] = a @ psi
        return rows


def _pad_rows(cmap: CoordinateMap, pad: str) -> np.ndarray:
    """(3, n): mean displacement of the marker nodes of a pad (the attachment point motion)."""
    nodes = cmap.plant.fuselage.marker_nodes[pad]
    return cmap.fuselage_rows(nodes).reshape(len(nodes), 3, -1).mean(axis=0)


RIGID_TOLERANCE = 1e-3   # largest allowed |K R - exact| / |exact| of the rigid-body motions before they are made exact


def rigid_motions(plant: Plant, centre: np.ndarray) -> np.ndarray:
    """(n, 6): q of the whole aircraft's rigid translations x, y, z and rotations about ``centre`` [m]
    (unit, Current configuration): every node's position moves by δc + δθ × (p - centre), its Rxyz
    coordinates by G⁻¹ δθ, the fuselage's modal coordinates not."""
    mbs, exu = plant.mbs, plant.exu
    cur = exu.ConfigurationType.Current
    r = np.zeros((mbs.systemData.ODE2Size(), 6))
    for node in (s[0] for s in plant.coordinate_sensors):
        if node == plant.fuselage.node_modal:
            continue
        start = mbs.GetNodeODE2Index(node)
        p = np.asarray(mbs.GetNodeOutput(node, exu.OutputVariableType.Position, configuration=cur))
        r[start:start + 3, :3] = np.eye(3)
        r[start:start + 3, 3:] = -_skew(p - centre)
        r[start + 3:start + 6, 3:] = np.linalg.inv(rotation_rate_map(mbs, exu, node))
    return r


def rigid_body_exact(plant: Plant, m: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(K with its action on the six rigid-body motions made exact, those motions R (n, 6)).

    The thrust follows the MGB and its line passes through the centre of mass, gravity is uniform:
    a translation of the whole aircraft changes no force (K R_t = 0), and a rotation δθ leaves only
    the unturned weight, a uniform field: K R_θ δθ = M R_t (a × δθ) with a the thrust per unit mass
    (x'' = g θ, and no moment about the centre of mass). Those motions form a Jordan chain (θ, θ', x, x'),
    whose eigenvalues move with the fourth root of an error: the 3 N/m of round-off in a
    differentiated 1e10 N/m joint are 0.03 s⁻¹ of growth. So K is corrected on them alone,
    K + (K_exact R - K R) (Rᵀ M R)⁻¹ Rᵀ M, which leaves its action on the motions M-orthogonal to
    them; a change above ``RIGID_TOLERANCE`` is a modelling error and raises.
    """
    eq = plant.equilibrium
    from .equilibrium import current_center_of_mass, fuselage_com_map
    r = rigid_motions(plant, current_center_of_mass(plant, fuselage_com_map(plant)))
    a = np.zeros(3) if eq is None or eq.load_factor == 0 else eq.thrust_n / eq.total_mass_kg * eq.thrust_direction
    exact = np.zeros_like(r)
    exact[:, 3:] = m @ r[:, :3] @ _skew(a)
    change = exact - k @ r
    scale = max(np.abs(exact).max(), np.abs(k @ r).max(), 1e-300)
    relative = float(np.abs(change).max() / scale) if np.abs(exact).max() > 0 else float(np.abs(change).max())
    if np.abs(exact).max() > 0 and relative > RIGID_TOLERANCE:
        raise RuntimeError(f"linearisation: the rigid-body motions' stiffness is {relative:.3g} off the exact "
                           f"x'' = g θ (allowed {RIGID_TOLERANCE:g}): the loads do not balance about the centre of mass")
    left = np.linalg.solve(r.T @ m @ r, r.T @ m)
    return k + change @ left, r


def input_output_maps(plant: Plant) -> dict:
    """B_hub, B_act, C_acc, C_strut, C_act, C_fitting for ``plant`` (see :class:`LinearPlant`)."""
    cmap = CoordinateMap(plant)
    red = plant.reduced
    ez = np.array([0.0, 0.0, 1.0])
    hub = cmap.rigid_rows(plant.hub_node, plant.hub_point)                       # (3, n)
    b_hub = np.zeros((cmap.n, 6))
    b_hub[:, :3] = hub.T
    start = plant.mbs.GetNodeODE2Index(plant.hub_node)
    b_hub[start + 3:start + 6, 3:] = rotation_rate_map(plant.mbs, plant.exu, plant.hub_node).T   # Q = Gᵀ M
    b_act, c_strut, c_act, c_fit = [], [], [], []
    for u in plant.units:
        g = u.geometry
        bob = ez @ cmap.rigid_rows(u.node, g.bob)
        bracket = ez @ cmap.rigid_rows(plant.gearbox_node, g.bob)
        b_act.append(bob - bracket)
        c_act.append(bob - bracket)
        if u.strut_node is not None:      # the top rod end's axial elongation (2 k_b: the strut_stiffness below)
            c_strut.append(ez @ (cmap.rigid_rows(plant.gearbox_node, g.strut_top)
                                 - cmap.rigid_rows(u.strut_node, g.strut_top)))
        else:
            c_strut.append(ez @ (cmap.rigid_rows(plant.gearbox_node, g.strut_point)
                                 - cmap.rigid_rows(u.node, g.strut_point)))
        c_fit.append(ez @ (cmap.rigid_rows(u.node, g.pivot) - _pad_rows(cmap, f"fitting_{u.name}")))
    names = tuple(red.points)
    c_acc = cmap.fuselage_rows([red.points[k] for k in names])
    return {"B_hub": b_hub, "B_act": np.array(b_act).T, "C_acc": c_acc, "sensor_names": names,
            "C_strut": np.array(c_strut), "C_act": np.array(c_act), "C_fitting": np.array(c_fit)}


def linearize(plant: Plant) -> LinearPlant:
    """Exudyn's linearisation at the plant's equilibrium (the reference when unloaded) plus the
    input/output maps about the same state (rigid-body rows with the rotated offsets and the Rxyz
    kinematics there: at 1 g the arms turn ~2.7°, enough to spoil the small fitting motion if the
    reference rows were used)."""
    from .sarib import proportional_damping
    from .static_solve import linearized_system
    eq = plant.equilibrium
    if eq is not None:      # the maps below read the Current configuration: the equilibrium
        from .equilibrium import at_rest
        at_rest(plant.mbs, plant.exu, eq.q0, ("Current",))
    m, k, d = linearized_system(plant.mbs, plant.exu)    # about the Initial configuration: the equilibrium
    k, rigid = rigid_body_exact(plant, m, k)
    p = plant.scenario.sarib
    beta = proportional_damping(1.0, p.joint_damping_ratio, p.antiresonance_hz)
    k_strut = 2.0 * p.strut_stiffness if p.strut_bodies else p.strut_stiffness      # the rod end's or the strut's
    return LinearPlant(np.asarray(m), np.asarray(k), np.asarray(d), **input_output_maps(plant),
                       fitting_stiffness=p.fitting_stiffness[0], fitting_damping=beta * p.fitting_stiffness[0],
                       strut_stiffness=k_strut, strut_damping=beta * k_strut,
                       mesh_hash=plant.reduced.cache_key, rigid=rigid)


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
