"""The loaded static equilibrium of the free aircraft at load factor n, and its static figures.

Trim. The rotor thrust T = n g m_total acts at the hub as a follower load (fixed in the MGB's axes,
as the tip-path plane follows the shaft to first order). Its direction is tilted, as cyclic trim does,
so that its line passes through the aircraft's centre of mass, and gravity n g acts on every mass
antiparallel to it: the aircraft hangs at its trim attitude, and the trim angle is the tilt of the
thrust from the rotor shaft (the body z axis). The loads are then self-equilibrated.

Method (free body). Exudyn's ``stabilizerODE2term`` fades to zero at the last load step, which
leaves the free-free Jacobian singular, so the static solve uses a temporary soft support instead:
a 6x6 spring from ground to the fuselage's reference frame (``build.SUPPORT_STIFFNESS``, soft next to
every joint of the model). Loads rise in ``static_solve.LOAD_STEPS`` steps (full Newton). Because
the loads balance, the support's reaction at the solution is only what the trim leaves over: the
thrust's direction in the MGB's axes (the trim variable) is corrected by Broyden's method on the
support's moment, gravity following the thrust's current global direction, and the solve repeated
(each from the last solution) until the reaction is below ``REACTION_TOLERANCE``.
The support is then switched off (``activeConnector``), and the solution is the Initial
configuration of every later run and of the linearisation. Its reaction is reported.

The result is cached like the reduction (:mod:`cache`: plain arrays, ``allow_pickle=False``, keyed on
the plant parameters with the flight condition, the reduction, the sources it depends on and the
library versions; a damaged entry is a miss and is recomputed).
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from .build import Plant
from .static_solve import EquilibriumError, solve_static
from .unit_rig import STANDARD_GRAVITY

__all__ = ["Equilibrium", "EquilibriumError", "equilibrium_at", "settle", "static_figures"]

REACTION_TOLERANCE = 2e-5    # of the thrust (N) and of its moment arm thrust x |hub - CoM| (N m): the support
                             # reaction left at the trimmed equilibrium; at 1 g 2 N and 5 N m, a 0.05 mm offset
                             # of the thrust line, near the static solve's noise
TRIM_ITERATIONS = 12
TRIM_RELAXATION = -0.6     # first Broyden step, as a fraction of the lever estimate (measured: the whole
                           # estimate overshoots by about 1.6x; the MGB pitches under the load)

@dataclass(frozen=True)
class Equilibrium:
    """The plant's static equilibrium at ``load_factor`` (global = fuselage axes at the reference)."""
    load_factor: float
    q0: np.ndarray                 # (n,) ODE2 coordinates
    thrust_direction: np.ndarray   # (3,) unit vector, global, along the thrust (gravity is -n g times it)
    thrust_local: np.ndarray       # (3,) the same in the MGB's axes (the follower load's vector)
    thrust_n: float
    total_mass_kg: float
    suspended_mass_kg: float
    trim_angle_deg: float          # tilt of the thrust from the rotor shaft (+ forward, the nose down)
    support_reaction: np.ndarray   # (6,) N, N m of the soft support at the solution (switched off after)
    strut_force_n: np.ndarray      # (4,) static axial force of each strut, tension +, UNIT_NAMES order
    iterations: int
    solve_time_s: float

    @property
    def gravity(self) -> np.ndarray:
        return -self.load_factor * STANDARD_GRAVITY * self.thrust_direction


def _skew(r: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def mass_budget(plant: Plant) -> tuple[float, np.ndarray, float]:
    """(total mass [kg], centre of mass at the reference [m], suspended mass [kg])."""
    items = plant.flight.masses
    m = sum(it.mass for it in items)
    com = sum(it.mass * it.com for it in items) / m
    return m, com, sum(it.mass for it in items if it.suspended)


def fuselage_com_map(plant: Plant) -> np.ndarray:
    """(3, n_modes): shift of the fuselage's centre of mass per modal coordinate (body axes)."""
    from .craig_bampton import rigid_fields
    red = plant.reduced
    translations = rigid_fields(red.node_positions, red.center_of_mass)[:, :3]
    return (translations.T @ (red.fem.GetMassMatrix() @ red.modes)) / red.mass


def current_center_of_mass(plant: Plant, com_map: np.ndarray, deformed: bool = True) -> np.ndarray:
    """(3,) the aircraft's centre of mass in the Current configuration [m].

    ``deformed=False`` places the fuselage's at its undeformed centre of mass moved with its frame,
    where Exudyn's ``LoadMassProportional`` applies the weight's moment on the FFRF frame (the modal
    coordinates get their full share, Ψᵀ M g): the point about which the model's loads balance.
    """
    mbs, exu = plant.mbs, plant.exu
    cur = exu.ConfigurationType.Current
    total, first = 0.0, np.zeros(3)
    for it in plant.flight.masses:
        if it.name == "fuselage":
            node, modal = plant.fuselage.node_rigid, plant.fuselage.node_modal
            p = np.asarray(mbs.GetNodeOutput(node, exu.OutputVariableType.Position, configuration=cur))
            a = np.asarray(mbs.GetNodeOutput(node, exu.OutputVariableType.RotationMatrix, configuration=cur)).reshape(3, 3)
            eta = np.asarray(mbs.GetNodeOutput(modal, exu.OutputVariableType.Coordinates, configuration=cur))
            c = p + a @ (np.asarray(plant.reduced.center_of_mass) + (com_map @ eta if deformed else 0.0))
        else:
            c = np.asarray(mbs.GetObjectOutputBody(it.body, exu.OutputVariableType.Position, [0.0, 0.0, 0.0],
                                                   configuration=cur))
        total += it.mass
        first += it.mass * c
    return first / total


def _hub_position(plant: Plant) -> tuple[np.ndarray, np.ndarray]:
    """(hub point, hub body's rotation matrix: the follower thrust's axes) in the Current configuration."""
    mbs, exu = plant.mbs, plant.exu
    cur = exu.ConfigurationType.Current
    hub = np.asarray(mbs.GetObjectOutputBody(plant.hub_body, exu.OutputVariableType.Position,
                                             list(plant.hub_local), configuration=cur))
    a = np.asarray(mbs.GetObjectOutputBody(plant.hub_body, exu.OutputVariableType.RotationMatrix,
                                           [0.0, 0.0, 0.0], configuration=cur)).reshape(3, 3)
    return hub, a


def apply_loads(plant: Plant, load_factor: float, direction: np.ndarray, thrust_local: np.ndarray | None = None):
    """Gravity -n g ``direction`` on every mass, the thrust n g m_total along ``direction`` (its vector in
    the MGB's axes ``thrust_local`` if given, else ``direction`` at the reference attitude)."""
    m_total = sum(it.mass for it in plant.flight.masses)
    g = -load_factor * STANDARD_GRAVITY * np.asarray(direction)
    for load in plant.flight.gravity:
        plant.mbs.SetLoadParameter(load, "loadVector", g.tolist())
    local = np.asarray(direction) if thrust_local is None else np.asarray(thrust_local)
    plant.mbs.SetLoadParameter(plant.flight.thrust, "loadVector",
                               (load_factor * STANDARD_GRAVITY * m_total * local).tolist())


def _support_reaction(plant: Plant) -> np.ndarray:
    exu, mbs = plant.exu, plant.mbs
    f = mbs.GetObjectOutput(plant.flight.support, exu.OutputVariableType.ForceLocal)
    t = mbs.GetObjectOutput(plant.flight.support, exu.OutputVariableType.TorqueLocal)
    return np.concatenate([np.asarray(f), np.asarray(t)])


def strut_forces(plant: Plant) -> np.ndarray:
    """(4,) axial strut forces, tension + (Exudyn's ForceLocal z is compression +), Current configuration."""
    out = plant.exu.OutputVariableType.ForceLocal
    return np.array([-float(np.asarray(plant.mbs.GetObjectOutput(u.strut, out))[2]) for u in plant.units])


def solve(plant: Plant, log=print) -> Equilibrium:
    """Trimmed static equilibrium of ``plant`` at its scenario's load factor (see the module docstring)."""
    n = plant.scenario.flight.load_factor
    mbs, exu = plant.mbs, plant.exu
    m_total, com, m_susp = mass_budget(plant)
    com_map = fuselage_com_map(plant)
    hub, rot = plant.hub_point, np.eye(3)
    mbs.SetObjectParameter(plant.flight.support, "activeConnector", True)
    iterations, t0, reaction = 0, time.perf_counter(), np.full(6, np.inf)
    thrust = n * STANDARD_GRAVITY * m_total
    step = inverse = last_moment = None
    try:
        local = (hub - com) / np.linalg.norm(hub - com)        # the thrust in the MGB's axes: the trim variable
        for _ in range(TRIM_ITERATIONS):
            used, direction = local, rot @ local                           # gravity antiparallel to the thrust as it now points
            apply_loads(plant, n, direction, local)
            stats = solve_static(mbs, exu, n, label="aircraft")
            iterations += stats["iterations"]
            reaction = _support_reaction(plant)
            hub, rot = _hub_position(plant)
            arm = float(np.linalg.norm(hub - com))
            if (np.abs(reaction[:3]).max() < REACTION_TOLERANCE * thrust
                    and np.abs(reaction[3:]).max() < REACTION_TOLERANCE * thrust * arm):
                break
            # tilt the thrust so that its moment about the centre of mass takes over the support's: Broyden's
            # method on the direction, started from that lever estimate scaled by TRIM_RELAXATION (measured)
            lever = hub - current_center_of_mass(plant, com_map)
            unit = lever / np.linalg.norm(lever)
            moment = reaction[3:] - (reaction[3:] @ unit) * unit      # the yaw part is no trim's
            if step is None:
                inverse = TRIM_RELAXATION / (thrust * lever @ lever) * -_skew(lever)
            else:
                dy = moment - last_moment
                if dy @ dy > 0:
                    inverse = inverse + np.outer(-step - inverse @ dy, dy) / (dy @ dy)
            last_moment = moment
            new = local + rot.T @ (inverse @ moment)
            new /= np.linalg.norm(new)
            step, local = rot @ (new - local), new
        else:
            raise EquilibriumError(f"aircraft: the trim at load factor n = {n:g} left a support reaction of "
                                   f"{np.abs(reaction).max():.3g} N / N m after {TRIM_ITERATIONS} trim updates "
                                   f"({iterations} Newton iterations)")
    finally:
        mbs.SetObjectParameter(plant.flight.support, "activeConnector", False)
    elapsed = time.perf_counter() - t0
    q0 = np.asarray(mbs.systemData.GetODE2Coordinates(configuration=exu.ConfigurationType.Current))
    trim = trim_angle_deg(rot, direction)
    log(f"equilibrium at n = {n:g}: trim {trim:.3f} deg, support reaction {np.abs(reaction).max():.2g} N / N m, "
        f"{iterations} Newton iterations, {elapsed:.2f} s")
    return Equilibrium(n, q0, direction, used, n * STANDARD_GRAVITY * m_total, m_total, m_susp, trim, reaction,
                       strut_forces(plant), iterations, elapsed)


def trim_angle_deg(rot: np.ndarray, direction: np.ndarray) -> float:
    """Tilt [deg] of the thrust ``direction`` from the rotor shaft (MGB z axis, ``rot`` its rotation),
    positive towards the nose (-x)."""
    local = rot.T @ direction
    angle = float(np.degrees(np.arccos(np.clip(local[2], -1.0, 1.0))))
    return angle if local[0] <= 0 else -angle


def unloaded(plant: Plant) -> Equilibrium:
    """The n = 0 reference: every load zero, q0 = 0 (today's unloaded aircraft)."""
    m_total, com, m_susp = mass_budget(plant)
    direction = (plant.hub_point - com) / np.linalg.norm(plant.hub_point - com)
    n = plant.mbs.systemData.ODE2Size()
    return Equilibrium(0.0, np.zeros(n), direction, direction, 0.0, m_total, m_susp, 0.0, np.zeros(6), np.zeros(4), 0, 0.0)


FIELDS = ("load_factor", "q0", "thrust_direction", "thrust_local", "thrust_n", "total_mass_kg", "suspended_mass_kg",
          "trim_angle_deg", "support_reaction", "strut_force_n", "iterations", "solve_time_s")


def cache_entry(plant: Plant) -> tuple[str, dict, list]:
    """(name, inputs, sources) of the plant's equilibrium in :mod:`cache` (keyed on the plant parameters
    with the flight condition, the reduction, this module's sources and the library versions)."""
    from .cache import source_files
    return ("equilibrium", {"plant": plant.scenario.key(), "reduction": plant.reduced.cache_key},
            source_files("davi.model.equilibrium", "davi.model.build"))


def _cached(plant: Plant, log) -> Equilibrium:
    """The equilibrium from the cache, solved (and stored as plain arrays) when it has no usable entry."""
    from .cache import get_or_compute
    name, inputs, sources = cache_entry(plant)
    def compute() -> dict:
        eq = solve(plant, log)                  # once: every field comes from the same solve
        return {k: np.asarray(getattr(eq, k)) for k in FIELDS}

    arrays = get_or_compute(name, inputs, sources, compute, log=log)
    values = {k: (v if v.ndim else v.item()) for k, v in ((k, np.asarray(arrays[k])) for k in FIELDS)}
    if values["q0"].shape != (plant.mbs.systemData.ODE2Size(),):
        raise RuntimeError(f"equilibrium cache entry has {values['q0'].shape} coordinates for a plant of "
                           f"{plant.mbs.systemData.ODE2Size()}")
    return Equilibrium(**values)


def equilibrium_at(plant: Plant, load_factor: float, log=print) -> Equilibrium:
    """The (cached) equilibrium of ``plant`` at another ``load_factor``; a cache miss solves it on ``plant``,
    whose loads and state it then leaves there (settle again after)."""
    from .params import FlightParams
    if load_factor == 0.0:
        return unloaded(plant)
    s = plant.scenario
    other = dataclasses.replace(plant, scenario=dataclasses.replace(s, flight=FlightParams(load_factor)))
    return _cached(other, log)


def settle(plant: Plant, log=print) -> Plant:
    """``plant`` at its equilibrium: loads set, Initial and Current configuration = q0, support off."""
    n = plant.scenario.flight.load_factor
    if n == 0.0:
        eq = unloaded(plant)
        apply_loads(plant, 0.0, eq.thrust_direction)      # every load zero (another load factor's solve may have set them)
    else:
        eq = _cached(plant, log)
        apply_loads(plant, n, eq.thrust_direction, eq.thrust_local)
    at_rest(plant.mbs, plant.exu, eq.q0)
    return dataclasses.replace(plant, equilibrium=eq)


def at_rest(mbs, exu, q0: np.ndarray, configurations=("Initial", "Current")) -> None:
    """Coordinates ``q0`` and zero velocities in the given configurations (after a run the Current
    state is that run's last one)."""
    sd = mbs.systemData
    for name in configurations:
        c = getattr(exu.ConfigurationType, name)
        sd.SetODE2Coordinates(np.asarray(q0).tolist(), configuration=c)
        sd.SetODE2Coordinates_t(np.zeros(len(q0)).tolist(), configuration=c)
