"""Optimal harmonic control bound: algebraic cross-checks (no Exudyn).

Tolerances: the stacked least-squares solution and the closed-form normal
equations are two independent computations of the same quantity in double
precision on well-conditioned random plants, so they agree to ~1e-12; 1e-9
relative leaves room for the condition number (< 1e3 here).
"""
import numpy as np
import pytest

from davi.control import (
    amplitudes_to_weights,
    harmonic_cost,
    optimal_harmonic_control,
    weights_to_amplitudes,
)


def plant(E, R, seed=1):
    rng = np.random.default_rng(seed)
    G = rng.normal(size=(E, R)) + 1j * rng.normal(size=(E, R))
    d = rng.normal(size=E) + 1j * rng.normal(size=E)
    return G, d


@pytest.mark.parametrize("beta", [0.0, 0.3, 5.0])
def test_matches_closed_form_and_design_jmin(beta):
    G, d = plant(8, 4)
    q = np.linspace(0.5, 3.0, 8)
    Q = np.diag(q)
    res = optimal_harmonic_control(G, d, sensor_weights=q, effort_weight=beta)
    A = G.conj().T @ Q @ G + beta * np.eye(4)
    u_ref = -np.linalg.solve(A, G.conj().T @ Q @ d)
    np.testing.assert_allclose(res.u, u_ref, rtol=1e-9)
    np.testing.assert_allclose(res.residual, d + G @ res.u, rtol=1e-12)
    # Elliott's closed form of the minimum: J_min = d^H [Q - Q G (G^H Q G + beta I)^-1 G^H Q] d
    j_closed = (d.conj() @ (Q - Q @ G @ np.linalg.solve(A, G.conj().T @ Q)) @ d).real
    assert res.j_min == pytest.approx(j_closed, rel=1e-9)
    assert res.j_min == pytest.approx(harmonic_cost(G, d, res.u, q, beta), rel=1e-12)
    # Normal equations (stationarity): G^H Q e + beta u = 0.
    grad = G.conj().T @ (q * res.residual) + beta * res.u
    assert np.max(np.abs(grad)) < 1e-9 * np.max(np.abs(G.conj().T @ (q * d)))


def test_is_a_minimum():
    G, d = plant(6, 3, seed=2)
    res = optimal_harmonic_control(G, d, effort_weight=0.1)
    rng = np.random.default_rng(3)
    for _ in range(50):
        du = 1e-2 * (rng.normal(size=3) + 1j * rng.normal(size=3))
        assert harmonic_cost(G, d, res.u + du, effort_weight=0.1) > res.j_min


def test_square_plant_cancels_and_dbs():
    G, d = plant(4, 4, seed=4)
    res = optimal_harmonic_control(G, d)
    assert np.max(np.abs(res.residual)) < 1e-10 * np.max(np.abs(d))
    assert np.all(res.attenuation_db < -150.0)
    # dB definitions on an overdetermined case
    G, d = plant(8, 2, seed=5)
    res = optimal_harmonic_control(G, d)
    np.testing.assert_allclose(
        res.attenuation_db, 20 * np.log10(np.abs(res.residual) / np.abs(d)), rtol=1e-12)
    assert res.total_attenuation_db == pytest.approx(
        10 * np.log10(res.j_error / res.j_disturbance), rel=1e-12)
    assert res.j_disturbance == pytest.approx(np.sum(np.abs(d) ** 2), rel=1e-12)


def test_underdetermined_gives_minimum_norm():
    G, d = plant(2, 4, seed=6)
    res = optimal_harmonic_control(G, d)
    np.testing.assert_allclose(res.u, -np.linalg.pinv(G) @ d, rtol=1e-9)
    assert np.max(np.abs(res.residual)) < 1e-10


def test_sensor_weights_honoured_and_large_beta():
    G, d = plant(8, 2, seed=7)
    q = np.ones(8)
    q_heavy = q.copy()
    q_heavy[0] = 100.0
    r1 = optimal_harmonic_control(G, d, sensor_weights=q)
    r2 = optimal_harmonic_control(G, d, sensor_weights=q_heavy)
    assert r2.attenuation_db[0] < r1.attenuation_db[0] - 6.0
    big = optimal_harmonic_control(G, d, effort_weight=1e12)
    assert np.max(np.abs(big.u)) < 1e-10
    np.testing.assert_allclose(big.residual, d, rtol=1e-9)


def test_result_is_frozen():
    G, d = plant(3, 2)
    res = optimal_harmonic_control(G, d)
    with pytest.raises(Exception):
        res.j_min = 0.0
    with pytest.raises(ValueError):
        res.u[0] = 0.0


def test_weight_amplitude_conversion():
    w = np.array([[1.0, 2.0], [-0.5, 0.25]])
    Y = weights_to_amplitudes(w)
    np.testing.assert_array_equal(Y, [1 - 2j, -0.5 - 0.25j])
    np.testing.assert_array_equal(amplitudes_to_weights(Y), w)
    phi = np.linspace(0, 7, 50)
    y_time = w[:, :1] * np.cos(phi) + w[:, 1:] * np.sin(phi)
    np.testing.assert_allclose(y_time, (Y[:, None] * np.exp(1j * phi)).real, atol=1e-14)


@pytest.mark.parametrize("kwargs, match", [
    (dict(G=np.ones(3), d=np.ones(3)), "G must be a 2-D"),
    (dict(G=np.ones((3, 2)), d=np.ones(2)), r"d must have shape \(3,\)"),
    (dict(G=np.ones((3, 2)), d=np.ones(3), sensor_weights=[1, 1]), r"sensor_weights must have shape \(3,\)"),
    (dict(G=np.ones((3, 2)), d=np.ones(3), sensor_weights=[1, -1, 1]), ">= 0"),
    (dict(G=np.ones((3, 2)), d=np.ones(3), effort_weight=-1.0), "effort_weight"),
    (dict(G=np.full((3, 2), np.nan), d=np.ones(3)), "finite"),
])
def test_bad_inputs(kwargs, match):
    with pytest.raises(ValueError, match=match):
        optimal_harmonic_control(**kwargs)
    with pytest.raises(ValueError):
        weights_to_amplitudes(np.ones((3, 3)))


# --- several harmonics under a joint actuator limit ----------------------------------------------
def two_harmonic_problem(E=6, R=3, seed=4):
    rng = np.random.default_rng(seed)
    G = rng.normal(size=(2, E, R)) + 1j * rng.normal(size=(2, E, R))
    d = 10 * (rng.normal(size=(2, E)) + 1j * rng.normal(size=(2, E)))
    return G, d


def test_constrained_optimum_against_a_general_solver():
    """Joint limit sum_h |u_hr| <= L active. Two independent checks of the projected-gradient solution:
    (1) the KKT conditions of the convex problem (sufficient): per actuator one multiplier lambda_r >= 0
    with grad_hr = -lambda_r u_hr / |u_hr| where u_hr != 0 and |grad_hr| <= lambda_r where u_hr = 0;
    (2) scipy's SLSQP on a smooth real form (s_hr >= |u_hr|, sum_h s_hr <= L), cost scaled to ~1:
    measured 2e-10 relative above our cost, 2e-8 N over the limit; 1e-6 and 1e-4 used."""
    from scipy.optimize import minimize
    from davi.control.harmonic_optimum import constrained_harmonic_control
    G, d = two_harmonic_problem()
    q, beta = np.array([1.0, 2, 1, 1, 0.5, 1]), np.array([0.1, 0.3])
    free = constrained_harmonic_control(G, d, None, q, beta)
    L = 0.5 * np.abs(free).sum(axis=0).min()               # binding on every actuator
    u = constrained_harmonic_control(G, d, L, q, beta)
    H, E, R = G.shape
    assert np.allclose(np.abs(u).sum(axis=0), L, rtol=1e-9)
    grad = np.einsum("hek,e,he->hk", G.conj(), q, d + np.einsum("hek,hk->he", G, u)) + beta[:, None] * u
    for r in range(R):
        on = np.abs(u[:, r]) > 1e-9 * L
        lam = -(grad[on, r] * u[on, r].conj() / np.abs(u[on, r])).real
        assert np.all(lam > 0) and np.allclose(lam, lam[0], rtol=1e-6)
        assert np.allclose(grad[on, r], -lam[0] * u[on, r] / np.abs(u[on, r]), rtol=1e-6, atol=1e-9)
        assert np.all(np.abs(grad[~on, r]) <= lam[0] * (1 + 1e-9))
    n = H * R

    def unpack(x):                     # x = [Re u, Im u, s]
        return (x[:n] + 1j * x[n:2 * n]).reshape(H, R)

    def cost(x):
        v = unpack(x)
        return sum(harmonic_cost(G[h], d[h], v[h], q, beta[h]) for h in range(H))

    cons = [{"type": "ineq", "fun": lambda x: x[2 * n:] ** 2 - np.abs(unpack(x).ravel()) ** 2},
            {"type": "ineq", "fun": lambda x: x[2 * n:]},
            {"type": "ineq", "fun": lambda x: L - x[2 * n:].reshape(H, R).sum(axis=0)}]
    start = 0.4 * free * L / np.abs(free).sum(axis=0)       # feasible
    x0 = np.concatenate([start.ravel().real, start.ravel().imag, np.abs(start).ravel() * 1.01])
    ours = cost(np.concatenate([u.ravel().real, u.ravel().imag]))
    ref = minimize(lambda x: cost(x) / ours, x0, constraints=cons, method="SLSQP",     # scaled to ~1
                   options={"ftol": 1e-14, "maxiter": 2000})
    assert ref.success, ref.message
    assert abs(ref.fun * ours - ours) < 1e-6 * ours
    assert np.allclose(u, unpack(ref.x), rtol=0, atol=1e-4 * np.abs(u).max())


def test_constrained_optimum_reduces_to_known_cases():
    from davi.control.harmonic_optimum import constrained_harmonic_control
    G, d = two_harmonic_problem()
    # inactive limit: each harmonic's own unconstrained optimum
    u = constrained_harmonic_control(G, d, 1e9)
    for h in range(2):
        assert np.allclose(u[h], optimal_harmonic_control(G[h], d[h]).u)
    # one actuator, one harmonic: the cost is isotropic in u, so the optimum is the projection onto the circle
    g, dd = G[:1, :, :1], d[:1]
    free = optimal_harmonic_control(g[0], dd[0]).u
    u = constrained_harmonic_control(g, dd, 0.3 * abs(free[0]))
    assert u[0, 0] == pytest.approx(0.3 * free[0], rel=1e-8)


def test_amplitude_sum_projection_is_the_weighted_nearest_point():
    """Against a brute-force search over the magnitudes (directions kept) on a fine grid."""
    from davi.control.laws.fxlms.harmonics import project_amplitude_sum
    Y = np.array([[3 + 4j, 1.0, 0.1], [1j, 2.0, 0.1]])
    w = np.array([1.0, 4.0])
    P = project_amplitude_sum(Y, 2.0, w)
    assert np.allclose(np.abs(P).sum(axis=0), [2.0, 2.0, 0.2])
    assert np.allclose(P[:, 2], Y[:, 2])                               # inside: unchanged
    for r in range(2):
        m = np.abs(Y[:, r])
        a = np.linspace(0, 2.0, 200001)
        cost = w[0] * (a - m[0]) ** 2 + w[1] * (2.0 - a - m[1]) ** 2
        best = a[np.argmin(np.where(2.0 - a >= 0, cost, np.inf))]
        assert abs(P[0, r]) == pytest.approx(best, abs=2e-5)
    assert np.allclose(np.angle(P[0, 0]), np.angle(Y[0, 0]))


def test_batched_optimum_is_each_problem_s_own():
    """optimal_amplitudes solves its problems together: each one's optimal_harmonic_control (lstsq),
    with sensor and effort weights, zero effort and an underdetermined plant among them."""
    from davi.control.harmonic_optimum import optimal_amplitudes
    rng = np.random.default_rng(7)
    for E in (6, 2):                             # more sensors than actuators, and fewer
        G = rng.normal(size=(9, E, 4)) + 1j * rng.normal(size=(9, E, 4))
        d = rng.normal(size=(9, E)) + 1j * rng.normal(size=(9, E))
        q = rng.uniform(0.5, 2.0, E)
        beta = np.where(np.arange(9) % 3 == 0, 0.0, rng.uniform(0.01, 1.0, 9))
        u = optimal_amplitudes(G, d, q, beta)
        for t in range(9):
            one = optimal_harmonic_control(G[t], d[t], q, beta[t]).u
            np.testing.assert_allclose(u[t], one, rtol=1e-10, atol=1e-12 * np.abs(one).max())
