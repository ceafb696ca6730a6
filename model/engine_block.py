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
``z_k+P = ez^P z_k + g0 (C0 f) + g1 (C1 f)`` (:func:`end_weights`). The same numbers as P single
steps up to round-off, without P trips through the interpreter; the states inside the block are not
formed (the engine rebuilds the whole trajectory from the forces after the run).
"""
from __future__ import annotations

import numpy as np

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


def end_weights(powers: np.ndarray, P: int) -> tuple[np.ndarray, np.ndarray]:
    """(C0, C1) (m, P + 1): the state after P steps gets C0[:, i] = ez^(P-1-i) (i < P) of the input at
    step i + 1's start and C1[:, i] = ez^(P-i) (i >= 1) of the one at step i's end (``powers`` ez^d)."""
    i = np.arange(P + 1)
    c0 = np.where((i < P)[:, None], powers[np.clip(P - 1 - i, 0, P)], 0.0).T
    c1 = np.where((i >= 1)[:, None], powers[np.clip(P - i, 0, P)], 0.0).T
    return np.ascontiguousarray(c0), np.ascontiguousarray(c1)


def end_rigid(q0: np.ndarray, q1: np.ndarray, P: int) -> np.ndarray:
    """(P + 1, ...) the same for a non-diagonal block: q0[d] = phi^d B0, q1[d] = phi^d B1 (d < P at least)."""
    zero = np.zeros_like(q0[0])
    return np.array([(q0[P - 1 - i] if i < P else zero) + (q1[P - i] if i >= 1 else zero) for i in range(P + 1)])


def matrix_powers(phi: np.ndarray, n: int) -> np.ndarray:
    """(n + 1, k, k) phi^0 .. phi^n."""
    out = [np.eye(len(phi))]
    for _ in range(n):
        out.append(phi @ out[-1])
    return np.array(out)


class BlockSignals:
    """The channels y = Re(yz z) + yu f (+ yr x) of a block of P steps, and the state at its end
    (module docstring). ``rigid``: (phi_r, gr1, gr0, yr) of the rigid-body block, or None."""

    def __init__(self, ez: np.ndarray, yz: np.ndarray, yu: np.ndarray, g1: np.ndarray, g0: np.ndarray,
                 max_block: int = MAX_BLOCK, rigid=None):
        d = np.arange(max_block + 1)
        self.powers = ez[None, :] ** d[:, None]                               # ez^d (P + 1, m)
        self.yd = yz[None] * self.powers[:, None, :]                          # yz ez^d (P + 1, E, m)
        self.g1, self.g0 = g1, g0
        k1, k0 = (self.yd[:max_block] @ g1).real, (self.yd[:max_block] @ g0).real     # (P, E, R)
        k1[0] += yu                                                           # the force's feedthrough
        self.rigid = None
        if rigid is not None:
            phi_r, gr1, gr0, yr = rigid
            pw = matrix_powers(phi_r, max_block)                              # phi_r^d (P + 1, 2r, 2r)
            q1, q0 = pw[:max_block + 1] @ gr1, pw[:max_block + 1] @ gr0
            k1, k0 = k1 + yr @ q1[:max_block], k0 + yr @ q0[:max_block]
            self.rigid = (pw, yr @ pw, q1, q0)
        first = np.zeros((1, max_block + 1) + yu.shape)                       # the channels now: yu f_0
        first[0, 0] = yu
        self.kernel = np.concatenate([first, pair_kernel(k0, k1)])            # (P + 1, P + 1, E, R)
        self.ends = {}

    def _end(self, P: int):
        if P not in self.ends:
            q = None if self.rigid is None else end_rigid(self.rigid[3], self.rigid[2], P)
            self.ends[P] = end_weights(self.powers, P) + (q,)
        return self.ends[P]

    def signals(self, z0: np.ndarray, x0: np.ndarray | None, f0: np.ndarray, F: np.ndarray):
        """(S (P + 1, E), z_P (m,), x_P or None) for the P steps from the state (z0, x0) with the force
        f0 under the forces F (P, R): S[j] the channels after j steps (S[0] those of the state now)."""
        P, m = len(F), len(self.powers[0])
        forces = np.vstack([f0[None], F])                                     # f_0 .. f_P
        S = (self.yd[:P + 1].reshape(-1, m) @ z0).real.reshape(P + 1, -1)
        S += np.einsum("jier,ir->je", self.kernel[:P + 1, :P + 1], forces)
        c0, c1, q = self._end(P)
        z = self.powers[P] * z0 + ((c0 @ forces) * self.g0).sum(axis=1) + ((c1 @ forces) * self.g1).sum(axis=1)
        x = None
        if self.rigid is not None:
            S += self.rigid[1][:P + 1] @ x0
            x = self.rigid[0][P] @ x0 + np.einsum("iar,ir->a", q, forces)
        return S, z, x
