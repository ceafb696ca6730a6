"""Exact discretisation (model/state_space.py) against closed-form responses; no Exudyn needed."""
import numpy as np
import pytest

from davi.model.state_space import ModalSystem, discretize, phi_functions

M, K, C = 2.0, 8.0e4, 40.0          # kg, N/m, N s/m: 31.8 Hz, zeta = 0.05
H = 5e-4


def sdof_step(t, force):
    """x(t) of m x'' + c x' + k x = F (constant from t = 0), from rest."""
    wn = np.sqrt(K / M)
    zeta = C / (2 * np.sqrt(K * M))
    wd = wn * np.sqrt(1 - zeta ** 2)
    return force / K * (1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta ** 2) * np.sin(wd * t)))


def sdof_ramp(t, rate):
    """x(t) for F = rate * t from rest: particular (rate/k) t - rate c/k², plus the free transient."""
    wn = np.sqrt(K / M)
    sigma = C / (2 * M)
    wd = np.sqrt(wn ** 2 - sigma ** 2)
    a = rate * C / K ** 2
    b = (sigma * a - rate / K) / wd
    return rate / K * t - a + np.exp(-sigma * t) * (a * np.cos(wd * t) + b * np.sin(wd * t))


def state_matrices():
    return np.array([[0.0, 1.0], [-K / M, -C / M]]), np.array([[0.0], [1.0 / M]])


def test_zoh_step_response_is_exact():
    """A constant force is exactly a zero-order-held input: x_k must equal the analytic step response."""
    A, B = state_matrices()
    phi, g0, g1 = discretize(A, B, H, "zoh")
    assert np.all(g0 == 0.0)
    x, xs = np.zeros(2), []
    for _ in range(400):                  # 0.2 s, six periods
        x = phi @ x + g1[:, 0] * 100.0
        xs.append(x[0])
    t = H * np.arange(1, 401)
    want = sdof_step(t, 100.0)
    assert np.max(np.abs(np.array(xs) - want)) < 1e-10 * np.abs(want).max()


def test_foh_ramp_response_is_exact_and_zoh_is_not():
    """A ramp is exactly first-order-held; a zero-order hold of the same samples lags by h/2."""
    A, B = state_matrices()
    rate = 1e4                                  # N/s
    t = H * np.arange(401)
    u = rate * t
    want = sdof_ramp(t, rate)
    for hold, tol in (("foh", 1e-9), ("zoh", None)):
        phi, g0, g1 = discretize(A, B, H, hold)
        x, xs = np.zeros(2), [0.0]
        for k in range(400):
            x = phi @ x + g0[:, 0] * u[k] + g1[:, 0] * u[k + 1]
            xs.append(x[0])
        err = np.max(np.abs(np.array(xs) - want)) / np.abs(want).max()
        if tol is not None:
            assert err < tol, hold
        else:
            assert err > 1e-4, "zoh is not exact for a ramp: the test would not see a wrong hold"


def test_modal_form_matches_the_analytic_sdof_for_both_holds():
    """ModalSystem (diagonal, φ-functions) on the single DOF: the same exact responses."""
    sys1 = ModalSystem(np.array([[M]]), np.array([[K]]), np.array([[C]]), H)
    assert sys1.r == 0 and sys1.m == 1
    t = H * np.arange(401)
    q_out = sys1.outputs(Cq=np.eye(1))
    for hold, u, want in (("zoh", np.full(401, 100.0), sdof_step(t, 100.0)),
                          ("foh", 1e4 * t, sdof_ramp(t, 1e4))):
        d = sys1.inputs(np.array([[1.0]]), hold)
        if hold == "zoh":
            u = u.copy()
            u[0] = 0.0                       # the force of step k is u[k + 1]; u[0] acts on nothing
        z, x_r = sys1.trajectory([(d, u[:, None])])
        x = sys1.evaluate(q_out, z, x_r)[:, 0]
        assert np.max(np.abs(x - want)) < 1e-9 * np.abs(want).max(), hold


def test_phi_functions_series_and_closed_form_agree():
    x = np.array([1e-4, -2e-4 + 3e-4j, 2e-3, -0.5 + 40j])
    p1, p2 = phi_functions(x)
    assert np.allclose(p1, np.expm1(x) / x, rtol=1e-10)
    assert np.allclose(p2[2:], (np.expm1(x[2:]) - x[2:]) / x[2:] ** 2, rtol=1e-9)
    assert np.allclose(p2[:2], 0.5 + x[:2] / 6 + x[:2] ** 2 / 24, rtol=1e-12)


@pytest.mark.parametrize("hold", ["zoh", "foh"])
def test_free_body_split_matches_the_dense_exact_system(hold):
    """Two masses on a spring, free in space (one rigid-body mode): the rigid/elastic modal split
    against the dense matrix exponential of the whole system, positions and accelerations."""
    m = np.diag([3.0, 1.0])
    k = 5e4 * np.array([[1.0, -1.0], [-1.0, 1.0]])
    d = 2e-4 * k
    b = np.array([[1.0], [0.0]])
    s = ModalSystem(m, k, d, H)
    assert s.r == 1 and s.free
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(m, k), -np.linalg.solve(m, d)]])
    Bs = np.vstack([np.zeros((2, 1)), np.linalg.solve(m, b)])
    phi, g0, g1 = discretize(A, Bs, H, hold)
    rng = np.random.default_rng(1)
    u = np.cumsum(rng.normal(size=300)) * 10.0
    x, q_dense = np.zeros(4), [np.zeros(2)]
    for j in range(299):
        x = phi @ x + g0[:, 0] * u[j] + g1[:, 0] * u[j + 1]
        q_dense.append(x[:2])
    q_dense = np.array(q_dense)
    z, x_r = s.trajectory([(s.inputs(b, hold), u[:, None])])
    q = s.evaluate(s.outputs(Cq=np.eye(2)), z, x_r)
    assert np.max(np.abs(q - q_dense)) < 1e-9 * np.abs(q_dense).max()
    qdd = s.evaluate(s.outputs(Ca=np.eye(2), B=b), z, x_r, u[:, None])
    qd = s.evaluate(s.outputs(Cv=np.eye(2)), z, x_r)
    want = np.linalg.solve(m, b @ u[None, :] - d @ qd.T - k @ q.T).T
    assert np.max(np.abs(qdd - want)) < 1e-8 * np.abs(want).max()


def test_modal_system_from_the_cache_is_the_decomposed_one(tmp_path, monkeypatch):
    """The modal form kept in the on-disk cache steps as the one decomposed here, to the bit: the same
    arrays, inputs and trajectories; the second time it is read back, not decomposed again (a cache
    of its own: a kept session cache may hold the entry already)."""
    monkeypatch.setenv("DAVI_CACHE", str(tmp_path))
    m = np.diag([3.0, 1.0, 2.0])
    k = 4e4 * np.array([[1.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]])
    k[0, 0] += 7.0e-2                           # a weak restraint: a rigid-body mode that is not free
    d = 3e-4 * k
    b = np.array([[1.0], [0.0], [-0.5]])
    direct = ModalSystem(m, k, d, H)
    stored = ModalSystem.cached(m, k, d, H)                  # decomposed, then written
    assert len(list(tmp_path.glob("modal-system-*.npz"))) == 1
    monkeypatch.setattr(ModalSystem, "__init__", lambda *a: pytest.fail("decomposed again"))
    read = ModalSystem.cached(m, k, d, H)
    assert direct.r == read.r == 1 and direct.free == read.free and not read.free
    for name in ModalSystem._ARRAYS + ModalSystem._SCALARS:
        for other in (stored, read):
            assert np.array_equal(getattr(other, name), getattr(direct, name)), name
    u = np.random.default_rng(3).normal(size=(200, 1)) * 50.0
    for hold in ("zoh", "foh"):
        z0, x0 = direct.trajectory([(direct.inputs(b, hold), u)])
        z1, x1 = read.trajectory([(read.inputs(b, hold), u)])
        assert np.array_equal(z0, z1) and np.array_equal(x0, x1)
