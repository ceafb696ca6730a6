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


DIFFERENTIATION_STEP = 1e-5    # m or rad: the numerical Jacobian's step (Exudyn's default, 1e-9 for small
                               # coordinates, resolves round-off of 1e10 N/m joints at a displaced state:
                               # ~1e4 N/m of noise; 1e-5 brings it below 1 N/m, truncation stays < 1e-6)


LOAD_STEP = 1e-6               # m or rad: central-difference step of the load stiffness


def linearized_system(mbs, exu, loads=()) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M, K, D) about the Initial configuration (the equilibrium after :func:`solve_static`).

    Exudyn's ``ComputeLinearizedSystem`` differentiates the bodies and connectors only (measured: a
    follower and a fixed thrust give the same K), so the stiffness of the ``loads`` (load indices
    whose vectors depend on the state: the follower thrust, gravity on the rotating FFRF frame) is
    added as central differences of the generalized load forces, K_load = -dQ_load/dq.
    """
    st = exu.SimulationSettings()
    nd = st.staticSolver.newton.numericalDifferentiation
    nd.relativeEpsilon = DIFFERENTIATION_STEP
    nd.minimumCoordinateSize = 1.0
    m, k, d = (np.asarray(x) for x in mbs.ComputeLinearizedSystem(st))
    if loads:
        k = k + load_stiffness(mbs, exu, loads)
    return m, k, d


def load_stiffness(mbs, exu, loads) -> np.ndarray:
    """(n, n) -d(generalized forces of ``loads``)/dq at the Initial configuration (central differences)."""
    quiet = exu.SimulationSettings()
    quiet.solution.file.write = False               # no solution file in the working folder
    solver = exu.MainSolverStatic()
    solver.InitializeSolver(mbs, quiet)
    sd, cur = mbs.systemData, exu.ConfigurationType.Current
    q0 = np.asarray(sd.GetODE2Coordinates(configuration=exu.ConfigurationType.Initial))
    vectors = [np.asarray(mbs.GetLoadParameter(i, "loadVector"), dtype=float) for i in loads]

    def rhs(q, on: bool) -> np.ndarray:
        for i, v in zip(loads, vectors):
            mbs.SetLoadParameter(i, "loadVector", (v if on else 0.0 * v).tolist())
        sd.SetODE2Coordinates(q.tolist(), configuration=cur)
        solver.ComputeODE2RHS(mbs)
        return np.asarray(solver.GetSystemResidual())[:len(q0)].copy()

    k = np.zeros((len(q0), len(q0)))
    try:
        for j in range(len(q0)):
            dq = np.zeros(len(q0))
            dq[j] = LOAD_STEP
            diff = (rhs(q0 + dq, True) - rhs(q0 - dq, True)) - (rhs(q0 + dq, False) - rhs(q0 - dq, False))
            k[:, j] = -diff / (2 * LOAD_STEP)
    finally:
        for i, v in zip(loads, vectors):
            mbs.SetLoadParameter(i, "loadVector", v.tolist())
        sd.SetODE2Coordinates(q0.tolist(), configuration=cur)
        solver.FinalizeSolver(mbs, quiet)
    return k
