"""A block of steps of a diagonal modal system at once: the linear engine's loop between two
controller updates (numpy only).

The actuator-driven modal state of the linear engine steps as ``z_k+1 = ez z_k + g1 f_k+1 + g0 f_k``
(the force on a first-order hold, model/state_space.py). Over P steps whose forces are known in
advance (a controller that needs no signal to command them, e.g. the hub-load estimator between
its updates), the states are the sum::

    z_k+j = ez^j z_k + sum_{i=1..j} ez^(j-i) w_i,     w_i = g1 f_k+i + g0 f_k+i-1

a (P, P) lower-triangular Toeplitz product per mode, made once for the engine: the same numbers as
P single steps up to round-off (the products are summed in another order), without P trips through
the interpreter.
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


class BlockStepper:
    """``states(z0, f0, F)``: the states (P, m) after each of P steps from ``z0`` (m,) under the forces
    F (P, R) that follow ``f0`` (R,) (module docstring); ``rigid_states(x0, f0, F)`` the same for the
    rigid-body block ``x_k+1 = phi_r x_k + gr1 f_k+1 + gr0 f_k`` when ``rigid`` = (phi_r, gr1, gr0)."""

    def __init__(self, ez: np.ndarray, g1: np.ndarray, g0: np.ndarray, max_block: int = MAX_BLOCK, rigid=None):
        self.g1t, self.g0t = np.ascontiguousarray(g1.T), np.ascontiguousarray(g0.T)     # (R, m)
        d = np.arange(max_block + 1)
        self.powers = ez[None, :] ** d[:, None]                               # ez^d (P + 1, m)
        self.toeplitz = lower_toeplitz(self.powers[:max_block])
        if rigid is not None:
            phi_r, gr1, gr0 = rigid
            self.rigid_powers = matrix_powers(phi_r, max_block)                # phi_r^d (P + 1, 2r, 2r)
            self.rigid1 = lower_toeplitz(self.rigid_powers[:max_block] @ gr1)
            self.rigid0 = lower_toeplitz(self.rigid_powers[:max_block] @ gr0)
            self.rigid_f0 = self.rigid_powers[:max_block] @ gr0                # the force before the block

    def states(self, z0: np.ndarray, f0: np.ndarray, F: np.ndarray) -> np.ndarray:
        P = len(F)
        w = F @ self.g1t
        w[0] += f0 @ self.g0t
        w[1:] += F[:-1] @ self.g0t
        return self.powers[1:P + 1] * z0 + np.einsum("jim,im->jm", self.toeplitz[:P, :P], w)

    def rigid_states(self, x0: np.ndarray, f0: np.ndarray, F: np.ndarray) -> np.ndarray:
        P = len(F)
        x = self.rigid_powers[1:P + 1] @ x0 + np.einsum("jiar,ir->ja", self.rigid1[:P, :P], F)
        x += self.rigid_f0[:P] @ f0
        if P > 1:
            x[1:] += np.einsum("jiar,ir->ja", self.rigid0[:P - 1, :P - 1], F[:-1])
        return x
