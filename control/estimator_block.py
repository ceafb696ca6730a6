"""The hub-load estimator's samples between two updates, taken as a block (numpy, and the Toeplitz tables of davi.model.engine_block).

Between two updates of :class:`~davi.control.load_estimator.LoadEstimator` its command
``Re(Y e^{j h phî})`` does not depend on the error it reads, so the P samples before the next
update can be commanded at once (:meth:`EstimatorBlock.commands`) and their errors read at once
afterwards (:meth:`EstimatorBlock.read`): what :meth:`LoadEstimator.step` does sample by sample,
the same numbers up to round-off. Its model (one integration step per sample)::

    Z_j = ez Z_j-1 + hub0 v_j-1 + hub1 v_j         the unit-load columns, v_j = the unit inputs at phî_j
    z_j = ez z_j-1 + act f_j + act0 f_j-1           the command's column, f_j the amplifier replica's force

is linear in (Z_0, v, f) (and so is the rigid-body block ``x_j = phi_r x_j-1 + r0 v_j-1 + r1 v_j``,
``+ ract f_j``, read through ``yr``), so the model's channels at the P samples are::

    out_j = Re(Yd_j Z_0) + sum_{i<=j} (K0_j-i v_i-1 + K1_j-i v_i)   (and the same with the forces),
    Yd_d = yz ez^d,   K0_d = Re(Yd_d hub0),   K1_d = Re(Yd_d hub1)

with the kernels tabulated once per estimator, and Z_P = ez^P Z_0 + hub0 (E_P v_0..P-1) + hub1
(E_P v_1..P), E_P[:, i] = ez^(P-i). Only for one integration step per sample and without the
band-pass (:meth:`LoadEstimator.free_samples` says 0 otherwise).
"""
from __future__ import annotations

import math

import numpy as np

from davi.model.engine_block import lower_toeplitz, matrix_powers


class EstimatorBlock:
    """The kernels of one :class:`~davi.control.load_estimator.LoadEstimator` (module docstring)."""

    def __init__(self, est, max_block: int):
        m = est.model
        d = np.arange(max_block + 1)
        self.powers = m.ez[None, :] ** d[:, None]                        # ez^d (P + 1, m)
        yd = m.yz[None, :, :] * self.powers[:, None, :]                  # yz ez^d (P + 1, E, m)
        self.yd = yd[1:]
        # one kernel for the inputs [v_i-1, v_i, f_i, f_i-1]: (P, E, 2 (2 n H) + 2 R)
        act0 = np.zeros_like(m.act) if m.act0 is None else m.act0
        kernel = [(yd[:max_block] @ g).real for g in (est._hub0, est._hub1, m.act, act0)]
        self.free_powers = est._free_ez[None, :] ** d[:max_block, None]  # (P, modes)
        self.rigid = None
        if est._rigid is not None:        # the same with the rigid-body block: x_j = phi_r x_j-1 + r0 v_j-1 + r1 v_j
            phi_r, r0, r1, ract, yr = est._rigid
            pw = matrix_powers(phi_r, max_block)                         # phi_r^d (P + 1, 2r, 2r)
            q0, q1, qa = pw[:max_block] @ r0, pw[:max_block] @ r1, pw[:max_block] @ ract
            for i, q in enumerate((q0, q1, qa)):
                kernel[i] = kernel[i] + yr @ q
            self.rigid = (pw, yr @ pw[1:], q0, q1, qa)
        self.kernel = lower_toeplitz(np.concatenate(kernel, axis=2))          # (P, P, E, columns)
        self.n_load, self.n_act = est.n_load, m.act.shape[1]
        self.pending = None
        # the amplifier replica f_j = f_j-1 + a (b_j-1 - f_j-1), j = 0 .. P: f = L b + c^j f_0, c = 1 - a
        a, lag = m.amplifier_gain, d[:, None] - d[None, :] - 1
        self.replica = (np.where(lag >= 0, a * (1.0 - a) ** np.maximum(lag, 0), 0.0), (1.0 - a) ** d)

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
        v = self._inputs(est, read)                                      # (P + 1, 2 n H)
        f = self.replica[0][:P + 1, :P] @ np.array(believed[:P]) + self.replica[1][:P + 1, None] * est._force
        Z0 = est._Z
        out = (self.yd[:P].reshape(-1, Z0.shape[0]) @ Z0).real.reshape(P, -1, Z0.shape[1])   # (P, E, cols)
        if self.rigid is not None:
            out += self.rigid[1][:P] @ est._X
        parts = np.einsum("jiec,ic->jec", self.kernel[:P, :P], np.hstack([v[:P], v[1:], f[1:], f[:P]]))
        nl, na = self.n_load, self.n_act
        load = out[:, :, :-1]
        load += parts[:, :, :nl] + parts[:, :, nl:2 * nl] + est._yu_hub[None] * v[1:, None, :]
        cmd = out[:, :, -1]
        cmd += parts[:, :, 2 * nl:].sum(axis=2) + f[1:] @ m.yu_act.T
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
            fz = est._free_z[None] * self.free_powers[:P]
            x[1:, :, est.n_load:est.n_theta] = np.conj(est._free_yz[None] * fz[:, None, :]).view(float)
            est._free_z = fz[-1] * est._free_ez
        x[1:, :, -2] = cmd
        x[1:, :, -1] = errors
        est._rows[est._count:est._count + P] = 0.5 * (x[1:] + x[:-1])
        est._x_prev[...] = x[-1]
        est._count += P
        back = self.powers[P - 1::-1].T                                  # ez^(P - i), i = 1 .. P: (m, P)
        Z = self.powers[P][:, None] * Z0
        Z[:, :-1] += est._hub0 * (back @ v[:P]) + est._hub1 * (back @ v[1:])
        Z[:, -1] += (m.act * (back @ f[1:])).sum(axis=1)
        if m.act0 is not None:
            Z[:, -1] += (m.act0 * (back @ f[:P])).sum(axis=1)
        est._Z = Z
        if self.rigid is not None:
            pw, _, q0, q1, qa = self.rigid
            X = pw[P] @ est._X
            X[:, :-1] += np.einsum("iac,ic->ac", q0[P - 1::-1], v[:P]) + np.einsum("iac,ic->ac", q1[P - 1::-1], v[1:])
            X[:, -1] += np.einsum("iar,ir->a", qa[P - 1::-1], f[1:])
            est._X = X
        est._force, est._phase, est._v = f[-1], float(read[-1]), v[-1]
        self.pending = None

    @staticmethod
    def _inputs(est, read: np.ndarray) -> np.ndarray:
        """(P + 1, 2 n H) the unit-load inputs at the last read, then at each of the P reads."""
        cs = np.empty((len(read), 2 * len(est.harmonics)))
        for i, h in enumerate(est.harmonics):
            cs[:, 2 * i], cs[:, 2 * i + 1] = np.cos(h * read), np.sin(h * read)
        return np.vstack([est._v[None], cs @ est._basis.T])
