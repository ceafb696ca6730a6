"""Closed-loop time stepping: Exudyn generalized-alpha with a pre-step hook.

The hook is the one place where plant and controller meet. Exudyn calls it with t = end of
the coming step while the sensors still hold the previous step: it reads the controller's
channels, asks the controller for the actuator forces, and writes them and the hub load
(both held at their end-of-step values, consistent with the implicit integrator).
"""
from __future__ import annotations

import sys
import time as wall
from typing import Protocol, Sequence

import numpy as np

from .actuator import coil_signals
from .build import Plant
from .channels import parse_channel
from . import interrupt
from .exu import is_fast
from .loads import RotorLoad
from .provenance import record_provenance
from .results import SimulationResult

ACC_LIMIT = 1.0e4      # m/s², an accelerometer beyond this means the run diverged


class Controller(Protocol):
    """What the plant needs from a controller."""
    channels: Sequence[str]   # "point:axis" accelerometer channels (axis x|y|z, default z) or "strut_FR".. force

    def update(self, t: float, phase: float, frequency_hz: float, signals: np.ndarray) -> np.ndarray:
        """signals: (E,) channel values at the previous step -> (4,) actuator forces [N] for FR FL RR RL."""

    def state_history(self) -> tuple[np.ndarray, np.ndarray]:
        """Optional: (times (K,), states (K, m)) to keep in the result, e.g. adaptive weights."""


class SimulationError(RuntimeError):
    """The run stopped early; ``partial`` holds everything computed up to ``t_reached``."""

    def __init__(self, message: str, t_reached: float, partial: SimulationResult | None):
        super().__init__(message)
        self.t_reached = t_reached
        self.partial = partial


def channel_reader(plant: Plant, channels: Sequence[str]):
    """A function () -> (E,) reading the named channels from Exudyn's current sensor values."""
    get = plant.mbs.GetSensorValues
    units = {u.name: u for u in plant.units}
    plan = []
    for ch in channels:
        kind, name, axis = parse_channel(ch, plant.fuselage.sensors)
        if kind == "strut":
            plan.append((units[name].strut_force, axis, -1.0))      # tension + (ForceLocal z is compression +)
        else:
            plan.append((plant.fuselage.sensors[name], axis, 1.0))
    return lambda: np.array([sign * get(s)[i] for s, i, sign in plan])


class Progress:
    """Progress on stderr: a bar redrawn twice a second on a terminal, a line per 10 % otherwise."""

    def __init__(self, label: str, t_end: float, enabled: bool | str):
        self.label, self.t_end, self.enabled = label, t_end, bool(enabled) and t_end > 0
        self.start = self.last = wall.monotonic()
        self.tty = sys.stderr.isatty() and enabled != "lines"
        self.next_tenth = 1

    def update(self, t: float, force: bool = False):
        if not self.enabled:
            return
        now = wall.monotonic()
        frac = min(max(t / self.t_end, 0.0), 1.0)
        if self.tty and (now - self.last >= 0.5 or force):
            self.last = now
            sys.stderr.write(f"\r{self.label} [{'#' * int(30 * frac):<30}] t = {t:6.2f}/{self.t_end:.2f} s"
                             f"  wall {now - self.start:6.1f} s" + ("\n" if force else ""))
        elif not self.tty and (frac * 10 >= self.next_tenth or (force and frac * 10 > self.next_tenth - 1)):
            self.next_tenth = int(frac * 10) + 1
            sys.stderr.write(f"{self.label}: t = {t:.2f}/{self.t_end:.2f} s, wall {now - self.start:.1f} s\n")
        sys.stderr.flush()


def _settings(plant: Plant, duration: float):
    exu, p = plant.exu, plant.scenario.solver
    s = exu.SimulationSettings()
    s.timeIntegration.numberOfSteps = int(round(duration / p.step_size))
    s.timeIntegration.endTime = duration
    s.timeIntegration.verboseMode = 0
    s.timeIntegration.generalizedAlpha.spectralRadius = p.spectral_radius
    s.timeIntegration.newton.relativeTolerance = p.newton_tolerance
    s.timeIntegration.newton.absoluteTolerance = p.newton_absolute_tolerance
    s.timeIntegration.newton.useModifiedNewton = p.modified_newton
    s.solution.file.write = False
    s.solution.sensors.writePeriod = p.step_size * p.store_every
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


def _collect(plant: Plant, load: RotorLoad, log_t, log_f, log_e, channels, meta) -> SimulationResult:
    """Gather Exudyn's stored sensor data and the hook's logs into a :class:`SimulationResult`."""
    names = list(plant.fuselage.sensors)
    acc = [_stored(plant, plant.fuselage.sensors[k]) for k in names]
    rows = min(len(a) for a in acc)
    t = acc[0][:rows, 0]
    sensor_acc = np.stack([a[:rows, 1:4] for a in acc], axis=1)
    strut = np.stack([-_stored(plant, u.strut_force)[:rows, 3] for u in plant.units], axis=1)
    vel = np.stack([_stored(plant, u.velocity_bob)[:rows, 3] - _stored(plant, u.velocity_mgb)[:rows, 3]
                    for u in plant.units], axis=1)
    n_act = len(plant.units)
    if log_t:
        ht = np.asarray(log_t)
        force = np.stack([np.interp(t, ht, np.asarray(log_f)[:, i], left=0.0) for i in range(n_act)], axis=1)
        err = (np.stack([np.interp(t, ht, np.asarray(log_e)[:, i]) for i in range(len(channels))], axis=1)
               if channels else np.zeros((rows, 0)))
    else:
        force, err = np.zeros((rows, n_act)), np.zeros((rows, len(channels)))
    coil = coil_signals(plant.scenario.actuator, t, force, vel)
    q, qdd = _coordinates(plant, rows)
    finite = np.all(np.isfinite(qdd), axis=1)
    qdd_ok = qdd[finite]
    second = qdd_ok.T @ qdd_ok / max(len(qdd_ok), 1)
    return SimulationResult(
        time=t, sensor_names=names, sensor_acc=sensor_acc, actuator_names=[u.name for u in plant.units],
        actuator_force=force, actuator_velocity=vel, strut_force=strut, current=coil.current,
        voltage=coil.voltage, power=coil.power, hub_load=np.array([load.hub_load(x) for x in t]),
        frequency_hz=np.array([load.frequency_hz(x) for x in t]), phase=np.array([load.phase_rad(x) for x in t]),
        error_sensor_names=list(channels), error_signals=err, q=q.astype(np.float32),
        qdd_second_moment=second, meta=meta)


def _first_bad_time(res: SimulationResult) -> float | None:
    bad = ~np.all(np.isfinite(res.sensor_acc.reshape(len(res.time), -1)), axis=1)
    bad |= np.abs(np.nan_to_num(res.sensor_acc, nan=np.inf)).reshape(len(res.time), -1).max(axis=1) > ACC_LIMIT
    return float(res.time[np.argmax(bad)]) if bad.any() else None


def simulate(plant: Plant, controller: Controller | None = None, duration: float | None = None,
             label: str = "passive", progress: bool | str | None = None) -> SimulationResult:
    """Run the plant until ``duration`` [s] (default: the load case's duration; at most that: stopping
    early does not change the load case) with ``controller`` (None: passive).

    ``progress``: True (bar on a terminal), "lines" (a line per 10 %, for parallel jobs), False,
    or None (``solver.progress``).

    Raises :class:`SimulationError` (with the partial result) when Exudyn fails, the controller
    raises, or an accelerometer becomes non-finite or exceeds ``ACC_LIMIT``.
    """
    sc = plant.scenario
    load = RotorLoad(sc.rotor_load)
    duration = sc.rotor_load.duration if duration is None else duration
    if not 0.0 < duration <= sc.rotor_load.duration:
        raise ValueError(f"{label}: the run must stop within the load case: stop at {duration:g} s, "
                         f"allowed (0, {sc.rotor_load.duration:g}] s (rotor_load.duration)")
    mbs, set_load = plant.mbs, plant.mbs.SetLoadParameter
    channels = list(controller.channels) if controller is not None else []
    read = channel_reader(plant, channels) if controller is not None else None
    bar = Progress(label, duration, sc.solver.progress if progress is None else progress)
    log_t, log_f, log_e, stop = [], [], [], []
    zero, n_act = [0.0, 0.0, 0.0], len(plant.units)

    def hook(mbs_, t):
        if interrupt.requested() is not None:     # SIGINT/SIGTERM: stop before this step
            stop.append(f"interrupted at t = {t - sc.solver.step_size:.4f} s")
            return False
        f_hub = load.hub_load(t)
        set_load(plant.hub_force, "loadVector", [f_hub[0], f_hub[1], f_hub[2]])
        set_load(plant.hub_torque, "loadVector", [f_hub[3], f_hub[4], f_hub[5]])
        if read is not None:
            signals = read()
            if not np.all(np.isfinite(signals)) or np.max(np.abs(signals), initial=0.0) > ACC_LIMIT:
                stop.append(f"error signals out of bounds ({np.max(np.abs(signals)):.3g}) at t = {t - sc.solver.step_size:.4f} s")
                return False
            try:
                forces = np.asarray(controller.update(t, load.phase_rad(t), load.frequency_hz(t), signals), dtype=float)
                if forces.shape != (n_act,) or not np.all(np.isfinite(forces)):
                    raise ValueError(f"update() must return {n_act} finite actuator forces [N], got {forces!r}")
            except Exception as exc:          # the controller's own message says why
                stop.append(f"controller stopped at t = {t:.4f} s: {exc}")
                return False
            for u, f in zip(plant.units, forces):
                set_load(u.load_bob, "loadVector", [0.0, 0.0, float(f)])
                set_load(u.load_mgb, "loadVector", [0.0, 0.0, -float(f)])
            log_t.append(t), log_f.append(forces), log_e.append(signals)
        bar.update(t)
        return True

    # every load starts from its t = 0 value: Exudyn computes the initial accelerations with the
    # loads as they are now, which after an earlier run on this plant would be that run's last ones
    f0 = load.hub_load(0.0)
    set_load(plant.hub_force, "loadVector", list(f0[:3])), set_load(plant.hub_torque, "loadVector", list(f0[3:]))
    for u in plant.units:
        set_load(u.load_bob, "loadVector", zero), set_load(u.load_mgb, "loadVector", zero)
    mbs.SetPreStepUserFunction(hook)
    start = wall.perf_counter()
    try:
        with interrupt.deferred():
            mbs.SolveDynamic(_settings(plant, duration))
    except Exception as exc:   # exudyn.SolverError or a failure inside the hook
        stop.append(f"Exudyn stopped: {exc}")
    finally:
        mbs.SetPreStepUserFunction(0)
    elapsed = wall.perf_counter() - start
    meta = {"label": label, "preset": sc.preset, "mesh_hash": plant.reduced.cache_key,
            "n_coordinates": mbs.systemData.ODE2Size(),
            "n_fuselage_vertices": int(len(np.unique(plant.reduced.surface_faces))),
            "wall_time_s": elapsed, "duration_s": duration, "step_size_s": sc.solver.step_size,
            "exudyn_build": "fast" if is_fast(plant.exu) else "normal", "load_case": sc.rotor_load.case,
            "status": "completed"}
    record_provenance(meta, sc)          # code_version, parameters_hash, plant_hash
    res = _collect(plant, load, log_t, log_f, log_e, channels, meta)
    bar.update(float(res.time[-1]) if len(res.time) else 0.0, force=True)   # the time reached
    if hasattr(controller, "state_history"):
        res.controller_time, res.controller_state = controller.state_history()
    t_bad = _first_bad_time(res)
    if t_bad is not None and not stop:
        stop.append(f"the state became non-finite or unbounded at t = {t_bad:.4f} s")
    if stop:
        res.meta["status"] = stop[0] if stop[0].startswith("interrupted") else "stopped: " + stop[0]
        t_end = float(res.time[-1]) if len(res.time) else 0.0
        raise SimulationError(f"{label}: {stop[0]} (simulated time reached {t_end:.4f} s of {duration} s)",
                              t_end, res)
    return res
