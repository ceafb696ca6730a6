"""The hub-load estimator's samples between two updates, taken as a block (numpy, and the Toeplitz
tables of davi.model.engine_block).

Between two updates of :class:`~davi.control.load_estimator.LoadEstimator` its command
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
sample and without the band-pass (:meth:`LoadEstimator.free_samples` says 0 otherwise).
"""
from __future__ import annotations

import math

import numpy as np

from davi.model.engine_block import end_rigid, end_weights, matrix_powers, pair_kernel


class EstimatorBlock:
    """The kernels of one :class:`~davi.control.load_estimator.LoadEstimator` (module docstring)."""

    def __init__(self, est, max_block: int):
        m = est.model
        d = np.arange(max_block + 1)
        self.powers = m.ez[None, :] ** d[:, None]                        # ez^d (P + 1, m)
        yd = m.yz[None, :, :] * self.powers[:, None, :]                  # yz ez^d (P + 1, E, m)
        self.yd_real = np.concatenate([yd[1:].real, -yd[1:].imag], axis=2)   # Re(yd Z) = [Re yd, -Im yd] [Re Z; Im Z]
        act0 = np.zeros_like(m.act) if m.act0 is None else m.act0
        self.in0, self.in1 = np.hstack([est._hub0, act0]), np.hstack([est._hub1, m.act])   # (m, 2 n H + R)
        k0, k1 = (yd[:max_block] @ self.in0).real, (yd[:max_block] @ self.in1).real        # (P, E, columns)
        k1[0] += np.hstack([est._yu_hub, m.yu_act])                      # the feedthrough
        self.free_powers = np.conj(est._free_ez[None, :] ** d[:max_block, None])  # conj(ez^d) (P, modes)
        self.free_yz = np.conj(est._free_yz)[None]                        # the rows carry conj(w) as (re, im)
        self.rigid = None
        if est._rigid is not None:        # the same with the rigid-body block: x_j = phi_r x_j-1 + r0 v_j-1 + r1 v_j
            phi_r, r0, r1, ract, yr = est._rigid
            pw = matrix_powers(phi_r, max_block)                         # phi_r^d (P + 1, 2r, 2r)
            q0 = pw[:max_block] @ np.hstack([r0, np.zeros_like(ract)])
            q1 = pw[:max_block] @ np.hstack([r1, ract])
            k0, k1 = k0 + yr @ q0, k1 + yr @ q1
            self.rigid = (pw, yr @ pw[1:], q0, q1)
        self.kernel = pair_kernel(k0, k1)                               # (P, P + 1, E, columns)
        self.n_load = est.n_load
        self.ends = {}                                                   # P -> the tables of the end state
        self.pending = None
        # the amplifier replica f_j = f_j-1 + a (b_j-1 - f_j-1), j = 0 .. P: f = L b + c^j f_0, c = 1 - a
        a, lag = m.amplifier_gain, d[:, None] - d[None, :] - 1
        self.replica = (np.where(lag >= 0, a * (1.0 - a) ** np.maximum(lag, 0), 0.0), (1.0 - a) ** d)

    def _end(self, P: int):
        """(C0, C1 (m, P + 1), Q (P + 1, 2r, columns) or None) of a block of P samples."""
        if P not in self.ends:
            q = None if self.rigid is None else end_rigid(self.rigid[2], self.rigid[3], P)
            self.ends[P] = end_weights(self.powers, P) + (q,)
        return self.ends[P]

    def commands(self, est, phases: np.ndarray, freqs: np.ndarray) -> np.ndarray:
        """(P, R) commands of the next P samples (phases [rad] and bΩ estimates), no update among them."""
        if not np.isfinite(phases).all():
            raise ValueError(f"phase must be a finite float [rad], got {phases!r}")
        rot = np.exp(1j * np.outer(phases, est._h))                      # (P, H)
        both = np.einsum("ph,shr->spr", rot, est._YY).real               # (2, P, R): command, belief
        believed = [est._believed]                                       # the belief in effect at each sample
        for b in both[1]:
            if est._queue:
                est._queue.append(b)
                b = est._queue.popleft()
            believed.append(b)
        est._believed = believed[-1]
        self.pending = (np.asarray(phases, dtype=float), np.asarray(freqs, dtype=float), believed[:-1])
        return both[0]

    def extend(self, est, phase: float, freq: float) -> None:
        """One sample more in the pending block (after its planned ones, with the belief now in effect)."""
        phases, freqs, believed = self.pending if self.pending is not None else (np.zeros(0), np.zeros(0), [])
        self.pending = (np.append(phases, phase), np.append(freqs, freq), believed + [est._believed])

    def read(self, est, errors: np.ndarray) -> None:
        """The errors (P', E) read at the first P' samples of the last :meth:`commands`."""
        phases, freqs, believed = self.pending
        P = len(errors)
        if not P:
            return
        m = est.model
        read = phases[:P] - 2.0 * math.pi * freqs[:P] * m.step_size     # the reads: one step before
        u = np.empty((P + 1, self.kernel.shape[3]))                     # [v_i, f_i], i = 0 .. P
        nl = self.n_load
        self._inputs(est, read, u[:, :nl])
        u[:, nl:] = self.replica[0][:P + 1, :P] @ np.array(believed[:P]) + self.replica[1][:P + 1, None] * est._force
        Z0 = est._Z
        E, cols = self.yd_real.shape[1], Z0.shape[1]
        out = (self.yd_real[:P].reshape(P * E, -1) @ np.concatenate([Z0.real, Z0.imag])).reshape(P, E, cols)
        if self.rigid is not None:
            out += self.rigid[1][:P] @ est._X
        parts = np.einsum("jiec,ic->jec", self.kernel[:P, :P + 1], u)
        load = out[:, :, :-1]
        load += parts[:, :, :nl]
        cmd = out[:, :, -1]
        cmd += parts[:, :, nl:].sum(axis=2)
        if m.residual is not None:
            n = est.n_sources
            for i, h in enumerate(est.harmonics):
                rot = np.exp(1j * h * read)
                r = est._res_hub[i][None] * rot[:, None, None]
                load[:, :, 2 * n * i:2 * n * i + n] += r.real
                load[:, :, 2 * n * i + n:2 * n * (i + 1)] += r.imag
                cmd += (est._res_u[i][None] * rot[:, None]).real
        x = np.empty((P + 1,) + est._x.shape)
        x[0] = est._x_prev
        x[1:, :, :est.n_load] = load * est._sign
        if len(est._free):
            fz = np.conj(est._free_z)[None] * self.free_powers[:P]           # conj of each sample's free state
            np.multiply(self.free_yz, fz[:, None, :], out=x[1:, :, est.n_load:est.n_theta].view(complex))
            est._free_z = np.conj(fz[-1]) * est._free_ez
        x[1:, :, -2] = cmd
        x[1:, :, -1] = errors
        rows = est._rows[est._count:est._count + P]
        np.add(x[1:], x[:-1], out=rows)
        rows *= 0.5
        est._x_prev[...] = x[-1]
        est._count += P
        c0, c1, q = self._end(P)
        w = self.in0 * (c0 @ u) + self.in1 * (c1 @ u)                    # (m, columns)
        Z = self.powers[P][:, None] * Z0
        Z[:, :-1] += w[:, :nl]
        Z[:, -1] += w[:, nl:].sum(axis=1)
        est._Z = Z
        if q is not None:
            xw = np.einsum("iac,ic->ac", q, u)
            X = self.rigid[0][P] @ est._X
            X[:, :-1] += xw[:, :nl]
            X[:, -1] += xw[:, nl:].sum(axis=1)
            est._X = X
        est._force, est._phase, est._v = u[-1, nl:].copy(), float(read[-1]), u[-1, :nl].copy()
        self.pending = None

    @staticmethod
    def _inputs(est, read: np.ndarray, out: np.ndarray) -> None:
        """Into ``out`` (P + 1, 2 n H): the unit-load inputs at the last read, then at each of the P reads."""
        out[0] = est._v
        n = est.n_sources
        for i, h in enumerate(est.harmonics):                 # basis: cos h phi on the harmonic's first n, sin on the next
            out[1:, 2 * n * i:2 * n * i + n] = np.cos(h * read)[:, None]
            out[1:, 2 * n * i + n:2 * n * (i + 1)] = np.sin(h * read)[:, None]
