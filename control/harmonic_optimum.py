"""Optimal harmonic control (Elliott), the reference for FXLMS, and FXLMS's own steady state (numpy only).

Phasor convention: ``e = d + G u`` with ``G`` (E, R) complex, ``d`` (E,)
complex disturbance phasors [sensor unit], ``u`` (R,) complex actuator
amplitudes [N].  For the seed's FXLMS (eq. 20, ``e = d - S y``) use
``G = -S`` and ``u = Y`` (``Y_r = w_r0 - j w_r1``, see
:func:`davi.control.laws.fxlms.lms.weights_to_amplitudes`).

Cost ``J(u) = e^H Q e + beta |u|^2``, Q = diag(sensor_weights) >= 0.  Minimum::

    u_opt = -(G^H Q G + beta I)^-1 G^H Q d
    J_min = d^H [Q - Q G (G^H Q G + beta I)^-1 G^H Q] d

Solved as the stacked least-squares problem
``[Q^1/2 G; beta^1/2 I] u = -[Q^1/2 d; 0]`` (better conditioned than the
normal equations; for beta = 0 and rank-deficient ``Q^1/2 G`` it returns the
minimum-norm minimiser, which is also what FXLMS started from zero converges
to).  A leak alpha in FXLMS corresponds to ``beta = 2 (1 - alpha) / mu_eff``
(:func:`davi.control.laws.fxlms.lms.leak_effort_weight`).

:func:`fxlms_steady_state` gives the periodic steady state of the sampled
FXLMS itself (first harmonic balance), which differs from the optimum by a
bias of relative order ``1 / (4 pi tau)`` (tau: time constant in periods)
whenever the optimum leaves a residual.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from davi.control.laws.common.command import project_amplitude_sum

__all__ = [
    "FxlmsSteadyState",
    "HarmonicOptimum",
    "constrained_harmonic_control",
    "fxlms_steady_state",
    "harmonic_cost",
    "optimal_amplitudes",
    "optimal_harmonic_control",
]


@dataclass(frozen=True)
class HarmonicOptimum:
    """Result of :func:`optimal_harmonic_control` (arrays are read-only).

    u : (R,) complex optimal actuator amplitudes [N].
    residual : (E,) complex residual error phasors ``e_opt = d + G u``.
    j_min : ``e_opt^H Q e_opt + beta |u|^2``.
    j_error : ``e_opt^H Q e_opt`` (the error part of j_min).
    j_disturbance : ``d^H Q d`` (cost without control).
    attenuation_db : (E,) ``20 log10(|e_opt_e| / |d_e|)`` per sensor [dB],
        negative = reduction; nan where ``d_e = e_opt_e = 0``, +inf where
        only ``d_e = 0``.
    total_attenuation_db : ``10 log10(j_error / j_disturbance)`` [dB].
    effort_weight : beta used.
    """

    u: np.ndarray
    residual: np.ndarray
    j_min: float
    j_error: float
    j_disturbance: float
    attenuation_db: np.ndarray
    total_attenuation_db: float
    effort_weight: float


def _as_inputs(G, d, sensor_weights, effort_weight):
    G = np.asarray(G, dtype=complex)
    if G.ndim != 2:
        raise ValueError(f"G must be a 2-D (E, R) array, got shape {G.shape}")
    E, R = G.shape
    d = np.asarray(d, dtype=complex)
    if d.shape != (E,):
        raise ValueError(f"d must have shape ({E},) to match G {G.shape}, got {d.shape}")
    if not (np.all(np.isfinite(G)) and np.all(np.isfinite(d))):
        raise ValueError("G and d must be finite")
    if sensor_weights is None:
        q = np.ones(E)
    else:
        q = np.asarray(sensor_weights, dtype=float)
        if q.shape != (E,):
            raise ValueError(f"sensor_weights must have shape ({E},), got {q.shape}")
        if not (np.all(np.isfinite(q)) and np.all(q >= 0)):
            raise ValueError(f"sensor_weights must be finite and >= 0, got {q}")
    beta = float(effort_weight)
    if not (np.isfinite(beta) and beta >= 0):
        raise ValueError(f"effort_weight must be finite and >= 0, got {effort_weight!r}")
    return G, d, q, beta


def harmonic_cost(G, d, u, sensor_weights=None, effort_weight=0.0) -> float:
    """``J(u) = e^H Q e + beta |u|^2`` with ``e = d + G u``; u: (R,) complex."""
    G, d, q, beta = _as_inputs(G, d, sensor_weights, effort_weight)
    u = np.asarray(u, dtype=complex)
    if u.shape != (G.shape[1],):
        raise ValueError(f"u must have shape ({G.shape[1]},), got {u.shape}")
    e = d + G @ u
    return float(np.sum(q * np.abs(e) ** 2) + beta * np.sum(np.abs(u) ** 2))


def optimal_harmonic_control(G, d, sensor_weights=None, effort_weight=0.0) -> HarmonicOptimum:
    """Minimise ``e^H Q e + beta |u|^2`` over u for ``e = d + G u``.

    G : (E, R) complex plant at the tonal frequency [sensor unit / N].
    d : (E,) complex disturbance phasors [sensor unit].
    sensor_weights : (E,) Q_e >= 0, default ones.
    effort_weight : beta >= 0 [(sensor unit / N)^2].
    Returns a :class:`HarmonicOptimum`.
    """
    G, d, q, beta = _as_inputs(G, d, sensor_weights, effort_weight)
    u = _optimal_u(G, d, q, beta)
    e = d + G @ u
    j_err = float(np.sum(q * np.abs(e) ** 2))
    j_d = float(np.sum(q * np.abs(d) ** 2))
    with np.errstate(divide="ignore", invalid="ignore"):
        att = 20.0 * np.log10(np.abs(e) / np.abs(d))
        total = 10.0 * np.log10(j_err / j_d) if j_d > 0 else float("nan")
    for a in (u, e, att):
        a.setflags(write=False)
    return HarmonicOptimum(
        u=u, residual=e, j_min=j_err + beta * float(np.sum(np.abs(u) ** 2)),
        j_error=j_err, j_disturbance=j_d, attenuation_db=att,
        total_attenuation_db=float(total), effort_weight=beta)


def _optimal_u(G: np.ndarray, d: np.ndarray, q: np.ndarray, beta: float) -> np.ndarray:
    """The optimum u of :func:`optimal_harmonic_control` for checked inputs (G (E, R) and d (E,)
    complex, q (E,), beta >= 0): the stacked least-squares problem of the module docstring."""
    sq = np.sqrt(q)
    A = sq[:, None] * G
    b = -sq * d
    if beta > 0:
        R = G.shape[1]
        A = np.vstack([A, np.sqrt(beta) * np.eye(R)])
        b = np.concatenate([b, np.zeros(R, dtype=complex)])
    return np.linalg.lstsq(A, b, rcond=None)[0]


def optimal_amplitudes(G, d, sensor_weights=None, effort_weights=None) -> np.ndarray:
    """(T, R) optimal u of :func:`optimal_harmonic_control` for each of T problems G (T, E, R), d (T, E)
    (``effort_weights``: (T,) beta, default 0), the same numbers without the other figures."""
    G, d = np.asarray(G, dtype=complex), np.asarray(d, dtype=complex)
    if G.ndim != 3 or d.shape != G.shape[:2]:
        raise ValueError(f"need G (T, E, R) and d (T, E), got {G.shape} and {d.shape}")
    q = _as_inputs(G[0], d[0], sensor_weights, 0.0)[2] if len(G) else None
    if not (np.all(np.isfinite(G)) and np.all(np.isfinite(d))):
        raise ValueError("G and d must be finite")
    beta = np.zeros(len(G)) if effort_weights is None else np.asarray(effort_weights, dtype=float)
    if beta.shape != (len(G),) or not (np.all(np.isfinite(beta)) and np.all(beta >= 0)):
        raise ValueError(f"effort_weights must be {len(G)} finite values >= 0")
    if not len(G):
        return np.zeros((0, G.shape[2]), dtype=complex)
    # the stacked problems of _optimal_u, solved together: [√q G; √β I] u = [-√q d; 0] (rows of zeros
    # where β = 0 change nothing), by the pseudo-inverse with lstsq's cut-off (the minimum-norm optimum)
    R, sq = G.shape[2], np.sqrt(q)
    A = np.concatenate([sq[None, :, None] * G, np.sqrt(beta)[:, None, None] * np.eye(R)[None]], axis=1)
    b = np.concatenate([-sq[None, :] * d, np.zeros((len(G), R), dtype=complex)], axis=1)
    cutoff = max(A.shape[1:]) * np.finfo(float).eps
    return (np.linalg.pinv(A, rtol=cutoff) @ b[..., None])[..., 0]


@dataclass(frozen=True)
class FxlmsSteadyState:
    """Periodic steady state of the sampled tonal FXLMS.

    ``Y_k = mean + ripple e^{-2j phi_k}`` (+ O(mu^2) harmonics), both (R,)
    complex command amplitudes [N] in the seed's convention (``e = d - S y``).
    """

    mean: np.ndarray
    ripple: np.ndarray


def fxlms_steady_state(S, D, mu_eff, omega_h, s_hat=None, sensor_weights=None,
                       leak=1.0) -> FxlmsSteadyState:
    """Steady state of :class:`~davi.control.laws.fxlms.lms.Fxlms` on a quasi-static tonal plant.

    Plant: ``e_k = Re((D - S Y_k) e^{j phi_k})``, ``phi_{k+1} = phi_k +
    omega_h``; S, s_hat (E, R) complex [sensor unit / N]; D (E,) complex;
    mu_eff the per-sample step (normalised: ``mu / (p + reg)``); omega_h [rad
    per sample].  With ``A = s_hat^H Q`` the update (eq. 31) is exactly
    ``Y+ = alpha Y + mu/2 A (E + conj(E) e^{-2j phi})``, ``E = D - S Y``.
    Balancing the mean and the ``e^{-2j phi}`` harmonic (``rho =
    e^{-2j omega_h}``) gives the linear system in (mean, conj(ripple))::

        [(1-alpha) I + mu/2 A S]  Ybar + mu/2 A conj(S) conj(P) = mu/2 A D
        mu/2 conj(A) S Ybar + [(conj(rho)-alpha) I + mu/2 conj(A S)] conj(P)
                                                           = mu/2 conj(A) D

    solved by least squares (minimum norm if rank deficient).  Dropping the
    ripple terms gives the averaged fixed point ``(A S + beta I)^-1 A D``,
    ``beta = 2 (1 - alpha) / mu``.  Neglected 4-phi terms are O(mu^2).
    """
    S = np.asarray(S, dtype=complex)
    D = np.asarray(D, dtype=complex)
    s_hat = S if s_hat is None else np.asarray(s_hat, dtype=complex)
    E, R = S.shape
    if D.shape != (E,) or s_hat.shape != (E, R):
        raise ValueError(f"need S (E, R), s_hat (E, R), D (E,); got {S.shape}, "
                         f"{s_hat.shape}, {D.shape}")
    q = np.ones(E) if sensor_weights is None else np.asarray(sensor_weights, dtype=float)
    if q.shape != (E,):
        raise ValueError(f"sensor_weights must have shape ({E},), got {q.shape}")
    h = 0.5 * float(mu_eff)
    A = s_hat.conj().T * q
    AS = A @ S
    eye = np.eye(R)
    rho_c = np.exp(2j * float(omega_h))
    M = np.block([[(1.0 - leak) * eye + h * AS, h * (A @ S.conj())],
                  [h * (A.conj() @ S), (rho_c - leak) * eye + h * AS.conj()]])
    rhs = np.concatenate([h * (A @ D), h * (A.conj() @ D)])
    x = np.linalg.lstsq(M, rhs, rcond=None)[0]
    return FxlmsSteadyState(mean=x[:R], ripple=x[R:].conj())


def constrained_harmonic_control(G, d, force_limit=None, sensor_weights=None, effort_weights=None,
                                 tol=1e-10, max_iter=20000) -> np.ndarray:
    """Optimal amplitudes of several harmonics under a joint actuator limit.

    Minimise ``sum_h (e_h^H Q e_h + beta_h |u_h|^2)``, ``e_h = d_h + G_h u_h``, subject to
    ``sum_h |u_hr| <= force_limit`` for every actuator r (the limit of
    :class:`~davi.control.laws.fxlms.harmonics.HarmonicsFxlms`; None: unconstrained).  G: (..., H, E, R),
    d: (..., H, E), effort_weights: (..., H) beta_h >= 0 (default 0); leading axes (e.g. the time
    samples of a run) are independent problems, solved together.  Returns u (..., H, R) complex.

    Convex; solved as the unconstrained optimum of each harmonic where that is feasible, else by
    accelerated projected gradient (FISTA with adaptive restart, step 1 / max_h lambda_max(G_h^H Q G_h +
    beta_h I), projection :func:`~davi.control.laws.fxlms.harmonics.project_amplitude_sum`) from the
    projected unconstrained optimum, until every step changes u by less than ``tol`` relative.
    """
    G = np.asarray(G, dtype=complex)
    d = np.asarray(d, dtype=complex)
    lead, (H, E, R) = G.shape[:-3], G.shape[-3:]
    G, d = G.reshape(-1, H, E, R), d.reshape(-1, H, E)
    beta = (np.zeros((len(G), H)) if effort_weights is None
            else np.broadcast_to(np.asarray(effort_weights, dtype=float), lead + (H,)).reshape(-1, H))
    q = np.ones(E) if sensor_weights is None else np.asarray(sensor_weights, dtype=float)
    u0 = np.stack([optimal_amplitudes(G[:, h], d[:, h], q, beta[:, h]) for h in range(H)], axis=1)
    out = u0.copy()
    bad = np.zeros(len(G), dtype=bool) if force_limit is None else np.any(np.abs(u0).sum(axis=1) > force_limit, axis=1)
    if bad.any():
        out[bad] = _projected_gradient(G[bad], d[bad], q, beta[bad], u0[bad], force_limit, tol, max_iter)
    return out.reshape(lead + (H, R))


def _projected_gradient(G, d, q, beta, u0, limit, tol, max_iter):
    """FISTA with adaptive restart on the batch of problems (T, H, E, R) of
    :func:`constrained_harmonic_control`."""
    R = G.shape[-1]
    A = np.einsum("thek,e,thel->thkl", G.conj(), q, G) + beta[..., None, None] * np.eye(R)   # (T, H, R, R)
    b = np.einsum("thek,e,the->thk", G.conj(), q, d)                                        # (T, H, R)
    step = 1.0 / np.linalg.eigvalsh(A).max(axis=(1, 2))                                     # (T,)
    x = y = project_amplitude_sum(u0, limit)
    t = np.ones(len(G))
    for _ in range(max_iter):
        grad = np.einsum("thkl,thl->thk", A, y) + b
        x_new = project_amplitude_sum(y - step[:, None, None] * grad, limit)
        delta = x_new - x
        restart = np.einsum("thk,thk->t", (y - x_new).conj(), x_new - x).real > 0      # momentum against descent
        t_new = np.where(restart, 1.0, 0.5 * (1.0 + np.sqrt(1.0 + 4.0 * t * t)))
        y = x_new + (np.where(restart, 0.0, (t - 1.0) / t_new))[:, None, None] * delta
        done = np.linalg.norm(delta.reshape(len(G), -1), axis=1) <= tol * np.maximum(
            np.linalg.norm(x_new.reshape(len(G), -1), axis=1), 1e-300)
        x, t = x_new, t_new
        if done.all():
            break
    return x
