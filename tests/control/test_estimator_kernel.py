"""The estimator's compiled update kernels (control/laws/estimator/kernel.py) against numpy written out
from the equations of control/laws/estimator/load_estimator.py. (The block read is held to the single-step loop
in tests/control/test_block_steps.py.)"""
import numpy as np

from davi.control.laws.estimator.kernel import normal_equations, relaxed_command, tonal_commands


def test_normal_equations_are_the_regularised_least_squares():
    rng = np.random.default_rng(3)
    n, N = 9, 40
    rows = rng.normal(size=(N, n + 2))
    lam0 = rng.normal(size=(n, n))
    lam0 = lam0 @ lam0.T
    beta0, theta = rng.normal(size=n), rng.normal(size=n)
    decay, reg = 0.93, 1e-2
    lam, beta, work, target = lam0.copy(), beta0.copy(), np.zeros((n, n)), np.zeros(n)
    rho, solved = normal_equations(rows, lam, beta, theta, decay, reg, work, target)
    H, y = rows[:, :n], rows[:, n + 1] - rows[:, n]            # regressors; error less the command's response
    lam_ref, beta_ref = decay * lam0 + H.T @ H, decay * beta0 + H.T @ y
    rho_ref = reg * np.trace(lam_ref) / n
    np.testing.assert_allclose(lam, lam_ref, rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(beta, beta_ref, rtol=1e-13, atol=1e-12)
    assert solved and np.isclose(rho, rho_ref, rtol=1e-14)
    x = np.linalg.solve(lam_ref + rho_ref * np.eye(n), beta_ref + rho_ref * theta)
    np.testing.assert_allclose(target, x, rtol=1e-10, atol=1e-12)


def test_normal_equations_say_when_the_matrix_is_not_positive_definite():
    n = 4
    lam = -np.eye(n)                                           # negative definite: no Cholesky factor
    rows = np.zeros((3, n + 2))
    rho, solved = normal_equations(rows, lam, np.zeros(n), np.zeros(n), 1.0, 0.0, np.zeros((n, n)), np.zeros(n))
    assert not solved


def test_relaxed_command_and_tonal_commands():
    rng = np.random.default_rng(4)
    H, n, R = 2, 6, 4
    theta, target = rng.normal(size=2 * n * H), rng.normal(size=2 * n * H)
    scale = rng.uniform(0.5, 2.0, size=2 * n * H)
    maps = rng.normal(size=(H, R, n)) + 1j * rng.normal(size=(H, R, n))
    Y = np.zeros((H, R), dtype=complex)
    relaxed = theta + 0.3 * (target - theta)
    big, top = relaxed_command(theta, target, 0.3, scale, n, maps, Y)
    np.testing.assert_allclose(theta, relaxed, rtol=1e-15)
    th = (relaxed * scale).reshape(H, 2, n)
    F = th[:, 0] + 1j * th[:, 1]
    np.testing.assert_allclose(Y, np.einsum("hri,hi->hr", maps, F), rtol=1e-13)
    assert np.isclose(big, np.abs(F).max()) and np.isclose(top, np.abs(Y).max())
    phases, h = rng.uniform(0, 20, size=7), np.array([1.0, 2.0])
    YY = np.stack([Y, 0.5j * Y])
    out = np.empty((2, 7, R))
    tonal_commands(phases, h, YY, out)
    ref = (YY[:, None] * np.exp(1j * np.outer(phases, h))[None, :, :, None]).real.sum(axis=2)
    np.testing.assert_allclose(out, ref, rtol=1e-12, atol=1e-12)


def test_relaxed_command_passes_a_nan_on():
    """A non-finite estimate must reach the divergence check, not vanish in a max()."""
    n, R = 2, 3
    theta, target = np.zeros(2 * n), np.array([np.nan, 0.0, 0.0, 0.0])
    Y = np.zeros((1, R), dtype=complex)
    big, top = relaxed_command(theta, target, 0.5, np.ones(2 * n), n, np.ones((1, R, n), dtype=complex), Y)
    assert np.isnan(big) and np.isnan(top)
