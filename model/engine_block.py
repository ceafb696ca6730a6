"""A block of steps of a diagonal modal system at once: the linear engine's loop between two
controller updates (numpy only).

The actuator-driven modal state of the linear engine steps as ``z_k+1 = ez z_k + g1 f_k+1 + g0 f_k``
(the force on a first-order hold, model/state_space.py). Over P steps whose forces are known in
advance (a controller that needs no signal to command them, e.g. the hub-load estimator between
its updates), the controller's channels ``y = Re(yz z) + yu f`` after j = 0 .. P steps are::

    y_k+j = Re(yz ez^j z_k) + sum_{i=0..j} G_j,i f_k+i,
    G_j,i = K0_j-1-i (i <= j - 1) + K1_j-i (1 <= i <= j)  (+ yu at i = j = 0),
    K1_d = Re(yz ez^d g1) (+ yu at d = 0),   K0_d = Re(yz ez^d g0)

(and the same for a rigid-body block x_k+1 = phi_r x_k + gr1 f_k+1 + gr0 f_k read through yr): one
product with a kernel tabulated once per run. The state at the block's end is
``z_k+P = ez^P z_k + sum_i<P ez^(P-1-i) g0 f_k+i + sum_i>=1 ez^(P-i) g1 f_k+i``. The same numbers as P single
steps up to round-off, without P trips through the interpreter; the states inside the block are not
formed (the engine rebuilds the whole trajectory from the forces after the run). The block's
arithmetic is one compiled kernel (:func:`modal_block`, model/jit.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .jit import kernel

MAX_BLOCK = 16     # steps per block at most: the kernel is (MAX_BLOCK + 1, MAX_BLOCK + 1, E, R)


def pair_kernel(k0: np.ndarray, k1: np.ndarray) -> np.ndarray:
    """(P, P + 1, ...) G[j, i] = k0[j - i] (i <= j) + k1[j + 1 - i] (1 <= i <= j + 1) for k0, k1 (P, ...):
    the weight of the input u_i (i = 0 .. P, u_0 before the block) in the output after step j + 1 of a
    system driven by ``k0`` on the input at each step's start and ``k1`` on the one at its end."""
    P = len(k0)
    j, i = np.arange(P)[:, None], np.arange(P + 1)[None, :]
    shape = (P, P + 1) + (1,) * (k0.ndim - 1)
    first = np.where((i <= j).reshape(shape), k0[np.clip(j - i, 0, P - 1)], 0.0)
    return first + np.where(((i >= 1) & (i <= j + 1)).reshape(shape), k1[np.clip(j + 1 - i, 0, P - 1)], 0.0)


def matrix_powers(phi: np.ndarray, n: int) -> np.ndarray:
    """(n + 1, k, k) phi^0 .. phi^n."""
    out = [np.eye(len(phi))]
    for _ in range(n):
        out.append(phi @ out[-1])
    return np.array(out)


@kernel("void(f8[:, :, ::1], f8[:, :, ::1], f8[:, :, :, ::1], c16[:, ::1], c16[:, ::1], c16[:, ::1], "
        "f8[:, :, ::1], f8[:, :, ::1], f8[:, :, ::1], f8[:, :, ::1], c16[::1], f8[::1], f8[:, ::1], "
        "f8[:, ::1], c16[::1], f8[::1])")
def modal_block(yd_re, yd_im, kernel, powers, g0, g1, yr_pw, pw, q0, q1, z0, x0, forces, S, z_end, x_end):
    """The P = len(forces) - 1 steps of :meth:`BlockSignals.signals` (module docstring): into ``S``
    (P + 1, E) the channels before each step and after the last, into ``z_end``, ``x_end`` the
    states after the last. ``yd_re``, ``yd_im``: yz ez^d; ``powers``: ez^d; ``yr_pw``: yr phi_r^d,
    ``pw``: phi_r^d, ``q0``, ``q1``: phi_r^d gr0, phi_r^d gr1 (zero-size without a rigid block)."""
    P, E, m, R, r2 = forces.shape[0] - 1, S.shape[1], z0.shape[0], forces.shape[1], x0.shape[0]
    zr, zi = np.empty(m), np.empty(m)                   # contiguous parts: the products vectorise
    for k in range(m):
        zr[k], zi[k] = z0[k].real, z0[k].imag
    for j in range(P + 1):
        for e in range(E):
            acc = 0.0
            for k in range(m):
                acc += yd_re[j, e, k] * zr[k] - yd_im[j, e, k] * zi[k]
            for i in range(j + 1):
                for c in range(R):
                    acc += kernel[j, i, e, c] * forces[i, c]
            for a in range(r2):
                acc += yr_pw[j, e, a] * x0[a]
            S[j, e] = acc
    for k in range(m):
        acc = powers[P, k] * z0[k]
        for i in range(P + 1):
            f0 = 0j
            f1 = 0j
            for c in range(R):
                f0 += g0[k, c] * forces[i, c]
                f1 += g1[k, c] * forces[i, c]
            if i < P:
                acc += powers[P - 1 - i, k] * f0
            if i >= 1:
                acc += powers[P - i, k] * f1
        z_end[k] = acc
    for a in range(r2):
        acc = 0.0
        for b in range(r2):
            acc += pw[P, a, b] * x0[b]
        for i in range(P + 1):
            for c in range(R):
                if i < P:
                    acc += q0[P - 1 - i, a, c] * forces[i, c]
                if i >= 1:
                    acc += q1[P - i, a, c] * forces[i, c]
        x_end[a] = acc


class BlockSignals:
    """The channels y = Re(yz z) + yu f (+ yr x) of a block of P steps, and the state at its end
    (module docstring). ``rigid``: (phi_r, gr1, gr0, yr) of the rigid-body block, or None."""

    def __init__(self, ez: np.ndarray, yz: np.ndarray, yu: np.ndarray, g1: np.ndarray, g0: np.ndarray,
                 max_block: int = MAX_BLOCK, rigid=None):
        d = np.arange(max_block + 1)
        self.powers = np.ascontiguousarray(ez[None, :] ** d[:, None])        # ez^d (P + 1, m)
        yd = yz[None] * self.powers[:, None, :]                               # yz ez^d (P + 1, E, m)
        self.yd_re, self.yd_im = np.ascontiguousarray(yd.real), np.ascontiguousarray(yd.imag)
        self.g1, self.g0 = np.ascontiguousarray(g1, dtype=complex), np.ascontiguousarray(g0, dtype=complex)
        k1, k0 = (yd[:max_block] @ g1).real, (yd[:max_block] @ g0).real     # (P, E, R)
        k1[0] += yu                                                           # the force's feedthrough
        E, R = yu.shape
        self.rigid = rigid is not None
        if rigid is not None:
            phi_r, gr1, gr0, yr = rigid
            pw = matrix_powers(phi_r, max_block)                              # phi_r^d (P + 1, 2r, 2r)
            q1, q0 = pw @ gr1, pw @ gr0
            k1, k0 = k1 + yr @ q1[:max_block], k0 + yr @ q0[:max_block]
            self.tables = tuple(np.ascontiguousarray(a, dtype=float) for a in (yr @ pw, pw, q0, q1))
        else:
            n = max_block + 1
            self.tables = (np.zeros((n, E, 0)), np.zeros((n, 0, 0)), np.zeros((n, 0, R)), np.zeros((n, 0, R)))
        first = np.zeros((1, max_block + 1) + yu.shape)                       # the channels now: yu f_0
        first[0, 0] = yu
        self.kernel = np.ascontiguousarray(np.concatenate([first, pair_kernel(k0, k1)]))   # (P + 1, P + 1, E, R)

    def signals(self, z0: np.ndarray, x0: np.ndarray | None, f0: np.ndarray, F: np.ndarray):
        """(S (P + 1, E), z_P (m,), x_P or None) for the P steps from the state (z0, x0) with the force
        f0 under the forces F (P, R): S[j] the channels after j steps (S[0] those of the state now)."""
        P = len(F)
        forces = np.empty((P + 1, F.shape[1]))                                # f_0 .. f_P
        forces[0], forces[1:] = f0, F
        S = np.empty((P + 1, self.yd_re.shape[1]))
        z, x = np.empty(len(z0), dtype=complex), np.empty(self.tables[1].shape[1])
        modal_block(self.yd_re, self.yd_im, self.kernel, self.powers, self.g0, self.g1, *self.tables,
                    np.ascontiguousarray(z0), x0 if self.rigid else x, forces, S, z, x)
        return S, z, (x if self.rigid else None)


@dataclass
class Stretch:
    """Blocks a controller took on its own (:class:`BlockPlant`): the ``steps`` taken, their delivered
    ``forces`` and ``commands`` (steps, R), the amplifier's ``voltages`` (None without one), the channels
    ``signals`` (steps + 1, E) read before each step and after the last, the engine's state after them
    (``z``, ``x``) and the amplifier's ``current``; ``failure``: why the controller stops after them."""
    steps: int
    forces: np.ndarray
    commands: np.ndarray
    voltages: np.ndarray | None
    signals: np.ndarray
    z: np.ndarray
    x: np.ndarray
    current: np.ndarray | None
    failure: Exception | None = None


class BlockPlant:
    """The linear engine's blocks as a controller's compiled loop takes them: the tables of
    :class:`BlockSignals` (:func:`modal_block`'s arguments), ``e_hub`` (T, E) the hub load's part of the
    channels (the controller's, then the coils' velocities), the number of controller channels, the
    amplifier (model.actuator.CurrentAmplifier, or None), the noise and faults of the readings and
    the coils (``faults``: model.step_logic.StepLogic.fault_tables) and the state now (:meth:`at`)."""

    def __init__(self, blocks: BlockSignals, e_hub: np.ndarray, n_channels: int, amplifier, fault_tables):
        self.tables = (blocks.yd_re, blocks.yd_im, blocks.kernel, blocks.powers, blocks.g0, blocks.g1, *blocks.tables)
        self.e_hub, self.n_channels, self.amplifier = np.ascontiguousarray(e_hub), n_channels, amplifier
        self.faults = fault_tables     # (k, count): the noise and faults of the engine's grid rows k ..
        self._now = None

    def at(self, z: np.ndarray, x: np.ndarray | None, u: np.ndarray) -> None:
        """The engine's state before the next block: modal state, rigid-body state (None: none), force."""
        self._now = (z, x, u)

    def state(self) -> tuple:
        """The compiled loop's state arguments, copies it may change: z, x, the force, then the
        amplifier's (on, :meth:`~davi.model.actuator.CurrentAmplifier.block_tables`, force constant,
        current, R, L, h, back-emf constant, supply and current limits; inert without an amplifier)."""
        z, x, u = self._now
        engine = (np.array(z, dtype=complex), np.zeros(0) if x is None else np.array(x, dtype=float),
                  np.array(u, dtype=float))
        amp = self.amplifier
        if amp is None:
            return engine + (False, np.zeros((0, 0)), np.zeros(0), 1.0, np.zeros(len(u)), 0.0, 0.0, 1.0, 0.0,
                             math.inf, math.inf)
        p = amp.p
        limits = (p.supply_voltage_v, p.current_limit_a) if p.amplifier_limits else (math.inf, math.inf)
        return engine + (True, *amp.block_tables(MAX_BLOCK), p.force_constant, np.array(amp.current, dtype=float),
                         p.resistance, p.inductance, amp.h, p.back_emf_constant, *limits)

    def stretch(self, steps: int, logs: tuple, state: tuple) -> Stretch:
        """The :class:`Stretch` of ``steps`` from the compiled loop's ``logs`` (forces, commands, voltages,
        signals) and its ``state`` after them (as :meth:`state` gave it)."""
        forces, commands, voltages, signals = logs[:4]
        return Stretch(steps, forces[:steps], commands[:steps], voltages[:steps] if self.amplifier is not None else None,
                       signals[:steps + 1], state[0], state[1], state[7] if self.amplifier is not None else None)
