"""Error-sensor placement: the set of E accelerometer channels that minimises the global RMS of the
force-limited optimal harmonic bound over the load case (numpy only, on precomputed responses).

At each of the run's time samples t_i (bΩ_i) the plant gives the disturbance d_c(t_i) and the
secondary path g_c(t_i) (1 x 4) of every candidate channel c, and the same for the global
accelerometers (every named point, three axes): D_g, G_g. For a set S the controller's optimum is

    u_i = argmin |d_S + G_S u|²   subject to |u_r| <= force_limit   (r = FR FL RR RL),

the minimum-norm one where E < 4 (the limit of (G_Sᴴ G_S + ε I)⁻¹ as ε -> 0, here ε = 1e-10 of
the trace), and the set's figure is the global change 100 (sqrt(Σ_i w_i |D_g + G_g u_i|² / Σ_i w_i |D_g|²) - 1)
(w_i: how many of the run's samples share that bΩ; a constant-speed case is one problem).
Only A = G_gᴴ G_g, b = G_gᴴ D_g and |D_g|² per time enter that sum, so a candidate costs a 4 x 4
solve per time sample. The search is greedy (add the best channel E times) with exchange
refinement (replace one member by the best outsider while that improves). Each step screens every
candidate with a feasible stand-in for the constrained optimum (the unconstrained one scaled down
to the force limit where it exceeds it: its figure bounds the exact one from above), then solves
the ``SHORTLIST`` best exactly (projected gradient) and keeps the best exact one; the figures
reported are exact. ``evaluations`` counts the sets screened and ``exact_evaluations`` those solved.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

RELATIVE_EPSILON = 1e-10
CHUNK = 256          # candidates evaluated together (memory: T x CHUNK x E x 4 complex)
SHORTLIST = 24       # screened sets solved exactly per search step


@dataclass
class PlacementProblem:
    d_c: np.ndarray          # (T, C) complex disturbance of each candidate channel
    g_c: np.ndarray          # (T, C, R) complex secondary path of each candidate
    a_g: np.ndarray          # (T, R, R) G_gᴴ G_g of the global accelerometers
    b_g: np.ndarray          # (T, R) G_gᴴ D_g
    c_g: np.ndarray          # (T,) |D_g|²
    force_limit: float | None
    weights: np.ndarray | None = None     # (T,) weight of each time sample (None: equal)
    evaluations: int = 0
    exact_evaluations: int = 0

    @property
    def candidates(self) -> int:
        return self.d_c.shape[1]

    def change_pct(self, sets: np.ndarray, exact: bool = True) -> np.ndarray:
        """Global change [%] of the bound for each row of ``sets`` (K, E) of candidate indices
        (``exact`` False: the screening stand-in, an upper bound of it)."""
        sets = np.atleast_2d(np.asarray(sets, dtype=int))
        if exact:
            self.exact_evaluations += len(sets)
        else:
            self.evaluations += len(sets)
        return np.concatenate([self._chunk(sets[i:i + CHUNK], exact) for i in range(0, len(sets), CHUNK)])

    def best(self, sets: np.ndarray) -> tuple[int, float]:
        """(row, exact figure) of the best of ``sets``: screened, then the shortlist solved exactly."""
        screen = self.change_pct(sets, exact=False)
        short = np.argsort(screen)[:SHORTLIST]
        exact = self.change_pct(sets[short])
        k = int(np.argmin(exact))
        return int(short[k]), float(exact[k])

    def optimum(self, members) -> np.ndarray:
        """(T, R) optimal amplitudes of one set."""
        return self._amplitudes(np.atleast_2d(np.asarray(members, dtype=int)))[:, 0]

    def _amplitudes(self, sets: np.ndarray, exact: bool = True) -> np.ndarray:
        g = self.g_c[:, sets]                                   # (T, K, E, R)
        d = self.d_c[:, sets]                                   # (T, K, E)
        gh = np.conj(np.swapaxes(g, -1, -2))
        a = gh @ g
        eps = RELATIVE_EPSILON * np.trace(a, axis1=-2, axis2=-1).real[..., None, None] * np.eye(a.shape[-1])
        u = -np.linalg.solve(a + eps, (gh @ d[..., None]))[..., 0]     # (T, K, R)
        if self.force_limit is not None:
            peak = np.abs(u).max(axis=-1)
            bad = peak > self.force_limit
            if bad.any() and not exact:
                return u * np.minimum(1.0, self.force_limit / np.maximum(peak, 1e-300))[..., None]
            if bad.any():
                from davi.control.harmonic_optimum import constrained_harmonic_control
                u[bad] = constrained_harmonic_control(g[bad][:, None], d[bad][:, None], self.force_limit)[:, 0]
        return u

    def _chunk(self, sets: np.ndarray, exact: bool) -> np.ndarray:
        u = self._amplitudes(sets, exact)
        quad = np.einsum("tkr,trs,tks->tk", u.conj(), self.a_g, u).real
        cross = 2.0 * np.einsum("tkr,tr->tk", u.conj(), self.b_g).real
        w = np.ones(len(self.c_g)) if self.weights is None else self.weights
        ms = w @ (self.c_g[:, None] + cross + quad)
        return 100.0 * (np.sqrt(np.maximum(ms, 0.0) / (w @ self.c_g)) - 1.0)


def greedy_exchange(problem: PlacementProblem, count: int, max_passes: int = 4, starts=()) -> tuple[list[int], float, dict]:
    """(chosen candidate indices, their exact change [%], search log) of the greedy + exchange search;
    the exchange starts from the best of the greedy set and the sets ``starts`` (e.g. the best set of
    a smaller candidate list: the named points among the mesh nodes)."""
    C = problem.candidates
    chosen: list[int] = []
    history = []
    for _ in range(count):
        rest = np.setdiff1d(np.arange(C), chosen)
        sets = np.column_stack([np.tile(chosen, (len(rest), 1)), rest]) if chosen else rest[:, None]
        k, value = problem.best(sets)
        chosen.append(int(rest[k]))
        history.append(value)
    best = float(history[-1])
    started = "greedy"
    for i, start in enumerate(starts):
        value = float(problem.change_pct([list(start)])[0])
        if value < best - 1e-6:
            chosen, best, started = [int(c) for c in start], value, f"start {i}"
    exchanges = 0
    for _ in range(max_passes):
        improved = False
        for pos in range(count):
            rest = np.setdiff1d(np.arange(C), chosen)
            sets = np.tile(chosen, (len(rest), 1))
            sets[:, pos] = rest
            k, value = problem.best(sets)
            if value < best - 1e-6:
                chosen[pos], best, improved = int(rest[k]), value, True
                exchanges += 1
        if not improved:
            break
    return chosen, best, {"greedy_change_pct": history, "exchange_from": started, "exchanges": exchanges,
                          "evaluations": problem.evaluations,
                          "exact_evaluations": problem.exact_evaluations}
