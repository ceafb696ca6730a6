"""The Exudyn engine: generalized-alpha with a pre-step hook, behind the :class:`~davi.model.engines.Engine`
interface.

The hook is where plant and controller meet. Exudyn calls it with t = end of the coming step
while the sensors still hold the previous step: it reads the controller's channels and lets the
shared step logic (model/step_logic.py) produce the hub load and the actuator forces, which it
writes (both held at their end-of-step values, consistent with the implicit integrator).
"""
from __future__ import annotations

import time as wall
from typing import TYPE_CHECKING, Sequence

import numpy as np

from . import interrupt
from .channels import parse_channel
from .engine_interface import PlantChange
from .exu import is_fast
from .plant_facts import static_strut_forces
from .run_meta import run_meta
from .step_logic import StepLogic, second_moment
from .travel import reset_contacts

if TYPE_CHECKING:
    from .build import Plant


class ExudynEngine:
    """The multibody model integrated by Exudyn (module docstring); nothing is kept between runs
    (``prepared`` is unused: the plant's state is the integrator's)."""

    def __init__(self, prepared=None):
        self.prepared = prepared

    def run(self, plant, logic: StepLogic, duration: float, label: str,
            plant_changes: Sequence[PlantChange] = ()) -> dict:
        from .build import Plant        # (the linear engine's runs need neither it nor scipy, which it imports)
        if not isinstance(plant, Plant):
            raise TypeError("the Exudyn engine needs the Plant of model.build, not a linear model")
        if plant_changes:
            raise ValueError("the Exudyn engine does not change its plant mid-run")
        return simulate_exudyn(plant, logic, duration, label)


def channel_reader(plant: Plant, channels: Sequence[str]):
    """A function () -> (E,) reading the named channels from Exudyn's current sensor values."""
    get = plant.mbs.GetSensorValues
    units = {u.name: u for u in plant.units}
    static = static_strut_forces(plant)
    plan = []
    for ch in channels:
        kind, name, axis = parse_channel(ch, plant.fuselage.sensors)
        if kind == "strut":     # tension +, the dynamic part about the equilibrium (ForceLocal z is compression +)
            plan.append((units[name].strut_force, axis, -1.0, static[[u.name for u in plant.units].index(name)]))
        else:                   # accelerations are zero at the equilibrium
            plan.append((plant.fuselage.sensors[name], axis, 1.0, 0.0))
    return lambda: np.array([sign * get(s)[i] - offset for s, i, sign, offset in plan])


def _coil_velocity_reader(plant: Plant):
    """A function () -> (4,) coil relative velocities [m/s] (bob minus MGB bracket, vertical) from the sensors."""
    get = plant.mbs.GetSensorValues
    pairs = [(u.velocity_bob, u.velocity_mgb) for u in plant.units]
    return lambda: np.array([get(b)[2] - get(m)[2] for b, m in pairs])


def _settings(plant: Plant, duration: float):
    """Exudyn's settings for ``duration`` physical seconds: its own time runs ``time_warp()`` times faster."""
    exu, p = plant.exu, plant.scenario.solver
    s = exu.SimulationSettings()
    s.timeIntegration.numberOfSteps = int(round(duration / p.step_size))
    s.timeIntegration.endTime = duration * p.time_warp()
    s.timeIntegration.verboseMode = 0
    s.timeIntegration.generalizedAlpha.spectralRadius = p.spectral_radius
    s.timeIntegration.newton.relativeTolerance = p.newton_tolerance
    s.timeIntegration.newton.absoluteTolerance = p.newton_absolute_tolerance
    s.timeIntegration.newton.useModifiedNewton = p.modified_newton
    s.solution.file.write = False
    s.solution.sensors.writePeriod = p.step_size * p.time_warp() * p.store_every
    s.show.statistics = False
    s.show.computationTime = False
    return s


def _stored(plant: Plant, sensor) -> np.ndarray:
    return np.asarray(plant.mbs.GetSensorStoredData(sensor))


def _coordinates(plant: Plant, n_rows: int) -> tuple[np.ndarray, np.ndarray]:
    """(q, q̈) histories (T, n) assembled from the per-node coordinate sensors."""
    n = plant.mbs.systemData.ODE2Size()
    q, qdd = np.zeros((n_rows, n)), np.zeros((n_rows, n))
    for node, s_pos, s_acc in plant.coordinate_sensors:
        start = plant.mbs.GetNodeODE2Index(node)
        pos, acc = _stored(plant, s_pos)[:n_rows, 1:], _stored(plant, s_acc)[:n_rows, 1:]
        q[:, start:start + pos.shape[1]] = pos
        qdd[:, start:start + acc.shape[1]] = acc
    return q, qdd


def _exudyn_outputs(plant: Plant) -> dict:
    """Exudyn's stored sensor data as the arrays of a result (physical time, accelerations, struts, stroke,
    q, q̈). Values are taken as they are: with the time warp the trapezoidal steady state at the pre-warp
    frequency is the continuous one, velocities and accelerations included."""
    names = list(plant.fuselage.sensors)
    acc = [_stored(plant, plant.fuselage.sensors[k]) for k in names]
    rows = min(len(a) for a in acc)
    strut = np.stack([-_stored(plant, u.strut_force)[:rows, 3] for u in plant.units], axis=1) - static_strut_forces(plant)
    vel = np.stack([_stored(plant, u.velocity_bob)[:rows, 3] - _stored(plant, u.velocity_mgb)[:rows, 3]
                    for u in plant.units], axis=1)
    q, qdd = _coordinates(plant, rows)
    travel = np.stack([_stored(plant, u.stop_sensor)[:rows, 1] for u in plant.units], axis=1) \
        - plant.installed.installed_m
    return {"time": acc[0][:rows, 0] / plant.scenario.solver.time_warp(), "sensor_names": names, "travel": travel,
            "sensor_acc": np.stack([a[:rows, 1:4] for a in acc], axis=1), "strut_force": strut,
            "actuator_velocity": vel, "q": q, "qdd_second_moment": second_moment(qdd)}


def simulate_exudyn(plant: Plant, logic: StepLogic, duration: float, label: str) -> dict:
    """Integrate with Exudyn, the step logic in the pre-step hook; returns the result's arrays and meta.
    Exudyn's time t is the physical time t / warp (``solver.time_warp()``, 1 without pre-warp): the hook
    maps it before the load, the controller and the logs see it."""
    mbs, set_load = plant.mbs, plant.mbs.SetLoadParameter
    warp = plant.scenario.solver.time_warp()
    read = channel_reader(plant, logic.channels) if logic.controller is not None else None
    coil_velocity = _coil_velocity_reader(plant)
    zero = [0.0, 0.0, 0.0]

    def hook(mbs_, t):
        t = t / warp
        f_hub = logic.hub_load(t)
        set_load(plant.hub_force, "loadVector", [f_hub[0], f_hub[1], f_hub[2]])
        set_load(plant.hub_torque, "loadVector", [f_hub[3], f_hub[4], f_hub[5]])
        forces = logic.control(t, read(), coil_velocity()) if read is not None else logic.control(t, None)
        if forces is None:
            return not logic.stop
        for u, f in zip(plant.units, forces):
            set_load(u.load_bob, "loadVector", [0.0, 0.0, float(f)])
            set_load(u.load_mgb, "loadVector", [0.0, 0.0, -float(f)])
        return True

    # every load starts from its t = 0 value: Exudyn computes the initial accelerations with the
    # loads as they are now, which after an earlier run on this plant would be that run's last ones
    f0 = logic.hub_load(0.0)
    set_load(plant.hub_force, "loadVector", list(f0[:3])), set_load(plant.hub_torque, "loadVector", list(f0[3:]))
    for u in plant.units:
        set_load(u.load_bob, "loadVector", zero), set_load(u.load_mgb, "loadVector", zero)
    reset_contacts(plant)
    mbs.SetPreStepUserFunction(hook)
    start = wall.perf_counter()
    try:
        with interrupt.deferred():
            mbs.SolveDynamic(_settings(plant, duration))
    except Exception as exc:   # exudyn.SolverError or a failure inside the hook
        logic.stop.append(f"Exudyn stopped: {exc}")
    finally:
        mbs.SetPreStepUserFunction(0)
    elapsed = wall.perf_counter() - start
    out = _exudyn_outputs(plant)
    if read is not None and len(out["time"]):
        logic.last_signals(float(out["time"][-1]), read())
    meta = run_meta(plant, label, duration, "exudyn", elapsed)
    meta["exudyn_build"] = "fast" if is_fast(plant.exu) else "normal"
    meta["exudyn_step_s"] = plant.scenario.solver.step_size * warp
    return {**out, "meta": meta}
