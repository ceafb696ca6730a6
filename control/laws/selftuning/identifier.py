"""In-flight identification of the path from the actuators to the error sensors at one harmonic.

Once per period of the reference the controller has the demodulated error ``ê_b`` (E,) and the
command amplitudes ``Y_b`` (R,) it held during that period (convention of the seed's FXLMS: commands
``y = Re(Y e^{j h phi})``, error ``e = d - G y`` in phasors). Quasi-statically::

    ê_b = d_b - G_b Y_b + v_b

with ``d_b`` the disturbance at the sensors (the hub load's response: it moves with bΩ and the
load), ``G_b`` (E, R) the path the actuators really have, every delay of the loop included (the
controller's Ŝ is the model of it), and ``v_b`` what the quasi-static relation leaves out (sensor
noise, the ringing of the modes after a command change, the chirp of a sweep).

**State and normalisation.** Each sensor row i is scaled by ``c_i`` = the norm of the prior's row
(the nominal Ŝ's) and by the force limit F, so that every row's numbers are of order one: with
``u = Y / F`` and ``x_i = [d_i / (c_i F), G_i / c_i]`` (1 + R complex), ``ê_i / (c_i F) = φ_bᵀ x_i + ṽ``,
``φ_b = [1, -u_b]``. The rows share the regressor, so with the same relative noise ``r`` and the same
relative random walk in every row the Kalman gain is the same for all of them: one covariance
``P`` (1 + R, 1 + R) serves the E rows (the classic multi-output recursive least squares).

**Random walk** (Johnson's self-tuning regulator: T as a random walk). Before each update::

    P <- P + diag(q_d, q_G I / R),   q_d = D² (d_walk² + (d_walk_per_hz |Δf|)²),
                                     q_G = g_walk² + (g_walk_per_hz |Δf|)²

with ``D²`` the mean over rows of the current |x_i,0|² (the disturbance's relative level: the
disturbance walks in proportion to itself) and the measurement noise ``r² = D² noise²``: what the
quasi-static relation leaves out (the ringing after a command change, the chirp, the sensors'
noise) scales with the vibration the sensors see.

``Δf`` the change of bΩ since the last update: the path moves with the frequency (a mode near the
band turns its phase by ~90° over its half-power bandwidth), the disturbance faster still (it holds
the primary path's resonances and the load's changes), so ``d`` has the larger walk and the
difference ê_b - ê_b-1 against Y_b - Y_b-1 is what identifies G.

**Update** (complex Kalman filter, circular noise; ``h = φ_b``)::

    s  = hᵀ P h̄ + r²              predicted innovation variance (relative)
    k  = P h̄ / s
    x_i <- x_i + k (ê_i / (c_i F) - hᵀ x_i)        every row i
    P  <- P - k hᵀ P

**Prior.** ``G`` starts at the nominal Ŝ with a spread ``prior_spread`` (relative to the row norm,
shared among the R entries): the nominal model is a prior, never the truth; ``d`` starts at zero
with a broad spread, so the first period's error sets it.

**What is identified.** ``P_GG`` = ``P[1:, 1:]`` is the relative covariance of every row's G: its
largest eigenvalue says how well the least-excited actuator combination is known (its eigenvector
is that combination), :meth:`PathIdentifier.excitation` reports it and the controller probes along
that direction when it is too large. :meth:`forget` widens the covariance again (a changed plant:
re-identify).
"""
from __future__ import annotations

import math

import numpy as np


class PathIdentifier:
    """Kalman filter of (d, G) of one harmonic from per-period phasors (module docstring).

    ``prior`` (E, R) complex: the nominal path Ŝ at the current frequency; ``force_scale`` F [N]
    (the force limit); ``noise`` and ``d_walk``, ``d_walk_per_hz`` [1/Hz]: relative to the
    disturbance's level; ``g_walk``, ``g_walk_per_hz`` [1/Hz] and ``prior_spread``: relative to a
    row's norm; ``d_spread``: the disturbance's prior spread relative to F.
    """

    def __init__(self, prior: np.ndarray, force_scale: float, *, noise: float, d_walk: float, d_walk_per_hz: float,
                 g_walk: float, g_walk_per_hz: float, prior_spread: float, d_spread: float = 10.0):
        prior = np.asarray(prior, dtype=complex)
        if prior.ndim != 2 or not np.all(np.isfinite(prior)):
            raise ValueError(f"prior must be a finite (E, R) complex matrix, got shape {prior.shape}")
        for name, v in (("force_scale", force_scale), ("noise", noise), ("prior_spread", prior_spread),
                        ("d_spread", d_spread)):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be finite and > 0, got {v!r}")
        for name, v in (("d_walk", d_walk), ("d_walk_per_hz", d_walk_per_hz), ("g_walk", g_walk),
                        ("g_walk_per_hz", g_walk_per_hz)):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
        self.E, self.R = prior.shape
        norms = np.linalg.norm(prior, axis=1)
        self.c = np.maximum(norms, 1e-9 * norms.max(initial=0.0) + 1e-300)      # (E,) row scales
        self.F = float(force_scale)
        self.noise2 = float(noise) ** 2
        self.d_walk2, self.d_walk_per_hz2 = d_walk ** 2, d_walk_per_hz ** 2
        self.g_walk2, self.g_walk_per_hz2 = g_walk ** 2, g_walk_per_hz ** 2
        self.updates = 0
        self.prior_spread2 = float(prior_spread) ** 2
        self.X = np.zeros((1 + self.R, self.E), dtype=complex)
        self.X[1:] = (prior / self.c[:, None]).T
        self.P = np.zeros((1 + self.R, 1 + self.R), dtype=complex)
        self.P[0, 0] = d_spread ** 2
        self.P[1:, 1:] = np.eye(self.R) * self.prior_spread2 / self.R
        self.last_innovation = np.zeros(self.E, dtype=complex)
        self.last_variance = 1.0

    @property
    def path(self) -> np.ndarray:
        """(E, R) the identified G (the plant's actuator-to-sensor phasors, every loop delay included)."""
        return self.c[:, None] * self.X[1:].T

    @property
    def disturbance(self) -> np.ndarray:
        """(E,) the identified disturbance d at the error sensors."""
        return self.c * self.F * self.X[0]

    @property
    def path_covariance(self) -> np.ndarray:
        """(R, R) relative covariance of each row of G (multiply by c_i² for row i's)."""
        return self.P[1:, 1:]

    def excitation(self) -> tuple[float, np.ndarray]:
        """(relative spread of the worst-known actuator combination: sqrt of P_GG's largest eigenvalue
        times R, 1 = the prior's per-entry spread scale; that combination (R,) unit vector)."""
        w, v = np.linalg.eigh(self.path_covariance)
        return math.sqrt(max(w[-1], 0.0) * self.R), v[:, -1]

    def level(self) -> float:
        """D²: the mean over rows of the disturbance's relative |x_i,0|² (1 before any data)."""
        return float(np.mean(np.abs(self.X[0]) ** 2)) if self.updates else 1.0

    def predict(self, df_hz: float) -> None:
        """The random walk of one period in which bΩ moved by ``df_hz``."""
        if self.updates:
            self.P[0, 0] += self.level() * (self.d_walk2 + self.d_walk_per_hz2 * df_hz * df_hz)
        q = (self.g_walk2 + self.g_walk_per_hz2 * df_hz * df_hz) / self.R
        self.P[1:, 1:] += q * np.eye(self.R)

    def update(self, e_hat: np.ndarray, Y: np.ndarray) -> float:
        """One period's demodulated error (E,) and the command (R,) held in it; returns the normalised
        innovation power (mean over rows of |ν_i|² / s: about 1 when the model explains the data)."""
        h = np.empty(1 + self.R, dtype=complex)
        h[0] = 1.0
        h[1:] = -np.asarray(Y, dtype=complex) / self.F
        Ph = self.P @ h.conj()
        s = float((h @ Ph).real) + self.level() * self.noise2 + 1e-300
        k = Ph / s
        nu = np.asarray(e_hat, dtype=complex) / (self.c * self.F) - h @ self.X
        self.X += np.outer(k, nu)
        self.P -= np.outer(k, h @ self.P)
        self.P = 0.5 * (self.P + self.P.conj().T)
        self.last_innovation, self.last_variance = nu, s
        self.updates += 1
        return float(np.vdot(nu, nu).real) / (self.E * s)

    def shift(self, d_path: np.ndarray, d_disturbance: np.ndarray) -> None:
        """Move the estimates by what the nominal model says bΩ's change does to them: ``d_path`` (E, R)
        to G, ``d_disturbance`` (E,) to d (the prior's frequency shape; the data correct the rest)."""
        self.X[1:] += (np.asarray(d_path) / self.c[:, None]).T
        self.X[0] += np.asarray(d_disturbance) / (self.c * self.F)

    def forget(self, spread: float | None = None) -> None:
        """Widen the path's covariance to ``spread`` (relative, default the prior's) in every direction
        (the plant changed: identify it again); never narrows it."""
        target = (self.prior_spread2 if spread is None else spread ** 2) / self.R
        w, v = np.linalg.eigh(self.path_covariance)
        w = np.maximum(w, target)
        self.P[1:, 1:] = (v * w) @ v.conj().T
        self.P[0, 1:] = self.P[1:, 0] = 0.0
