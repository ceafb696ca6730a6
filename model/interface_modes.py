"""Interface reduction of a Craig-Bampton basis: characteristic constraint (CC) modes.

The RBE2 Craig-Bampton basis has one static mode per interface degree of freedom (6 per pad but
the first, whose motion is the floating frame's). Every one is a coordinate of the FFRF body,
whose cost per evaluation grows with the square of the coordinate count. CC modes (Castanier,
Tan and Pierre 2001) replace the static modes by the lowest eigenmodes of the Guyan-condensed
interface problem ``(Psi^T K Psi) v = w^2 (Psi^T M Psi) v``: the interface moves in its own
lowest-energy patterns, each a combination of rigid pad motions (so every pad still moves
rigidly and the pad markers stay exact), and the high-frequency interface patterns, which hardly
take part below 40 Hz, are dropped. The fixed-interface modes are kept as they are.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla


def characteristic_constraint_modes(K, M, static_modes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(frequencies [Hz] (n,), transformation (n, n)) of the Guyan-condensed interface problem of
    the static modes ``static_modes`` (3 n_nodes, n); columns mass-normalised, lowest first."""
    kb = static_modes.T @ (K @ static_modes)
    mb = static_modes.T @ (M @ static_modes)
    w2, v = sla.eigh(0.5 * (kb + kb.T), 0.5 * (mb + mb.T))
    return np.sqrt(np.abs(w2)) / (2 * np.pi), v


def interface_reduced_basis(K, M, basis: np.ndarray, n_static: int, n_keep: int) -> tuple[np.ndarray, np.ndarray]:
    """Basis [Psi V_keep, Phi_fixed] with the first ``n_keep`` of the ``n_static`` static modes'
    CC modes, and the CC frequencies [Hz] of all of them."""
    if not 0 < n_keep <= n_static:
        raise ValueError(f"interface_modes = {n_keep} must be in [1, {n_static}] (0 keeps all)")
    psi = basis[:, :n_static]
    freq, v = characteristic_constraint_modes(K, M, psi)
    return np.hstack([psi @ v[:, :n_keep], basis[:, n_static:]]), freq
