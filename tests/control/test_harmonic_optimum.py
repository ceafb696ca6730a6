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
