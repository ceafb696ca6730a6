"""Exact discretisation of M q̈ + D q̇ + K q = B u and its modal (diagonal) form (numpy/scipy).

Holds: over the step t_k -> t_{k+1} an input is either held at its end-of-step value u_{k+1}
("zoh") or interpolated linearly from u_k to u_{k+1} ("foh": a continuous load known at the
samples, or the actuator force as the trapezoidal rule of the Exudyn engine takes it). Both are exact for inputs of
that shape: x_{k+1} = Φ x_k + Γ0 u_k + Γ1 u_{k+1} with Φ = e^{A h} and Γ0, Γ1 from the matrix
exponential (Van Loan's block form, scipy.linalg.expm: the first-order hold of
scipy.signal.cont2discrete; per mode the functions φ1(x) = (eˣ - 1)/x and
φ2(x) = (eˣ - 1 - x)/x², x = λ h).

Modal form: the undamped modes (eigenvectors of K, M) split the free-flying aircraft's
rigid-body modes from the elastic ones. The rigid block (double integrators up to round-off) is
kept as a small real state-space system; the elastic block, first order, is diagonalised, so a
step costs one complex multiply per mode. Coupling between the two blocks through D and K is
round-off of an exact zero (stiffness-proportional joint damping, modal fuselage damping) and
is dropped; :attr:`ModalSystem.coupling` records its relative size. So is the residual stiffness
of the rigid-body modes (below ``FREE_HZ``; ``rigid_residual_hz``): the free body is an exact
double integrator, stepped by cumulative sums. The trajectories' recursions are compiled kernels
(model/jit.py).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .jit import kernel

HOLDS = ("zoh", "foh")
RIGID_HZ = 0.5      # undamped modes below this are the free aircraft's rigid-body modes
FREE_HZ = 0.01      # below this a rigid-body mode's residual stiffness (measured 0.002 Hz) is round-off: dropped


def discretize(A: np.ndarray, B: np.ndarray, h: float, hold: str = "zoh") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Φ, Γ0, Γ1) of ẋ = A x + B u over one step h for the hold ``hold`` (see the module docstring)."""
    if hold not in HOLDS:
        raise ValueError(f"hold {hold!r} is not one of {HOLDS}")
    from scipy.linalg import expm
    n, m = B.shape
    big = np.zeros((n + 2 * m, n + 2 * m))
    big[:n, :n], big[:n, n:n + m], big[n:n + m, n + m:] = A * h, B * h, np.eye(m)
    e = expm(big)
    phi, g_zoh, g_ramp = e[:n, :n], e[:n, n:n + m], e[:n, n + m:]
    if hold == "zoh":
        return phi, np.zeros_like(g_zoh), g_zoh
    return phi, g_zoh - g_ramp, g_ramp


def phi_functions(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """φ1(x) = (eˣ - 1)/x and φ2(x) = (eˣ - 1 - x)/x², by series where |x| is small."""
    x = np.asarray(x, dtype=complex)
    small = np.abs(x) < 1e-3
    xs = np.where(small, 1.0, x)
    p1 = np.where(small, 1 + x / 2 + x * x / 6 + x ** 3 / 24, np.expm1(xs) / xs)
    p2 = np.where(small, 0.5 + x / 6 + x * x / 24 + x ** 3 / 120, (np.expm1(xs) - xs) / (xs * xs))
    return p1, p2


@dataclass(frozen=True)
class Outputs:
    """y = Re(Yz z) + Yr x_r + Yu u for the modal state z, the rigid state x_r and the inputs u."""
    Yz: np.ndarray      # (p, m) complex
    Yr: np.ndarray      # (p, 2 r)
    Yu: np.ndarray      # (p, n_u)

    @classmethod
    def stacked(cls, outputs: dict, n_u: int) -> tuple["Outputs", dict]:
        """The rows of several outputs in one (one pass over a trajectory evaluates them all), and the
        rows of each: name -> slice (an output without feedthrough gets zero ``Yu`` columns)."""
        rows, start = {}, 0
        for name, o in outputs.items():
            rows[name] = slice(start, start + len(o.Yz))
            start += len(o.Yz)
        yu = [o.Yu if o.Yu.shape[1] else np.zeros((len(o.Yz), n_u)) for o in outputs.values()]
        return cls(*(np.vstack(a) for a in ([o.Yz for o in outputs.values()], [o.Yr for o in outputs.values()], yu))), rows


@dataclass(frozen=True)
class Discrete:
    """One input group's exact step: z' = Ez z + Gz0 u_k + Gz1 u_{k+1}; x_r' = Er x_r + Gr0 u_k + Gr1 u_{k+1}."""
    hold: str
    Gz0: np.ndarray     # (m, n_u) complex
    Gz1: np.ndarray
    Gr0: np.ndarray     # (2 r, n_u)
    Gr1: np.ndarray


_MODAL: dict = {}     # (id(plant), h) -> (plant, its ModalSystem): the engine and each controller share one


class ModalSystem:
    """The modal form of (M, K, D) stepped with h [s]; see the module docstring."""

    @classmethod
    def of(cls, lp, h: float) -> "ModalSystem":
        """The modal form of a linearised plant ``lp`` (its M, K, D) at ``h``, decomposed once per plant
        in this process (the linear engine and every controller model of its runs share it) and kept
        in the on-disk cache (:meth:`cached`)."""
        key = (id(lp), float(h))
        if key not in _MODAL or _MODAL[key][0] is not lp:
            if len(_MODAL) >= 4:
                _MODAL.pop(next(iter(_MODAL)))
            _MODAL[key] = (lp, cls.cached(lp.M, lp.K, lp.D, h, getattr(lp, "rigid", None)))   # lp kept: its id stays its own
        return _MODAL[key][1]

    @classmethod
    def cached(cls, M: np.ndarray, K: np.ndarray, D: np.ndarray, h: float, rigid: np.ndarray | None = None) -> "ModalSystem":
        """``ModalSystem(M, K, D, h)`` from the cache (``modal-system`` in ``$DAVI_CACHE``, keyed by the
        matrices, h and this code): the eigen-decomposition a study's command otherwise makes before
        it starts its workers (0.05-0.13 s), read back in a few milliseconds."""
        import hashlib
        import sys
        from .cache import get_or_compute, source_files
        digest = hashlib.sha256()
        for a in (M, K, D) + (() if rigid is None else (rigid,)):
            a = np.ascontiguousarray(a, dtype=float)
            digest.update(str(a.shape).encode() + a.tobytes())
        arrays = get_or_compute("modal-system", {"matrices": digest.hexdigest(), "step_s": float(h)},
                                source_files("davi.model.state_space"), lambda: cls(M, K, D, h, rigid).arrays(),
                                log=lambda m: print(m, file=sys.stderr, flush=True))
        return cls.from_arrays(arrays)

    _ARRAYS = ("phi_r", "A_r", "Phi_r", "lam", "Ez", "w_top", "w_bot", "left_bot", "left_top", "phi_e", "minv")
    _SCALARS = ("h", "n", "m", "r", "coupling", "rigid_residual_hz", "free")

    def arrays(self) -> dict:
        """The decomposition as plain arrays (:meth:`from_arrays` makes the same system of them)."""
        return {**{k: getattr(self, k) for k in self._ARRAYS},
                **{k: np.asarray(getattr(self, k)) for k in self._SCALARS}}

    @classmethod
    def from_arrays(cls, arrays: dict) -> "ModalSystem":
        out = cls.__new__(cls)
        out._inputs = {}
        for k in cls._ARRAYS:
            setattr(out, k, np.asarray(arrays[k]))
        for k, kind in zip(cls._SCALARS, (float, int, int, int, float, float, bool)):
            setattr(out, k, kind(arrays[k]))
        return out

    def __init__(self, M: np.ndarray, K: np.ndarray, D: np.ndarray, h: float, rigid_motions: np.ndarray | None = None):
        import scipy.linalg as sla               # only to decompose (the cached system needs none)
        self.h, self.n = h, M.shape[0]
        self._inputs: dict = {}
        w2, phi = sla.eigh(0.5 * (K + K.T), 0.5 * (M + M.T))
        rigid = np.abs(w2) < (2 * np.pi * RIGID_HZ) ** 2
        k_exact = None
        if rigid_motions is not None:
            phi, k_exact, rigid = _rigid_split(M, K, phi, rigid_motions)
        self.phi_r, phi_e = phi[:, rigid], phi[:, ~rigid]
        r, ne = self.phi_r.shape[1], phi_e.shape[1]
        kt, dt = phi.T @ K @ phi, phi.T @ D @ phi
        scale = max(np.abs(dt).max(), np.abs(kt).max(), 1e-300)
        self.coupling = float(max(np.abs(dt[np.ix_(rigid, ~rigid)]).max(initial=0.0),
                                  np.abs(kt[np.ix_(rigid, ~rigid)]).max(initial=0.0)) / scale)
        # rigid block: x_r = [eta_r, eta_r'] (2 r); a free body's residual stiffness and damping are round-off
        k_rr, d_rr = kt[np.ix_(rigid, rigid)], dt[np.ix_(rigid, rigid)]
        if k_exact is not None:      # the exact rigid motions: x'' = g θ, nothing else (see _rigid_split)
            self.rigid_residual_hz = float(np.sqrt(np.abs(k_rr - k_exact).max(initial=0.0)) / (2 * np.pi))
            self.free = not np.any(k_exact)
            k_rr, d_rr = k_exact, np.zeros((r, r))
        else:
            self.rigid_residual_hz = float(np.sqrt(np.abs(w2[rigid]).max(initial=0.0)) / (2 * np.pi))
            self.free = self.rigid_residual_hz < FREE_HZ and np.abs(d_rr).max(initial=0.0) < 2 * np.pi * FREE_HZ
        if self.free:
            k_rr, d_rr = np.zeros((r, r)), np.zeros((r, r))
        self.A_r = np.block([[np.zeros((r, r)), np.eye(r)], [-k_rr, -d_rr]])
        self.Phi_r = sla.expm(self.A_r * h)
        # elastic block: x_e = [eta_e, eta_e'] = W z, one eigenvalue per conjugate pair (weight 2) or real (weight 1)
        a_e = np.block([[np.zeros((ne, ne)), np.eye(ne)],
                        [-kt[np.ix_(~rigid, ~rigid)], -dt[np.ix_(~rigid, ~rigid)]]])
        lam, vec = sla.eig(a_e)
        left = np.linalg.inv(vec)                      # rows: left eigenvectors, z = left x_e
        real = np.abs(lam.imag) <= 1e-9 * np.abs(lam)
        keep = (lam.imag > 0) & ~real | real
        weight = np.where(real, 1.0, 2.0)[keep]
        self.lam = np.where(real, lam.real, lam)[keep]
        self.Ez = np.exp(self.lam * h)
        self.w_top = phi_e @ (vec[:ne, keep] * weight)        # q_e = Re(w_top z)
        self.w_bot = phi_e @ (vec[ne:, keep] * weight)        # q̇_e
        self.left_bot = left[keep][:, ne:]                        # z' = lam z + left_bot phi_eᵀ B u
        self.left_top = left[keep][:, :ne]                     # z = left_top eta_e + left_bot eta_e'
        self.phi_e = phi_e
        self.minv = phi @ phi.T                                # M⁻¹ (mass-normalised modes)
        self.m, self.r = len(self.lam), r

    def inputs(self, B: np.ndarray, hold: str) -> Discrete:
        """The exact step of the inputs B (n, n_u) under ``hold`` (kept for the same B, unchanged, and hold)."""
        key = (id(B), hold)
        known = self._inputs.get(key)
        if known is not None and known[0] is B and np.array_equal(known[1], B):
            return known[2]
        d = self._discrete(B, hold)
        self._inputs[key] = (B, B.copy(), d)
        return d

    def _discrete(self, B: np.ndarray, hold: str) -> Discrete:
        bz = self.left_bot @ (self.phi_e.T @ B)                   # (m, n_u)
        p1, p2 = phi_functions(self.lam * self.h)
        br = np.vstack([np.zeros((self.r, B.shape[1])), self.phi_r.T @ B])
        _, gr0, gr1 = discretize(self.A_r, br, self.h, hold)
        if hold == "zoh":
            gz0, gz1 = np.zeros_like(bz), (self.h * p1)[:, None] * bz
        else:
            gz0, gz1 = (self.h * (p1 - p2))[:, None] * bz, (self.h * p2)[:, None] * bz
        return Discrete(hold, gz0, gz1, gr0, gr1)

    def outputs(self, Cq=None, Cv=None, Ca=None, B: np.ndarray | None = None) -> Outputs:
        """y = Cq q + Cv q̇ + Ca q̈ (each (p, n) or None); ``B``: the inputs whose feedthrough q̈ carries."""
        p = next(c.shape[0] for c in (Cq, Cv, Ca) if c is not None)
        r = self.r
        yz = np.zeros((p, self.m), dtype=complex)
        yr = np.zeros((p, 2 * r))
        yu = np.zeros((p, 0 if B is None else B.shape[1]))
        if Cq is not None:
            yz += Cq @ self.w_top
            yr[:, :r] += Cq @ self.phi_r
        if Cv is not None:
            yz += Cv @ self.w_bot
            yr[:, r:] += Cv @ self.phi_r
        if Ca is not None:
            yz += (Ca @ self.w_bot) * self.lam
            yr += (Ca @ self.phi_r) @ self.A_r[r:]
            if B is not None:
                yu = Ca @ (self.minv @ B)
        return Outputs(yz, yr, yu)

    def trajectory(self, groups: list[tuple[Discrete, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
        """(Z (T, m) complex, X_r (T, 2 r)) from rest at t_0 under the input histories U (T, n_u) of
        each group; trajectories of the same system add (superposition)."""
        T = len(groups[0][1])
        force = np.zeros((T, self.m), dtype=complex)       # force[k] drives the step t_{k-1} -> t_k
        force_r = np.zeros((T, 2 * self.r))
        for i, (d, u) in enumerate(groups):                # [u_k, u_{k-1}] [G1; G0]: one product per group
            both = d.hold == "foh"
            uu = np.hstack([u[1:], u[:-1]]) if both else u[1:]
            for f, g1, g0 in ((force, d.Gz1, d.Gz0), (force_r, d.Gr1, d.Gr0)):
                g = np.vstack([g1.T, g0.T]) if both else g1.T
                if i == 0:
                    np.matmul(uu, g, out=f[1:])
                else:
                    f[1:] += uu @ g
        diagonal_recursion(np.ascontiguousarray(self.Ez, dtype=complex), force)   # z_k = Ez z_{k-1} + force_k
        return force, self.rigid_trajectory(force_r)

    def rigid_trajectory(self, force_r: np.ndarray) -> np.ndarray:
        """x_r[k] = Φ_r x_r[k-1] + force_r[k] from rest; by cumulative sums for the free body's double
        integrator (Φ_r = [[I, h I], [0, I]]), step by step otherwise."""
        r, h = self.r, self.h
        if self.free:
            v = np.cumsum(force_r[:, r:], axis=0)
            shifted = np.vstack([np.zeros((1, r)), v[:-1]])              # v[k-1]
            return np.hstack([np.cumsum(force_r[:, :r] + h * shifted, axis=0), v])
        matrix_recursion(np.ascontiguousarray(self.Phi_r, dtype=float), force_r)
        return force_r

    @staticmethod
    def interleaved(Yz: np.ndarray) -> np.ndarray:
        """(p, 2 m) real Y with Re(Yz z) = Y @ z.view(float) for a complex z (re, im interleaved)."""
        return np.stack([Yz.real, -Yz.imag], axis=2).reshape(len(Yz), -1)

    @classmethod
    def evaluate(cls, out: Outputs, z: np.ndarray, x_r: np.ndarray, u: np.ndarray | None = None) -> np.ndarray:
        """(T, p) outputs along a trajectory (Z (T, m) complex, X_r (T, 2 r)); ``u`` (T, n_u): the inputs
        of the feedthrough. Many outputs: the state rows [z as (re, im) floats, x_r, u] are gathered
        once and multiplied once by the outputs' rows (no temporary of the outputs' size per term)."""
        feed = out.Yu.shape[1] > 0
        if len(out.Yz) <= z.shape[1]:           # few outputs: their products without the copy
            y = z.view(float) @ cls.interleaved(out.Yz).T + x_r @ out.Yr.T
            if feed:
                y += u @ out.Yu.T
            return y
        m2, r2 = 2 * z.shape[1], x_r.shape[1]
        state = np.empty((len(z), m2 + r2 + (out.Yu.shape[1] if feed else 0)))
        state[:, :m2], state[:, m2:m2 + r2] = z.view(float), x_r
        rows = [cls.interleaved(out.Yz), out.Yr]
        if feed:
            state[:, m2 + r2:] = u
            rows.append(out.Yu)
        return state @ np.hstack(rows).T


def _rigid_split(M: np.ndarray, K: np.ndarray, phi: np.ndarray, motions: np.ndarray) -> tuple:
    """(mass-normalised basis [rigid, elastic], rigid block's exact stiffness, rigid mask) from the exact
    rigid-body motions ``motions`` (n, 6: translations, rotations; model.linear.rigid_motions).

    The loaded K is unsymmetric (follower thrust), so the symmetrised problem's lowest modes are no
    rigid motions (0.3 Hz of follower stiffness) and its rigid block grew at 0.77 s⁻¹. The rigid
    motions R are the invariant subspace instead: M⁻¹ K R = R S with S = [[0, a]ₓ; 0 0]] (x'' = g θ,
    no moment), nilpotent; the elastic modes are the symmetrised ones made M-orthogonal to R, so that
    no rigid motion drives them through K. S's zero blocks are set to zero: a Jordan chain's
    eigenvalues move with the fourth root of an error, 1e-12 of round-off would be 1e-3 s⁻¹.
    """
    m = 0.5 * (M + M.T)
    low = np.linalg.cholesky(motions.T @ m @ motions)               # Rᵀ M R = L Lᵀ
    phi_r = np.linalg.solve(low, motions.T).T                        # R L⁻ᵀ: Rᵀ M R = I
    s = np.linalg.solve(motions.T @ m @ motions, motions.T @ K @ motions)   # M⁻¹ K R = R S (K R = M R S)
    s[:, :3], s[3:, :] = 0.0, 0.0
    k_exact = low.T @ s @ np.linalg.inv(low.T)
    order = np.argsort(np.abs(np.einsum("ij,ij->j", phi, (K + K.T) @ phi)))   # the six lowest: the rigid ones
    phi_e = phi[:, np.sort(order[motions.shape[1]:])]
    phi_e = phi_e - phi_r @ (phi_r.T @ (m @ phi_e))
    w, v = np.linalg.eigh(phi_e.T @ m @ phi_e)
    phi_e = phi_e @ (v / np.sqrt(w)) @ v.T
    rigid = np.r_[np.ones(motions.shape[1], bool), np.zeros(phi_e.shape[1], bool)]
    return np.hstack([phi_r, phi_e]), k_exact, rigid


@kernel("void(c16[::1], c16[:, ::1])")
def diagonal_recursion(ez, z):
    """In place: z[k] = ez z[k-1] + z[k] for k >= 1 (a diagonal system's trajectory from its inputs)."""
    for k in range(1, z.shape[0]):
        for i in range(z.shape[1]):
            z[k, i] += ez[i] * z[k - 1, i]


@kernel("void(f8[:, ::1], f8[:, ::1])")
def matrix_recursion(phi, x):
    """In place: x[k] = phi x[k-1] + x[k] for k >= 1."""
    n = phi.shape[0]
    for k in range(1, x.shape[0]):
        for a in range(n):
            acc = 0.0
            for b in range(n):
                acc += phi[a, b] * x[k - 1, b]
            x[k, a] += acc
