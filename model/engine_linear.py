"""The linear engine: the plant of ``model.linear.linearize`` stepped exactly, same step logic as Exudyn.

The hub load is a continuous function known at the samples and the actuator forces are what the
controller writes before each step; both are interpolated linearly between their step-end values
(first-order hold), as Exudyn's implicit trapezoidal rule takes a load at both ends of a step (a
force held at its end value over the step would lead the samples by half a step, 3 deg or 5 % of
the command's response at 17 Hz; with it, the model-based estimator's coarse study figures differed
from Exudyn's by up to 5 points, with the interpolated force by less than 1). Both are exact
discretisations (model/state_space.py).
Superposition: the hub load's response on the controller's channels is computed for the whole
run at once, so the loop steps only the actuator-driven part (one complex multiply per mode);
after the loop every output (accelerations, struts, stroke velocity, q, q̈) comes in bulk from
both inputs.
Blocks: where the controller can give the commands of the next steps without their signals (its
``commands_ahead``: the hub-load estimator between two updates, any controller before its switch-on),
those steps are taken at once in closed form (model/engine_block.py: the channels from tabulated
kernels, the state at the block's end), the signals handed over afterwards (``read_ahead``, with
those read at the block's end: the estimator updates on them). The amplifier's limits are checked
on the whole block, and a block in which one acts is stepped one by one. The same run as single
steps to round-off (tests/control/test_block_steps.py); the trajectory inside the blocks is rebuilt
from the force history after the run.
Stretches: a controller that can take many blocks in a row itself (its ``stretches``: the hub-load
estimator, control/laws/estimator/stretch.py) gets the blocks' tables and the state (engine_block.BlockPlant)
and takes them in one compiled call, up to where a limit would act, with the readings' noise and the
sensor and coil faults as the single steps apply them; the step logic logs them alike.

What the linear engine leaves out: large motion (rotations where the small-angle model stops
being true, see ``ROTATION_LIMIT``) and the arm stops (a run whose travel passes the stop clearance,
:mod:`travel`); a run that gets there carries a warning in ``meta["warnings"]``. The amplifier's
supply and current limits are in the step logic both engines share, so its saturation is exact here too.
"""
from __future__ import annotations

import hashlib
import time as wall
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .blas import one_thread
from .jit import kernel
from .linear import LinearPlant
from .state_space import ModalSystem, Outputs, diagonal_recursion
from .engine_block import MAX_BLOCK, BlockPlant, BlockSignals
from .step_logic import StepLogic, second_moment

ROTATION_LIMIT = 0.01   # rad: the neglected terms of a rotation are O(θ) relative, 1 % here
HUB_HOLD, ACTUATOR_HOLD = "foh", "foh"


def channel_rows(lp: LinearPlant, channels) -> dict:
    """Cq, Cv, Ca (E, n) of the controller channels, with the Exudyn reader's conventions."""
    from .channels import UNIT_NAMES, parse_channel
    E = len(channels)
    cq, cv, ca = np.zeros((E, lp.n)), np.zeros((E, lp.n)), np.zeros((E, lp.n))
    for i, ch in enumerate(channels):
        kind, name, axis = parse_channel(ch, lp.sensor_names)
        if kind == "strut":            # tension +: k_b elongation + c_b elongation rate
            row = lp.C_strut[UNIT_NAMES.index(name)]
            cq[i], cv[i] = lp.strut_stiffness * row, lp.strut_damping * row
        else:
            ca[i] = lp.C_acc[3 * lp.sensor_names.index(name) + axis]
    return {"Cq": cq, "Cv": cv, "Ca": ca}


class LinearEngine:
    """A linearised plant ready to step with the shared :class:`StepLogic` (see the module docstring)."""

    def __init__(self, lp: LinearPlant, step_size: float, rotation_index: np.ndarray | None = None):
        self.lp, self.h = lp, step_size
        self.sys = ModalSystem.of(lp, step_size)
        self.hub = self.sys.inputs(lp.B_hub, HUB_HOLD)
        self.act = self.sys.inputs(lp.B_act, ACTUATOR_HOLD)
        self.rotation_index = rotation_index
        self.block_steps = True      # step the stretches a controller commands in advance as blocks (engine_block)
        self._hub_cache = None
        self._B = B = np.hstack([lp.B_hub, lp.B_act])
        ks, cs = lp.strut_stiffness, lp.strut_damping
        self.out, self.out_rows = Outputs.stacked(
            {"strut_force": self.sys.outputs(Cq=ks * lp.C_strut, Cv=cs * lp.C_strut),
             "actuator_velocity": self.sys.outputs(Cv=lp.C_act),
             "stroke": self.sys.outputs(Cq=lp.C_act),
             "q": self.sys.outputs(Cq=np.eye(lp.n)),
             "qdd": self.sys.outputs(Ca=np.eye(lp.n), B=B)}, B.shape[1])

    @classmethod
    def for_plant(cls, plant, lp: LinearPlant | None = None) -> "LinearEngine":
        """The engine of an Exudyn plant, linearised by ``model.linear.linearize`` unless ``lp`` is given
        (a :class:`~davi.model.linear_model.LinearModel` makes its own: ``LinearModel.engine``)."""
        from .linear import linearize
        return cls(lp if lp is not None else linearize(plant), plant.scenario.solver.step_size,
                   cls.rotations(plant))

    @staticmethod
    def rotations(plant) -> np.ndarray:
        """Indices in q of the rotation coordinates of every rigid body and of the fuselage frame."""
        nodes = [plant.fuselage.node_rigid, plant.gearbox_node, *([plant.hub_node] if plant.hub_node != plant.gearbox_node else []),
                 *(u.node for u in plant.units), *(u.strut_node for u in plant.units if u.strut_node is not None),
                 *(e[1] for e in plant.engines.values())]
        return np.array([plant.mbs.GetNodeODE2Index(nd) + i for nd in nodes for i in (3, 4, 5)])

    @staticmethod
    def hub_key(hub: np.ndarray) -> str:
        """The key of a hub-load history (T, 6) in :attr:`hub_memo`."""
        return hashlib.sha256(hub.tobytes()).hexdigest()

    @property
    def hub_memo(self):
        """(:meth:`hub_key` of a hub load, its modal trajectory z, its rigid-body one x_r) that the next
        run with that load reuses, or None; a study may set it from its cache (control/study_warmup.py)."""
        return self._hub_cache

    @hub_memo.setter
    def hub_memo(self, memo) -> None:
        self._hub_cache = memo

    def hub_response(self, hub: np.ndarray):
        """The modal trajectory under the hub load alone; kept for the next run with the same load
        (a study's runs share it)."""
        key = self.hub_key(hub)
        if self._hub_cache is None or self._hub_cache[0] != key:
            self._hub_cache = (key, *self.sys.trajectory([(self.hub, hub)]))
        return self._hub_cache[1], self._hub_cache[2]

    def _loop(self, logic: StepLogic, t: np.ndarray, hub: np.ndarray, z_hub, r_hub, start: "Start | None" = None):
        """Step the actuator-driven part with the controller: (forces U (T, 4), last step index reached).
        The loop keeps the modal states only where it needs them (not inside the blocks): the run's
        trajectory is made from the forces after it (:meth:`run`)."""
        n_steps = len(t) - 1
        final = start is None or start.final
        U = np.zeros((len(t), self.lp.B_act.shape[1]))
        if start is not None:
            U[0] = start.u0
        if logic.controller is None:
            return U, n_steps
        n_hub, n_ch = self.lp.B_hub.shape[1], len(logic.channels)
        ch = channel_rows(self.lp, logic.channels)        # the channels, then the coils' velocities (amplifier)
        ch = {"Cq": np.vstack([ch["Cq"], 0.0 * self.lp.C_act]), "Cv": np.vstack([ch["Cv"], self.lp.C_act]),
              "Ca": np.vstack([ch["Ca"], 0.0 * self.lp.C_act])}
        rows = self.sys.outputs(**ch, B=self._B)
        e_hub = self.sys.evaluate(rows, z_hub, r_hub, np.hstack([hub, U]))     # the hub load's part (U = 0)
        yr, yu = rows.Yr, rows.Yu[:, n_hub:]
        ez, phi_r, gr1 = self.sys.Ez, self.sys.Phi_r, self.act.Gr1
        # the loop's state row V[k] = [z_k as interleaved (re, im) floats, u_k]: one real product
        # gives the channels; z_k stays complex for the modal update
        m2 = 2 * self.sys.m
        yc = np.hstack([self.sys.interleaved(rows.Yz), yu])
        gz1, gz0 = (np.ascontiguousarray(g, dtype=complex) for g in (self.act.Gz1, self.act.Gz0))
        ez = np.ascontiguousarray(ez, dtype=complex)
        # actuator forces are internal (equal and opposite at the bob): they move no rigid-body mode
        rigid = np.abs(gr1).max(initial=0.0) > 1e-6 * np.abs(gz1).max(initial=1e-300)
        V = np.zeros((len(t), m2 + U.shape[1]))
        V[:, m2:] = U
        Z, U = V[:, :m2].view(complex), V[:, m2:]
        X = np.zeros((len(t), 2 * self.sys.r))
        logic.schedule(t)
        control, dot = logic.control_at, np.dot
        # each step's rows as views made once (indexing an array costs more than the small products)
        v_rows, z_rows, u_rows, hub_rows = list(V), list(Z), list(U), list(e_hub)
        blocks = BlockSignals(ez, rows.Yz, yu, self.act.Gz1, self.act.Gz0, MAX_BLOCK,
                              (phi_r, gr1, self.act.Gr0, yr) if rigid else None) if self.block_steps else None
        # a controller's own compiled loop over several blocks (model.engine_block.BlockPlant), where it has one
        plant = BlockPlant(blocks, e_hub, n_ch, logic.amplifier, logic.fault_tables) if blocks is not None else None
        stretches = logic.controller.stretches(plant) if plant is not None else None

        def signals_at(k):                       # the channels of the state at t_k
            signals = hub_rows[k] + dot(yc, v_rows[k])
            return signals + yr @ X[k] if rigid else signals

        def step(k, f):                          # z_k+1 from z_k, u_k and the step's force f (first-order hold)
            modal_step(ez, gz1, gz0, z_rows[k], u_rows[k], f, z_rows[k + 1])
            u_rows[k + 1][:] = f
            if rigid:
                X[k + 1] = phi_r @ X[k] + gr1 @ f + self.act.Gr0 @ U[k]

        def block(k, commands):                  # P steps at once: the steps taken, and whether to go on
            P = len(commands)
            F = logic.block_forces(commands)
            S, z_end, x_end = blocks.signals(Z[k], X[k] if rigid else None, U[k], F)
            S += e_hub[k:k + P + 1]              # the channels before each step, and after the last
            S[:, :n_ch] = logic.measured(k, S[:, :n_ch])
            taken = logic.take_block(F, S[:P, :n_ch], S[:P, n_ch:])
            if taken < 0:                        # the amplifier's limits act: the same steps one by one
                for j in range(P):
                    S[j] = signals_at(k + j)
                    S[j, :n_ch] = logic.measured(k + j, S[j, :n_ch])
                    f = logic.take_planned(j, S[j, :n_ch], S[j, n_ch:])
                    if f is None:
                        logic.end_block(S[:j, :n_ch], j)
                        return j, False
                    step(k + j, f)
                S[P] = signals_at(k + P)
                S[P, :n_ch] = logic.measured(k + P, S[P, :n_ch])
                taken = P
            else:
                U[k + 1:k + taken + 1] = F[:taken]
                if taken == P:
                    Z[k + P] = z_end
                    if rigid:
                        X[k + P] = x_end
            ahead = taken == P and (final or k + P < n_steps)    # the next step's signals: this plant's
            return taken, logic.end_block(S[:P + 1 if ahead else taken, :n_ch], taken) and taken == P

        k = 0
        while k < n_steps:
            if stretches is not None:
                plant.at(Z[k], X[k] if rigid else None, U[k])
                out = logic.stretch(stretches, k + 1, n_steps - k)
                if out is not None:
                    n = out.steps
                    U[k + 1:k + n + 1] = out.forces
                    Z[k + n] = out.z
                    if rigid:
                        X[k + n] = out.x
                    k += n
                    if out.failure is not None:
                        break
                    continue
            commands = logic.plan(k + 1, min(MAX_BLOCK, n_steps - k)) if blocks is not None else None
            if commands is not None:             # steps whose commands do not depend on their signals
                taken, go_on = block(k, commands)
                k += taken
                if not go_on:
                    break
                continue
            if logic.stop:
                break
            signals = signals_at(k)
            f = control(k + 1, signals[:n_ch], signals[n_ch:])
            if f is None:
                break
            step(k, f)
            k += 1
        if k < n_steps:
            return U[:k + 1], k
        if final:
            signals = e_hub[n_steps] + yc @ V[n_steps] + (yr @ X[n_steps] if rigid else 0.0)
            logic.last_signals(float(t[n_steps]), signals[:n_ch])
        return U, n_steps

    def run(self, logic: StepLogic, duration: float, start: "Start | None" = None) -> dict:
        """The run of ``duration`` [s] (from ``start``, a :class:`Start`, to ``duration``; from rest at 0
        without one): the result's arrays, ``meta`` (hold, warnings) and ``wall_time_s``."""
        wall0 = wall.perf_counter()
        first = 0 if start is None else start.first
        n_steps = int(round(duration / self.h)) - first
        t = (first + np.arange(n_steps + 1)) * self.h
        hub = logic.hub_load(t).reshape(-1, 6)
        if start is not None and start.loads is not None:
            hub = np.hstack([hub, start.loads(t)])
        z_hub, r_hub = self.hub_response(hub)
        if start is not None:                  # the free response from the state at the start (superposition)
            z_free, r_free = self.free_response(start.z0, start.x0, len(t))
            z_hub, r_hub = z_hub + z_free, r_hub + r_free
        with one_thread():                     # thousands of small products: a second BLAS thread only waits
            U, reached = self._loop(logic, t, hub, z_hub, r_hub, start)
        t, hub = t[:reached + 1], hub[:reached + 1]
        if U.any():      # the trajectory under both loads (in one recursion, from the forces), else the hub load's
            z, x_r = self.sys.trajectory([(self.hub, hub), (self.act, U)])
            if start is not None:
                z, x_r = z + z_free[:reached + 1], x_r + r_free[:reached + 1]
        else:
            z, x_r = z_hub[:reached + 1], r_hub[:reached + 1]
        u = np.hstack([hub, U])
        y = self.sys.evaluate(self.out, z, x_r, u)            # every output in one pass over the trajectory
        out = {k: y[:, rows] for k, rows in self.out_rows.items()}
        qdd = out.pop("qdd")
        out["sensor_acc"] = qdd @ self.lp.C_acc.T
        meta = {"hold": {"hub_load": HUB_HOLD, "actuator": ACTUATOR_HOLD},
                "modal_coupling_dropped": self.sys.coupling, "warnings": []}
        if self.rotation_index is not None and len(t):
            rot = float(np.abs(out["q"][:, self.rotation_index]).max())
            meta["max_rotation_rad"] = rot
            if rot > ROTATION_LIMIT:
                meta["warnings"].append(f"large motion: a rotation reaches {rot:.3g} rad (> {ROTATION_LIMIT} rad), "
                                        "beyond the small-angle linear model; use --engine exudyn")
        return {"time": t, "sensor_names": list(self.lp.sensor_names),
                "sensor_acc": out["sensor_acc"].reshape(len(t), -1, 3), "strut_force": out["strut_force"],
                "actuator_velocity": out["actuator_velocity"], "stroke": out["stroke"], "q": out["q"],
                "qdd_second_moment": second_moment(qdd), "meta": meta, "forces": U, "z": z, "x_r": x_r,
                "wall_time_s": wall.perf_counter() - wall0}

    def free_response(self, z0: np.ndarray, x0: np.ndarray, T: int) -> tuple[np.ndarray, np.ndarray]:
        """(Z (T, m), X_r (T, 2 r)) of the unforced system from the modal state (z0, x0) at the first row."""
        z = np.zeros((T, self.sys.m), dtype=complex)
        z[0] = z0
        diagonal_recursion(np.ascontiguousarray(self.sys.Ez, dtype=complex), z)
        x = np.zeros((T, 2 * self.sys.r))
        x[0] = x0
        return z, self.sys.rigid_trajectory(x)

    def physical_state(self, z: np.ndarray, x_r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q, q̇) (n,) of the modal state (z (m,), x_r (2 r,)) about the equilibrium."""
        r = self.sys.r
        return ((self.sys.w_top @ z).real + self.sys.phi_r @ x_r[:r],
                (self.sys.w_bot @ z).real + self.sys.phi_r @ x_r[r:])

    def modal_state(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(z (m,), x_r (2 r,)) of this plant's modes for the physical state (q, q̇): the modes are
        M-orthonormal (η = Φᵀ M q) and z = left eigenvectors of the first-order elastic block x_e."""
        s, M = self.sys, 0.5 * (self.lp.M + self.lp.M.T)
        mq, mqd = M @ q, M @ qd
        x_r = np.concatenate([s.phi_r.T @ mq, s.phi_r.T @ mqd])
        return s.left_top @ (s.phi_e.T @ mq) + s.left_bot @ (s.phi_e.T @ mqd), x_r


@dataclass(frozen=True)
class Start:
    """A run's part that starts at the time index ``first`` from the modal state (z0, x0) of its plant,
    with the actuator force ``u0`` (4,) held there; ``loads``: t (T,) -> (T, k) the values of the extra
    input columns of its plant's B_hub (beyond the six hub loads), or None; ``final``: the run's last
    part (it logs the last signals)."""
    first: int
    z0: np.ndarray
    x0: np.ndarray
    u0: np.ndarray
    loads: Callable | None = None
    final: bool = True


@kernel("void(c16[::1], c16[:, ::1], c16[:, ::1], c16[::1], f8[::1], f8[::1], c16[::1])")
def modal_step(ez, g1, g0, z, u_prev, f, z_next):
    """One step of the actuator-driven modal state: z_next = ez z + g1 f + g0 u_prev."""
    for i in range(z.shape[0]):
        acc = ez[i] * z[i]
        for c in range(f.shape[0]):
            acc += g1[i, c] * f[c] + g0[i, c] * u_prev[c]
        z_next[i] = acc
