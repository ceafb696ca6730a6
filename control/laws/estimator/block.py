"""The hub-load estimator's samples between two updates, taken as a block (numpy tables, a compiled
kernel, and the Toeplitz tables of davi.model.engine_block).

Between two updates of :class:`~davi.control.laws.estimator.load_estimator.LoadEstimator` its command
``Re(Y e^{j h phî})`` does not depend on the error it reads, so the P samples before the next
update can be commanded at once (:meth:`EstimatorBlock.commands`) and their errors read at once
afterwards (:meth:`EstimatorBlock.read`): what :meth:`LoadEstimator.step` does sample by sample,
the same numbers up to round-off. Its model (one integration step per sample)::

    Z_j = ez Z_j-1 + hub0 v_j-1 + hub1 v_j         the unit-load columns, v_j = the unit inputs at phî_j
    z_j = ez z_j-1 + act f_j + act0 f_j-1           the command's column, f_j the amplifier replica's force

is linear in (Z_0, v, f) (and so is the rigid-body block ``x_j = phi_r x_j-1 + r0 v_j-1 + r1 v_j``,
``+ ract f_j``, read through ``yr``), so the model's channels at the samples j = 1 .. P are::

    out_j = Re(Yd_j Z_0) + sum_{i=0..j} G_j-1,i u_i,      u_i = [v_i, f_i]  (v_0, f_0: before the block)
    G_j',i = K0_j'-i (i <= j') + K1_j'+1-i (1 <= i <= j' + 1),   Yd_d = yz ez^d,
    K0_d = Re(Yd_d [hub0, act0]),   K1_d = Re(Yd_d [hub1, act]) + [yu_hub, yu_act] (d = 0)

(column by column; the command's columns summed), with the kernels tabulated once per estimator,
and the state at the block's end Z_P = ez^P Z_0 + [hub0, act0] (C0 u) + [hub1, act] (C1 u) with
C0[:, i] = ez^(P-1-i) (i < P), C1[:, i] = ez^(P-i) (i >= 1). Only for one integration step per
sample and without the band-pass (:meth:`LoadEstimator.free_samples` says 0 otherwise). :meth:`EstimatorBlock.read`'s
arithmetic is one compiled kernel (control/laws/estimator/kernel.py).
"""
from __future__ import annotations

import numpy as np

from davi.control.laws.estimator.kernel import read_block, tonal_commands
from davi.model.engine_block import matrix_powers, pair_kernel


class EstimatorBlock:
    """The kernels of one :class:`~davi.control.laws.estimator.load_estimator.LoadEstimator` (module docstring)."""

    def __init__(self, est, max_block: int):
        m = est.model
        d = np.arange(max_block + 1)
        self.powers = np.ascontiguousarray(m.ez[None, :] ** d[:, None])  # ez^d (P + 1, m)
        yd = m.yz[None, :, :] * self.powers[:, None, :]                  # yz ez^d (P + 1, E, m)
        act0 = np.zeros_like(m.act) if m.act0 is None else m.act0
        self.in0, self.in1 = np.hstack([est._hub0, act0]), np.hstack([est._hub1, m.act])   # (m, 2 n H + R)
        k0, k1 = (yd[:max_block] @ self.in0).real, (yd[:max_block] @ self.in1).real        # (P, E, columns)
        k1[0] += np.hstack([est._yu_hub, m.yu_act])                      # the feedthrough
        self.free_powers = np.ascontiguousarray(np.conj(est._free_ez[None, :] ** d[:max_block, None]))  # conj(ez^d)
        self.free_yz = np.ascontiguousarray(np.conj(est._free_yz))       # the rows carry conj(w) as (re, im)
        E, cols = m.yz.shape[0], self.in0.shape[1]
        if est._rigid is not None:        # the same with the rigid-body block: x_j = phi_r x_j-1 + r0 v_j-1 + r1 v_j
            phi_r, r0, r1, ract, yr = est._rigid
            pw = matrix_powers(phi_r, max_block)                         # phi_r^d (P + 1, 2r, 2r)
            q0 = pw[:max_block] @ np.hstack([r0, np.zeros_like(ract)])
            q1 = pw[:max_block] @ np.hstack([r1, ract])
            k0, k1 = k0 + yr @ q0, k1 + yr @ q1
            yr_pw = yr @ pw[1:]                                          # yr phi_r^d, d = 1 .. P
            self.rigid_tables = tuple(np.ascontiguousarray(t) for t in (pw, q0, q1))
        else:
            yr_pw = np.zeros((max_block, E, 0))
            self.rigid_tables = (np.zeros((max_block + 1, 0, 0)), np.zeros((max_block, 0, cols)),
                                 np.zeros((max_block, 0, cols)))
        # Re(yd Z) + yr phi_r^d X = [Re yd, -Im yd, yr phi_r^d] [Re Z; Im Z; X] (d = 1 .. P)
        self.yd_real = np.ascontiguousarray(np.concatenate([yd[1:].real, -yd[1:].imag, yr_pw], axis=2))
        self.X0 = np.zeros((0, est.n_load + 1))                          # the rigid state without a rigid block
        self.kernel = np.ascontiguousarray(pair_kernel(k0, k1))         # (P, P + 1, E, columns)
        # the pending block: its samples' phases, bΩ, and the belief in effect at each (one more: the peek)
        self.phases, self.freqs = np.zeros(max_block + 1), np.zeros(max_block + 1)
        self.believed = np.zeros((max_block + 1, est.n_actuators))
        self.pending = 0
        # the amplifier replica f_j = f_j-1 + a (b_j-1 - f_j-1), j = 0 .. P: f = L b + c^j f_0, c = 1 - a
        a, lag = m.amplifier_gain, d[:, None] - d[None, :] - 1
        self.replica = (np.where(lag >= 0, a * (1.0 - a) ** np.maximum(lag, 0), 0.0), (1.0 - a) ** d)

    def commands(self, est, phases, freqs) -> np.ndarray:
        """(P, R) commands of the next P samples (phases [rad] and bΩ estimates), no update among them."""
        P = len(phases)
        self.phases[:P], self.freqs[:P] = phases, freqs
        if not np.isfinite(self.phases[:P]).all():
            raise ValueError(f"phase must be a finite float [rad], got {phases!r}")
        both = np.empty((2, P, est.n_actuators))                          # command, belief
        tonal_commands(self.phases[:P], est._h, est._YY, both)
        believed = self.believed                                          # the belief in effect at each sample
        believed[0] = est._believed
        if est._queue:
            for j, b in enumerate(both[1]):
                est._queue.append(b)
                believed[j + 1] = est._queue.popleft()
        else:
            believed[1:P + 1] = both[1]
        est._believed = believed[P].copy()
        self.pending = P
        return both[0]

    def extend(self, est, phase: float, freq: float) -> None:
        """One sample more in the pending block (after its planned ones, with the belief now in effect)."""
        P = self.pending
        self.phases[P], self.freqs[P], self.believed[P] = phase, freq, est._believed
        self.pending = P + 1

    def read(self, est, errors: np.ndarray) -> None:
        """The errors (P', E) read at the first P' samples of the last :meth:`commands`."""
        P = len(errors)
        if not P:
            return
        phases, freqs, believed = self.phases, self.freqs, self.believed
        m, rows = est.model, est._rows[est._count:est._count + P]
        X0 = self.X0 if est._X is None else est._X                      # (no rigid block: zero rows)
        Z, X = np.empty_like(est._Z), np.empty_like(X0)
        force, v = np.empty_like(est._force), np.empty_like(est._v)
        est._phase = read_block(phases[:P], freqs[:P], m.step_size, est._h, est.n_sources, est._v,
                                believed[:P], est._force, *self.replica, self.yd_real, est._Z,
                                self.kernel, X0,
                                *self.rigid_tables, est._res_hub, est._res_u, est._sign, self.free_yz,
                                est._free_z, est._free_ez, self.free_powers, est._x_prev,
                                np.ascontiguousarray(errors, dtype=float), rows, self.in0, self.in1,
                                self.powers, Z, X, force, v)
        est._Z, est._force, est._v = Z, force, v
        if est._X is not None:
            est._X = X
        est._count += P
        self.pending = 0
