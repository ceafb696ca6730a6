"""A block of steps of a diagonal modal system at once: the linear engine's loop between two
controller updates (numpy only).

The actuator-driven modal state of the linear engine steps as ``z_k+1 = ez z_k + g1 f_k+1 + g0 f_k``
(the force on a first-order hold, model/state_space.py). Over P steps whose forces are known in
advance (a controller that needs no signal to command them, e.g. the hub-load estimator between
its updates), the controller's channels ``y = Re(yz z) + yu f`` after j steps are::

    y_k+j = Re(yz ez^j z_k) + sum_{i=1..j} (K1_j-i f_k+i + K0_j-i f_k+i-1),
    K1_d = Re(yz ez^d g1) (+ yu at d = 0),   K0_d = Re(yz ez^d g0)

(and the same for a rigid-body block x_k+1 = phi_r x_k + gr1 f_k+1 + gr0 f_k read through yr), a
lower-triangular Toeplitz product with kernels tabulated once per run, and the state at the block's
end is ``z_k+P = ez^P z_k + sum_i ez^(P-i) (g1 f_k+i + g0 f_k+i-1)``. The same numbers as P single
steps up to round-off, without P trips through the interpreter; the states inside the block are not
formed (the engine rebuilds the whole trajectory from the forces after the run).
"""
from __future__ import annotations

import numpy as np

MAX_BLOCK = 16     # steps per block at most: the Toeplitz table is (MAX_BLOCK, MAX_BLOCK, m)


def lower_toeplitz(kernel: np.ndarray) -> np.ndarray:
    """(P, P, ...) T[j, i] = kernel[j - i] for i <= j, 0 above the diagonal."""
    P = len(kernel)
    lag = np.arange(P)[:, None] - np.arange(P)[None, :]
    return np.where((lag >= 0).reshape(P, P, *([1] * (kernel.ndim - 1))), kernel[np.maximum(lag, 0)], 0.0)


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
        self.g1, self.g0, self.yu = g1, g0, yu
        k1, k0 = (self.yd[:max_block] @ g1).real, (self.yd[:max_block] @ g0).real     # (P, E, R)
        k1[0] += yu                                                           # the force's feedthrough
        self.rigid = None
        if rigid is not None:
            phi_r, gr1, gr0, yr = rigid
            pw = matrix_powers(phi_r, max_block)                              # phi_r^d (P + 1, 2r, 2r)
            q1, q0 = pw[:max_block] @ gr1, pw[:max_block] @ gr0
            k1, k0 = k1 + yr @ q1, k0 + yr @ q0
            self.rigid = (pw, yr @ pw, q1, q0)
        self.kernel = lower_toeplitz(np.concatenate([k1, k0], axis=2))       # (P, P, E, 2 R)

    def signals(self, z0: np.ndarray, x0: np.ndarray | None, f0: np.ndarray, F: np.ndarray):
        """(S (P + 1, E), z_P (m,), x_P or None) for the P steps from the state (z0, x0) with the force
        f0 under the forces F (P, R): S[j] the channels after j steps (S[0] those of the state now)."""
        P, m = len(F), len(self.powers[0])
        before = np.vstack([f0[None], F[:-1]])                                # the force at each step's start
        S = (self.yd[:P + 1].reshape(-1, m) @ z0).real.reshape(P + 1, -1)
        S[0] += self.yu @ f0
        S[1:] += np.einsum("jiec,ic->je", self.kernel[:P, :P], np.hstack([F, before]))
        back = self.powers[P - 1::-1].T                                       # ez^(P - i), i = 1 .. P: (m, P)
        z = self.powers[P] * z0 + ((back @ F) * self.g1).sum(axis=1) + ((back @ before) * self.g0).sum(axis=1)
        x = None
        if self.rigid is not None:
            pw, yx, q1, q0 = self.rigid
            S += yx[:P + 1] @ x0
            x = pw[P] @ x0 + np.einsum("iar,ir->a", q1[P - 1::-1], F) + np.einsum("iar,ir->a", q0[P - 1::-1], before)
        return S, z, x
