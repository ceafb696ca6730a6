"""The passive loaded plant is bounded: rigid-body motions exact, no growing mode, a long run stays level (coarse)."""
from __future__ import annotations

import numpy as np


def _nonlinear_rigid_action(plant, r: np.ndarray, eps: float = 1e-5) -> np.ndarray:
    """(n, 6): -dQ/dq of Exudyn's whole residual along the six rigid motions ``r`` (central differences)."""
    mbs, exu = plant.mbs, plant.exu
    st = exu.SimulationSettings()
    st.solution.file.write = False
    solver = exu.MainSolverStatic()
    solver.InitializeSolver(mbs, st)
    sd, cur = mbs.systemData, exu.ConfigurationType.Current
    q0 = np.asarray(plant.equilibrium.q0)

    def rhs(q):
        sd.SetODE2Coordinates(q.tolist(), configuration=cur)
        solver.ComputeODE2RHS(mbs)
        return np.asarray(solver.GetSystemResidual())[:len(q0)].copy()
    try:
        return np.column_stack([-(rhs(q0 + eps * c) - rhs(q0 - eps * c)) / (2 * eps) for c in r.T])
    finally:
        sd.SetODE2Coordinates(q0.tolist(), configuration=cur)
        solver.FinalizeSolver(mbs, st)


def test_rigid_rotation_about_the_centre_of_mass_gives_no_moment(coarse_plant):
    """K applied to the six rigid motions about the centre of mass: the moment rows vanish (thrust through
    the centre of mass, uniform gravity) and the force rows are the tilted thrust, x'' = g θ; both for the
    differentiated residual before any correction and for the linear plant."""
    from davi.model.equilibrium import at_rest, current_center_of_mass, fuselage_com_map
    from davi.model.linear import linearize, rigid_motions
    from davi.model.static_solve import linearized_system
    plant = coarse_plant
    at_rest(plant.mbs, plant.exu, plant.equilibrium.q0)
    r = rigid_motions(plant, current_center_of_mass(plant, fuselage_com_map(plant)))
    m, k_raw, _ = linearized_system(plant.mbs, plant.exu)
    lp = linearize(plant)
    thrust = plant.equilibrium.thrust_n
    inertia = np.diag(r.T @ m @ r)[3:]
    for kr in (k_raw @ r, lp.K @ r, _nonlinear_rigid_action(plant, r)):
        rr = r.T @ kr
        assert np.abs(rr[3:, :]).max() < 1e-4 * thrust          # moments [N m/rad, N m/m]: none
        assert np.abs(rr[:3, :3]).max() < 1e-4 * thrust          # a translation changes no force
        np.testing.assert_allclose(abs(rr[0, 4]), thrust, rtol=0.01)   # pitch tilts the thrust: W per rad
    # the mass centre is where the rotations pivot: no inertia coupling of translation and rotation
    assert np.abs((r.T @ m @ r)[:3, 3:]).max() < 1e-6 * inertia.min()


def test_rigid_body_eigenvalues_do_not_grow(coarse_linear):
    """The six rigid-body modes (x'' = g θ, a nilpotent block) and every elastic mode: Re λ <= 1e-3 1/s."""
    from davi.model.modes import eigen
    from davi.model.state_space import ModalSystem
    lp = coarse_linear
    s = ModalSystem(lp.M, lp.K, lp.D, 1e-3, lp.rigid)
    assert s.r == 6
    rigid = np.linalg.eigvals(s.A_r)
    assert np.abs(rigid).max() <= 1e-3
    assert np.abs(np.linalg.matrix_power(s.A_r, 4)).max() == 0.0      # nilpotent: θ -> θ' -> x -> x'
    assert s.lam.real.max() < 0.0
    assert eigen(lp).growth_rate_per_s <= 1e-3


def test_passive_linear_run_of_120_s_stays_bounded(coarse_plant, coarse_linear):
    """A passive 17 Hz tone for 120 s on the linear engine: the accelerations stay at their level (the
    rigid drift is reported, not bounded)."""
    from davi.model.checks import tone_run
    from davi.model.engine_linear import LinearEngine
    from davi.model.linear_model import LinearModel
    model = LinearModel.of_plant(coarse_plant, coarse_linear)
    res = tone_run(coarse_plant, 17.0, duration=120.0, engine="linear",
                   linear_model=LinearEngine(coarse_linear, coarse_plant.scenario.solver.step_size,
                                             model.rotation_index))
    assert res.meta["status"] == "completed"
    t, acc = res.time, res.sensor_acc
    rms = [float(np.sqrt(np.mean(acc[(t > a) & (t <= a + 5.0)] ** 2))) for a in (5.0, 55.0, 115.0)]
    assert np.all(np.isfinite(acc))
    assert max(rms) < 1.05 * min(rms), rms
    frame = coarse_plant.mbs.GetNodeODE2Index(coarse_plant.fuselage.node_rigid)
    tilt = np.abs(res.q[:, frame + 3:frame + 6] - coarse_plant.equilibrium.q0[frame + 3:frame + 6]).max()
    print(f"rigid drift over 120 s: attitude {tilt:.2e} rad; acceleration rms {rms}")
