"""What every time step does, whichever engine integrates the plant (written once, used by both).

An engine advances the plant from t - h to t. Before the step it asks :class:`StepLogic` for the
hub load at t and, with the controller's channels as read at the end of the previous step
(time t - h), for the actuator forces of the step; both are held at their end-of-step values.
The logic checks the signals and the controller's output, logs them with the time at which they
hold (signals: t - h, when they were read; forces: t), stops on divergence and shows progress.
:func:`assemble_result` turns an engine's outputs and these logs into a :class:`SimulationResult`
and :func:`finish` applies the checks after the run, the same for both engines.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Callable, Protocol, Sequence

import numpy as np

from . import interrupt
from .actuator import coil_signals
from .progress import Progress  # noqa: F401 (the run's progress bar, re-exported)
from .results import SimulationResult

ACC_LIMIT = 1.0e4      # m/s², an accelerometer beyond this means the run diverged


class Controller(Protocol):
    """Everything an engine may call on a controller. :class:`ControllerBase` gives each method but
    :meth:`update` a documented default, so a law implements only what it offers.

    Per step (both engines): :meth:`update`. After the run: :meth:`state_history`. Blocks of steps
    (the linear engine, model/engine_block.py): :meth:`plannable`, then :meth:`commands_ahead` for
    the next steps' commands without their signals, then :meth:`read_ahead` with those signals.
    Stretches (the linear engine): :meth:`stretches`, the controller's own loop over many blocks
    ("advance N samples ahead")."""
    channels: Sequence[str]   # "point:axis" accelerometer channels (axis x|y|z, default z) or "strut_FR".. force

    def update(self, t: float, phase: float, frequency_hz: float, signals: np.ndarray) -> np.ndarray:
        """signals: (E,) channel values at the previous step -> (4,) actuator forces [N] for FR FL RR RL."""

    def state_history(self) -> tuple[np.ndarray, np.ndarray]:
        """(times (K,), states (K, m)) to keep in the result, e.g. adaptive weights."""

    def plannable(self) -> bool:
        """Whether :meth:`commands_ahead` may give two or more steps now (asked before each block)."""

    def commands_ahead(self, t, phase, frequency_hz) -> np.ndarray | None:
        """(P, 4) the commands of the next P <= len(t) steps ending at the times ``t`` (true rotor
        ``phase`` and bΩ at each), when they do not depend on those steps' signals; None: step one
        by one with :meth:`update`."""

    def read_ahead(self, signals: np.ndarray) -> None:
        """The signals (P', E) read by the first P' steps of the last :meth:`commands_ahead`, and by
        the step after them when P + 1 rows are given (the controller may update on them)."""

    def stretches(self, plant) -> Callable | None:
        """A runner ``(first, limit, grid) -> Stretch | None`` that advances many samples at once on the
        linear engine's ``plant`` (model.engine_block.BlockPlant: the blocks' tables and the state),
        or None (no such loop for this configuration)."""

    def report(self) -> dict:
        """After the run: what the result's metadata keeps of the controller's own decisions (e.g. a
        supervisor's interventions, ``{"supervisor": [...]}``); merged into ``meta``."""


class ControllerBase:
    """The defaults of :class:`Controller` (no history, blocks or stretches): a controller derived from it
    sets ``channels``, implements :meth:`update` and overrides a block method only if it plans ahead."""
    channels: Sequence[str] = ()

    def update(self, t: float, phase: float, frequency_hz: float, signals: np.ndarray) -> np.ndarray:
        raise NotImplementedError(f"{type(self).__name__}.update")

    def state_history(self) -> tuple[np.ndarray, np.ndarray]:
        """No recorded state: empty (0,) times and (0, 0) states, as a result without a controller."""
        return np.zeros(0), np.zeros((0, 0))

    def plannable(self) -> bool:               # every step goes through update()
        return False

    def commands_ahead(self, t, phase, frequency_hz) -> np.ndarray | None:
        return None

    def read_ahead(self, signals: np.ndarray) -> None:
        """Never called without :meth:`commands_ahead`; a controller that plans overrides it."""
        raise NotImplementedError(f"{type(self).__name__} gives no commands ahead")

    def stretches(self, plant) -> Callable | None:    # no loop of its own
        return None

    def report(self) -> dict:                  # nothing of its own to report
        return {}


class SimulationError(RuntimeError):
    """The run stopped early; ``partial`` holds everything computed up to ``t_reached``."""

    def __init__(self, message: str, t_reached: float, partial: SimulationResult | None):
        super().__init__(message)
        self.t_reached = t_reached
        self.partial = partial


class StepLogic:
    """Hub load, controller call and checks, logs and progress of one run (see the module docstring)."""

    def __init__(self, load, controller: Controller | None, n_actuators: int, step_size: float,
                 progress: Progress, amplifier=None, measurement=None, coil_faults=None):
        self.load, self.controller, self.h = load, controller, step_size
        self.amplifier = amplifier            # actuator.CurrentAmplifier: commanded -> delivered forces (None: exact)
        self.measurement = measurement        # faults.Measurement: noise and sensor faults of the readings (None: exact)
        self.coil_faults = coil_faults        # faults.CoilFaults: coils that deliver no force (None: none)
        self.commands: list[np.ndarray] = []  # the controller's commanded forces (``forces`` are delivered)
        self.voltages: list[np.ndarray] = []  # the amplifier's coil voltage over each step
        self.channels = list(controller.channels) if controller is not None else []
        self.n_act, self.bar = n_actuators, progress
        self.force_t: list[float] = []        # time of each commanded force (end of its step)
        self.forces: list[np.ndarray] = []
        self.signal_t: list[float] = []       # time at which each error-signal vector was read
        self.signals: list[np.ndarray] = []
        self.stop: list[str] = []             # why the run stopped (first entry), empty while it runs

    def hub_load(self, t):
        """(6,) hub force and moment at t [s]; (T, 6) for an array of T times."""
        return self.load.hub_load(t)

    def control(self, t: float, signals: np.ndarray, velocity: np.ndarray | None = None) -> np.ndarray | None:
        """Delivered forces (4,) for the step ending at t from ``signals`` read at t - h (and the coils'
        relative ``velocity`` (4,) read with them, for the amplifier); None: no forces (passive),
        or stop the run when :attr:`stop` says why (SIGINT/SIGTERM included)."""
        return self._control(t, self.load.phase_rad(t), self.load.frequency_hz(t), signals, velocity)

    def schedule(self, t: np.ndarray) -> None:
        """Tabulate the rotor phase and bΩ on a time grid known in advance (the linear engine's), for
        :meth:`control_at`; the same numbers as :meth:`control` evaluates step by step."""
        self._grid = (np.asarray(t, dtype=float).tolist(), np.asarray(self.load.phase_rad(t), dtype=float).tolist(),
                      np.asarray(self.load.frequency_hz(t), dtype=float).tolist())
        self._index0 = self.index(t[0])

    def index(self, t: float) -> int:
        """The time index of t (t / h): the noise's and the faults' clock, whatever the engine's path."""
        return int(round(t / self.h))

    def fault_tables(self, k: int, count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """What the measurement and the coil faults do to the ``count`` grid rows k, k + 1, .. of
        :meth:`schedule`'s grid, for a compiled loop that applies them itself (:meth:`stretch`): the noise
        added to each reading (count, E), per channel the row from which it reads 0 (E,) and per coil
        the row from which it delivers no force (n,) (``count``: never), as :meth:`measured` and
        :meth:`block_forces` apply them."""
        first = self._index0 + k
        if self.measurement is not None:
            noise, dead = self.measurement.table(first, count)
        else:
            noise, dead = np.zeros((count, len(self.channels))), np.full(len(self.channels), count, dtype=np.int64)
        coils = self.coil_faults.table(first, count) if self.coil_faults is not None else \
            np.full(self.n_act, count, dtype=np.int64)
        return noise, dead, coils

    def measured(self, k: int, signals: np.ndarray) -> np.ndarray:
        """The readings of the true ``signals`` (P, E) of the grid times k, k + 1, .. (or (E,) of k)."""
        if self.measurement is None:
            return signals
        return self.measurement.read(self._index0 + k, signals)

    def control_at(self, k: int, signals: np.ndarray, velocity: np.ndarray | None = None) -> np.ndarray | None:
        """:meth:`control` for the step ending at the k-th time of :meth:`schedule`'s grid."""
        t, phase, freq = self._grid
        return self._control(t[k], phase[k], freq[k], signals, velocity)

    def _control(self, t: float, phase: float, frequency_hz: float, signals: np.ndarray,
                 velocity: np.ndarray | None = None) -> np.ndarray | None:
        if interrupt.requested() is not None:         # stop before this step
            self.stop.append(f"interrupted at t = {t - self.h:.4f} s")
            return None
        self.bar.update(t)
        if self.controller is None:
            return None
        if self.measurement is not None:
            signals = self.measurement.read(self.index(t) - 1, signals)
        if not self._read(t - self.h, signals):
            return None
        try:
            forces = self.controller.update(t, phase, frequency_hz, signals)
            if type(forces) is not np.ndarray or forces.dtype != np.float64:
                forces = np.asarray(forces, dtype=float)
            if forces.shape != (self.n_act,) or not math.isfinite(forces @ forces):
                raise ValueError(f"update() must return {self.n_act} finite actuator forces [N], got {forces!r}")
        except Exception as exc:          # the controller's own message says why
            self.stop.append(f"controller stopped at t = {t:.4f} s: {exc}")
            return None
        return self._deliver(t, forces, velocity)

    def _read(self, t_read: float, signals: np.ndarray) -> bool:
        """Log the signals read at ``t_read``; False (and :attr:`stop` says why) when they are out of bounds."""
        self.signal_t.append(t_read)
        self.signals.append(signals)
        if not signals @ signals <= ACC_LIMIT * ACC_LIMIT:      # cheap test first; NaN fails it too
            peak = np.abs(signals).max(initial=0.0)
            if not peak <= ACC_LIMIT:
                self._out_of_bounds(t_read, peak)
                return False
        return True

    def _out_of_bounds(self, t_read: float, peak: float) -> None:
        self.stop.append(f"error signals out of bounds ({peak:.3g}) at t = {t_read:.4f} s")

    def _deliver(self, t: float, forces: np.ndarray, velocity: np.ndarray | None) -> np.ndarray:
        """The commanded ``forces`` through the amplifier, logged: the delivered forces of the step ending at t."""
        if self.amplifier is not None:
            self.commands.append(forces)
            forces = self.amplifier.step(forces, velocity)
            self.voltages.append(self.amplifier.voltage)
        if self.coil_faults is not None:
            forces = self.coil_faults.apply(self.index(t), forces)
        self.force_t.append(t)
        self.forces.append(forces)
        return forces

    # ------------------------------------------------------------------ blocks (the linear engine)
    def plan(self, k: int, limit: int) -> np.ndarray | None:
        """The commanded forces (P, n) of the P steps ending at the grid times k .. k + P - 1 (2 <= P <= limit)
        when the controller can give them without those steps' signals (:meth:`Controller.commands_ahead`: e.g. the
        hub-load estimator between two updates); None: step one by one (:meth:`control_at`), or stop
        when :attr:`stop` says why. The signals follow with :meth:`take_block` or :meth:`take_planned`
        and :meth:`end_block`, in this order."""
        if limit < 2 or not self.controller.plannable() or interrupt.requested() is not None:
            return None
        t, phase, freq = (g[k:k + limit] for g in self._grid)
        self.bar.update(t[0])
        try:
            commands = self.controller.commands_ahead(t, phase, freq)
            if commands is None or len(commands) < 1:
                return None
            commands = np.asarray(commands, dtype=float)
            if commands.ndim != 2 or commands.shape[1] != self.n_act or not np.isfinite(commands).all():
                raise ValueError(f"commands_ahead() must return (P, {self.n_act}) finite forces [N], got {commands!r}")
        except Exception as exc:
            self.stop.append(f"controller stopped at t = {t[0]:.4f} s: {exc}")
            return None
        self._block = (k, commands)
        return commands

    def block_forces(self, commands: np.ndarray) -> np.ndarray:
        """(P, n) delivered forces of a planned block if the amplifier's limits do not act in it."""
        forces = commands
        if self.amplifier is not None:
            self._currents = self.amplifier.unlimited(commands)
            forces = self.amplifier.p.force_constant * self._currents
        if self.coil_faults is not None:
            forces = self.coil_faults.apply(self._index0 + self._block[0], forces)
        return forces

    def take_block(self, forces: np.ndarray, signals: np.ndarray, velocity: np.ndarray) -> int:
        """The planned block of :meth:`plan` with the ``forces`` of :meth:`block_forces`, its ``signals``
        (P, E) and coil ``velocity`` (P, n) read one step before each of its steps: the number of steps
        taken (P; fewer when a signal was out of bounds: :attr:`stop` says where), or -1 (nothing taken)
        when the amplifier's limits would act: then take the steps one by one with :meth:`take_planned`."""
        k, commands = self._block
        times = self._grid[0]
        if np.abs(signals).max(initial=0.0) <= ACC_LIMIT:        # NaN fails it too
            n_ok = len(signals)
        else:
            n_ok = int(np.argmax(~(np.abs(signals) <= ACC_LIMIT).all(axis=1)))
        voltage = None
        if self.amplifier is not None and n_ok:
            voltage = self.amplifier.commit(self._currents[:n_ok], velocity[:n_ok])
            if voltage is None:
                return -1
        n_read = min(n_ok + 1, len(signals))       # a signal out of bounds is logged, as by a single step
        self._log_steps(k, signals[:n_read], commands[:n_ok], voltage, forces[:n_ok])
        if n_ok < len(signals):
            self._out_of_bounds(times[k + n_ok] - self.h, np.abs(signals[n_ok]).max(initial=0.0))
        return n_ok

    def _log_steps(self, k: int, signals: np.ndarray, commands: np.ndarray, voltage: np.ndarray | None,
                   forces: np.ndarray) -> None:
        """The logs of the steps ending at the grid times k, k + 1, ..: the signals read one step before
        each, and (when ``voltage`` is given: the amplifier's) commands, voltages, delivered forces; the
        logs take the rows as one array."""
        times, h = self._grid[0], self.h
        self.signal_t.extend([t - h for t in times[k:k + len(signals)]])
        self.signals.append(signals)
        if voltage is not None:
            self.commands.append(commands)
            self.voltages.append(voltage)
        self.force_t.extend(times[k:k + len(forces)])
        self.forces.append(forces)

    def stretch(self, runner, k: int, limit: int):
        """The steps ending at the grid times k, k + 1, .. (at most ``limit``) that the controller's
        ``runner`` takes on its own (its compiled loop over several blocks, model.engine_block.BlockPlant):
        the :class:`~davi.model.engine_block.Stretch` taken, logged and the amplifier advanced, or None
        (none taken: :meth:`plan` goes on). The runner reads the channels and delivers the forces as the
        single steps do, with the noise and faults of :meth:`fault_tables`. After a Stretch whose
        ``failure`` says why, :attr:`stop` does."""
        if interrupt.requested() is not None:
            return None
        self.bar.update(self._grid[0][k])
        out = runner(k, limit, self._grid)
        if out is None:
            return None
        n = out.steps
        self._log_steps(k, out.signals[:n], out.commands, out.voltages, out.forces)
        if self.amplifier is not None:
            self.amplifier.advance(out.current, out.voltages[-1], n)
        if out.failure is not None:                # as end_block says it: on the signals read after the last step
            self._read_failed(k + n, out.signals[n], out.failure)
        return out

    def take_planned(self, j: int, signals: np.ndarray, velocity: np.ndarray | None) -> np.ndarray | None:
        """Step j of the planned block taken alone (the amplifier's limits act in the block): as
        :meth:`control_at` with the planned command and the ``signals`` as read (:meth:`measured`);
        None: stop (:attr:`stop` says why)."""
        k, commands = self._block
        t = self._grid[0][k + j]
        if not self._read(t - self.h, signals):
            return None
        return self._deliver(t, commands[j], velocity)

    def end_block(self, signals: np.ndarray, taken: int) -> bool:
        """The signals (P', E) read for the block's first P' = ``taken`` steps, and in a row more those
        read at its end for the step after it (when the block was taken whole), to the controller
        (``read_ahead``): it may make that step's output with them. False: stop (:attr:`stop` says why)."""
        k, commands = self._block
        if len(signals) > taken and not np.abs(signals[taken]).max(initial=0.0) <= ACC_LIMIT:
            signals = signals[:taken]
        if not len(signals):
            return True
        try:
            self.controller.read_ahead(signals)
        except Exception as exc:          # as a single step would say it, at the step that read the last signals
            self._read_failed(k + len(signals) - 1, signals[-1] if len(signals) > len(commands) else None, exc)
            return False
        return True

    def _read_failed(self, k: int, signals: np.ndarray | None, exc: Exception) -> None:
        """The controller failed on the signals read for the step ending at the grid time k (``signals``:
        those read there for a step not yet logged, else None): logged, and :attr:`stop` says why."""
        t = self._grid[0][k]
        if signals is not None:
            self.signal_t.append(t - self.h)
            self.signals.append(signals)
        self.stop.append(f"controller stopped at t = {t:.4f} s: {exc}")

    def last_signals(self, t: float, signals: np.ndarray) -> None:
        """The channels at the end of the run (read by no controller step), so the log covers every time."""
        if self.controller is not None and not self.stop:
            self.signal_t.append(t)
            self.signals.append(signals if self.measurement is None else self.measurement.read(self.index(t), signals))

    def force_history(self, t: np.ndarray) -> np.ndarray:
        """(T, 4) delivered forces on the result's time grid (0 before the first)."""
        return self.history(t, self.forces)

    def history(self, t: np.ndarray, values: list) -> np.ndarray:
        """(T, 4) per-step actuator values (logged at each step's end, like the forces) on the grid ``t``."""
        if not values:
            return np.zeros((len(t), self.n_act))
        ft, f = np.asarray(self.force_t), np.vstack(values)     # single steps' rows and blocks' arrays
        return np.stack([np.interp(t, ft, f[:, i], left=0.0) for i in range(self.n_act)], axis=1)

    def signal_history(self, t: np.ndarray) -> np.ndarray:
        """(T, E) error signals on the result's time grid, each at the time it was read."""
        if not self.signals or not self.channels:
            return np.zeros((len(t), len(self.channels)))
        st, e = np.asarray(self.signal_t), np.vstack(self.signals)
        return np.stack([np.interp(t, st, e[:, i]) for i in range(e.shape[1])], axis=1)


def assemble_result(logic: StepLogic, actuator, time: np.ndarray, sensor_names, sensor_acc, strut_force,
                    actuator_velocity, q, qdd_second_moment, actuator_names, meta: dict) -> SimulationResult:
    """One :class:`SimulationResult` from an engine's outputs on ``time`` and the step logic's logs."""
    force = logic.force_history(time)
    coil = coil_signals(actuator, time, force, actuator_velocity)
    if logic.voltages:             # the amplifier's own voltage (finite differences of a clipped current overshoot)
        coil = dataclasses.replace(coil, voltage=logic.history(time, logic.voltages))
        coil = dataclasses.replace(coil, power=coil.voltage * coil.current)
    load = logic.load
    return SimulationResult(
        time=time, sensor_names=list(sensor_names), sensor_acc=sensor_acc, actuator_names=list(actuator_names),
        actuator_force=force, actuator_velocity=actuator_velocity, strut_force=strut_force, current=coil.current,
        voltage=coil.voltage, power=coil.power, hub_load=np.asarray(logic.hub_load(time)).reshape(-1, 6),
        frequency_hz=np.asarray(load.frequency_hz(time), dtype=float) + np.zeros(len(time)),
        phase=np.asarray(load.phase_rad(time), dtype=float) + np.zeros(len(time)), error_sensor_names=list(logic.channels),
        error_signals=logic.signal_history(time), q=np.asarray(q, dtype=np.float32),
        qdd_second_moment=qdd_second_moment, meta=meta)


def second_moment(qdd: np.ndarray) -> np.ndarray:
    """(n, n) mean of q̈ q̈ᵀ over the finite rows of ``qdd`` (T, n)."""
    finite = np.all(np.isfinite(qdd), axis=1)
    ok = qdd if finite.all() else qdd[finite]
    return ok.T @ ok / max(len(ok), 1)


def _first_bad_time(res: SimulationResult) -> float | None:
    flat = res.sensor_acc.reshape(len(res.time), -1)
    bad = ~np.all(np.isfinite(flat), axis=1)
    bad |= np.abs(np.nan_to_num(flat, nan=np.inf)).max(axis=1, initial=0.0) > ACC_LIMIT
    return float(res.time[np.argmax(bad)]) if bad.any() else None


def finish(res: SimulationResult, logic: StepLogic, label: str, duration: float) -> SimulationResult:
    """Controller history into the result, divergence check, status; raises :class:`SimulationError`
    (with the partial result) when the run stopped early or diverged."""
    controller, stop = logic.controller, logic.stop
    if controller is not None:
        res.controller_time, res.controller_state = controller.state_history()
        res.meta.update(controller.report())
    t_bad = _first_bad_time(res)
    if t_bad is not None and not stop:
        stop.append(f"the state became non-finite or unbounded at t = {t_bad:.4f} s")
    res.meta.setdefault("status", "completed")
    if stop:
        res.meta["status"] = stop[0] if stop[0].startswith("interrupted") else "stopped: " + stop[0]
        t_end = float(res.time[-1]) if len(res.time) else 0.0
        raise SimulationError(f"{label}: {stop[0]} (simulated time reached {t_end:.4f} s of {duration} s)",
                              t_end, res)
    return res
