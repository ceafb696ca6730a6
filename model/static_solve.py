"""Exudyn's static solver with the settings this model needs, and a clear error when it fails."""
from __future__ import annotations

import time

import numpy as np

from .params_base import ParameterError

LOAD_STEPS = 4                 # the loads (all of them, Exudyn's useLoadFactor) rise in four equal steps
RELATIVE_TOLERANCE = 1e-13
ABSOLUTE_TOLERANCE = 1e-3      # N (generalized force): 1e-8 of the ~1e5 N preloads, above round-off (1e10 N/m joints)


class EquilibriumError(ParameterError):
    """The static solve did not converge; the message gives load factor, residual and iterations.
    Reported like bad input (exit 2, message only): the parameters or the load factor admit no equilibrium."""


def solve_static(mbs, exu, load_factor: float, label: str = "plant") -> dict:
    """Solve the static equilibrium of ``mbs`` under its current loads; the result becomes the
    Current and the Initial configuration. Returns {"iterations", "residual", "time_s"}.

    Raises :class:`EquilibriumError` (no traceback needed) when Newton does not converge.
    """
    st = exu.SimulationSettings()
    ss = st.staticSolver
    ss.numberOfLoadSteps = LOAD_STEPS
    ss.verboseMode = 0
    ss.newton.relativeTolerance = RELATIVE_TOLERANCE
    ss.newton.absoluteTolerance = ABSOLUTE_TOLERANCE
    ss.newton.maxIterations = 30
    ss.stabilizerODE2term = 0.0
    st.solution.file.write = False
    st.solution.sensors.writePeriod = 1e9
    st.show.statistics = False
    st.show.computationTime = False
    t0 = time.perf_counter()
    failure = None
    try:
        ok = mbs.SolveStatic(st, updateInitialValues=True, showHints=False, showCausingItems=False)
    except Exception as exc:              # exu.SolverError, singular Jacobian, ...
        ok, failure = False, str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    solver = mbs.sys.get("staticSolver")
    iterations = int(solver.it.newtonStepsCount) if solver is not None else -1
    residual = float(solver.conv.residual) if solver is not None else float("nan")
    if not ok or not np.isfinite(residual):
        raise EquilibriumError(
            f"{label}: the static equilibrium at load factor n = {load_factor:g} did not converge "
            f"(residual {residual:.3g} after {iterations} Newton iterations" + (f"; Exudyn: {failure}" if failure else "")
            + "); lower --load-factor or check the suspension stiffnesses")
    return {"iterations": iterations, "residual": residual, "time_s": time.perf_counter() - t0}


JACOBIAN_STEP = 1e-6           # m or rad: central-difference step of the stiffness (truncation ~k r³ h² < 0.01 N/m
                               # for 1e10 N/m joints at 1 m; round-off ~1e10 N/m x 1e-15 m / h, a few N/m)


def linearized_system(mbs, exu) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M, K, D) about the Initial configuration (the equilibrium after :func:`solve_static`).

    M and D are Exudyn's (``ComputeLinearizedSystem``); K is -dQ/dq of Exudyn's whole ODE2 residual
    (bodies, connectors and every load, the follower thrust and gravity on the turning FFRF frame
    included) by central differences. Exudyn's own K is a forward difference (step 1e-5 here), whose
    truncation error on the 1e10 N/m joints, k r² h / 2 with lever r, is ~5e4 N m/rad: it broke the
    rigid-body invariance (a roll of the whole aircraft about its centre of mass gave a pitch moment
    of 8.5e4 N m/rad on coarse, a divergence at 0.21 s⁻¹), and it ignores the loads' stiffness.
    """
    m, _, d = (np.asarray(x) for x in mbs.ComputeLinearizedSystem(exu.SimulationSettings()))
    return m, residual_stiffness(mbs, exu), d


def residual_stiffness(mbs, exu) -> np.ndarray:
    """(n, n) -d(ODE2 residual)/dq at the Initial configuration, zero velocity (central differences)."""
    quiet = exu.SimulationSettings()
    quiet.solution.file.write = False               # no solution file in the working folder
    solver = exu.MainSolverStatic()
    solver.InitializeSolver(mbs, quiet)
    sd, cur = mbs.systemData, exu.ConfigurationType.Current
    q0 = np.asarray(sd.GetODE2Coordinates(configuration=exu.ConfigurationType.Initial))
    v0 = np.asarray(sd.GetODE2Coordinates_t(configuration=cur))

    def rhs(q) -> np.ndarray:
        sd.SetODE2Coordinates(q.tolist(), configuration=cur)
        solver.ComputeODE2RHS(mbs)
        return np.asarray(solver.GetSystemResidual())[:len(q0)].copy()

    k = np.zeros((len(q0), len(q0)))
    try:
        sd.SetODE2Coordinates_t(np.zeros(len(q0)).tolist(), configuration=cur)
        for j in range(len(q0)):
            dq = np.zeros(len(q0))
            dq[j] = JACOBIAN_STEP
            k[:, j] = -(rhs(q0 + dq) - rhs(q0 - dq)) / (2 * JACOBIAN_STEP)
    finally:
        sd.SetODE2Coordinates(q0.tolist(), configuration=cur)
        sd.SetODE2Coordinates_t(v0.tolist(), configuration=cur)
        solver.FinalizeSolver(mbs, quiet)
    return k
