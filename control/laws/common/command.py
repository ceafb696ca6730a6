"""What the laws' commands share: the divergence error, the force limit's projection and the tonal
command of the hub-load laws (numpy only)."""
from __future__ import annotations

import numpy as np


class ControllerDiverged(RuntimeError):
    """The controller state became non-finite or exceeded its bound.

    Attributes: ``quantity`` (str, what exceeded), ``value`` (float),
    ``bound`` (float).  After this the controller state is invalid: call
    :meth:`Fxlms.reset` before reuse.
    """

    def __init__(self, quantity: str, value: float, bound: float):
        self.quantity, self.value, self.bound = quantity, value, bound
        super().__init__(f"FXLMS diverged: {quantity} = {value!r} (bound {bound!r})")


def check_positive_int(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)


def project_amplitude_sum(amplitudes, limit: float, weights=None) -> np.ndarray:
    """Project complex amplitudes Y (..., H, R) onto ``sum_h |Y_hr| <= limit`` for every actuator r.

    Minimises ``sum_h w_h |Y'_hr - Y_hr|^2`` (``weights`` w (H,) > 0, default ones): directions are
    kept and the magnitudes shrink by ``lambda_r / w_h`` (clipped at zero), lambda_r >= 0 chosen so
    that the sum is the limit.  One harmonic: the circle projection ``|Y'| = limit``.  Leading axes
    are independent problems.
    """
    Y = np.asarray(amplitudes, dtype=complex)
    H = Y.shape[-2]
    w = np.ones(H) if weights is None else np.asarray(weights, dtype=float)
    m = np.abs(Y)                                          # (..., H, R)
    over = m.sum(axis=-2) > limit                          # (..., R)
    if not over.any():
        return Y.copy()
    breaks = w[:, None] * m                                # lambda at which harmonic h reaches zero
    order = np.argsort(-breaks, axis=-2)
    ms, bs = np.take_along_axis(m, order, -2), np.take_along_axis(breaks, order, -2)
    inv = (1.0 / w)[order]
    lam = np.zeros(over.shape)
    found = np.zeros(over.shape, dtype=bool)
    for k in range(1, H + 1):                              # the k largest-breakpoint harmonics active
        cand = (ms[..., :k, :].sum(axis=-2) - limit) / inv[..., :k, :].sum(axis=-2)
        nxt = bs[..., k, :] if k < H else 0.0
        ok = over & ~found & (cand >= nxt)
        lam, found = np.where(ok, cand, lam), found | ok
    shrunk = np.maximum(m - lam[..., None, :] / w[:, None], 0.0)
    scale = np.divide(shrunk, m, out=np.zeros_like(m), where=m > 0)
    return np.where(over[..., None, :], Y * scale, Y)


class TonalCommand:
    """What the hub-load controllers share: the command amplitudes ``_Y`` (H, R) and the effort weight."""

    @property
    def amplitudes(self) -> np.ndarray:
        """(H, R) complex command amplitudes [N]."""
        return self._Y.copy()

    @property
    def weights(self) -> np.ndarray:
        """(H, R, 2) the commands as FXLMS weights [N] (``y = w0 cos + w1 sin``)."""
        return self.as_weights(self._Y)

    @staticmethod
    def as_weights(amplitudes: np.ndarray) -> np.ndarray:
        """(H, R, 2) FXLMS weights of the command amplitudes (H, R): amplitudes_to_weights, (Re, -Im) of each."""
        return amplitudes.conj().view(float).reshape(amplitudes.shape + (2,))

    def source_diverged(self, big: float) -> ControllerDiverged:
        """The error for a hub-load estimate ``big`` [N] that is not below ``max_source``."""
        return ControllerDiverged("hub-load estimate |F| (N)", big, self.max_source)

    def effort_weight(self, s_hat) -> float:
        """beta = effort_reg tr(Ŝ^H Ŝ) / R of one harmonic's Ŝ (E, R)."""
        s_hat = np.asarray(s_hat)
        return self.effort_reg * float(np.vdot(s_hat, s_hat).real) / s_hat.shape[1]
