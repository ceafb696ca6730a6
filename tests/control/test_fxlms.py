"""FXLMS controller on synthetic tonal plants (no Exudyn).

Plants: (a) quasi-static tonal plant, e_k = Re((D - S Y_k) e^{j phi_k}) with
Y_k the command amplitudes in force at sample k; (b) a real FIR secondary
path filtering the time signal y_k, whose frequency response at the tone is
the S the controller is given.  phi_k = omega k h, h = 1 ms, so a period has
a non-integer number N of samples (no aliasing of the 2-phi ripple).

Tolerances: weights are averaged over the last period (removing the 2-phi
ripple, of order mu_eff); they then sit within ~0.1 % of the averaged fixed
point, 1 % is used.  Attenuation: 0.5 dB (the issue's figure).  Convergence
times: factor 1.5 (the issue's figure); theory time constants: 30 % (the
averaged theory neglects O(mu) terms and the discrete count of periods).
"""
import numpy as np
import pytest

from davi.control import (
    ControllerDiverged,
    Fxlms,
    leak_effort_weight,
    mu_for_time_constant,
    fxlms_steady_state,
    optimal_harmonic_control,
)

H = 1e-3


def random_plant(E, R, seed=0, gain=1e-3):
    rng = np.random.default_rng(seed)
    S = gain * (rng.normal(size=(E, R)) + 1j * rng.normal(size=(E, R)))
    D = rng.normal(size=E) + 1j * rng.normal(size=E)
    return S, D


def run_tonal(ctrl, S, D, n_periods, f=17.0, s_hat=None):
    """Quasi-static plant. Returns (e (n, E), Y (n, R) complex, y (n, R), N)."""
    s_hat = S if s_hat is None else s_hat
    N = 1.0 / (f * H)
    n = int(round(n_periods * N))
    E, R = S.shape
    e_hist, Y_hist, y_hist = np.empty((n, E)), np.empty((n, R), complex), np.empty((n, R))
    for k in range(n):
        phi = 2 * np.pi * f * k * H
        Y = ctrl.amplitudes
        e = ((D - S @ Y) * np.exp(1j * phi)).real
        y_hist[k] = ctrl.step(phi, s_hat, e)
        e_hist[k], Y_hist[k] = e, Y
    return e_hist, Y_hist, y_hist, N


def last_period_mean(Y, N):
    return Y[-int(N):].mean(axis=0)


def time_attenuation_db(e_hist, D, q, N, n_periods=10):
    """10 log10 of Q-weighted mean square error over the last periods / of d."""
    ms = (e_hist[-int(n_periods * N):] ** 2).mean(axis=0)
    return 10 * np.log10(np.sum(q * ms) / np.sum(q * np.abs(D) ** 2 / 2))


def slowest_mu(S, q, tau_periods, N):
    """Plain mu giving the slowest mode of S^H Q S a time constant tau (averaged theory)."""
    lam = np.linalg.eigvalsh(S.conj().T @ (q[:, None] * S))
    return 2.0 / (tau_periods * lam.min() * N)


def assert_matches_steady_state(Y, ss, N, f=17.0, rtol=1e-4):
    """Simulated Y_k vs harmonic balance mean + ripple e^{-2j phi_k}, last 5 periods."""
    k = np.arange(len(Y))[-int(5 * N):]
    pred = ss.mean + ss.ripple * np.exp(-2j * 2 * np.pi * f * H * k)[:, None]
    assert np.max(np.abs(Y[k] - pred)) < rtol * np.linalg.norm(ss.mean)


@pytest.mark.parametrize("q", [np.ones(8), np.array([20.0, 1, 1, 1, 1, 1, 1, 0.2])])
@pytest.mark.parametrize("normalized", [False, True])
def test_converges_to_optimum_overdetermined(q, normalized):
    """E = 8 > R = 4: the optimum leaves a residual, so the sampled FXLMS has a
    2-phi ripple and a bias O(1/(4 pi tau)); the harmonic balance predicts
    both to 1e-4 (neglected terms O(mu^2) measured ~6e-6), the bias is < 2.5 %
    at tau = 10 periods and vanishes as mu -> 0."""
    S, D = random_plant(8, 4)
    opt = optimal_harmonic_control(-S, D, sensor_weights=q)
    N = 1 / (17.0 * H)
    mu = slowest_mu(S, q, 10.0, N)
    if normalized:
        mu *= np.sum(q[:, None] * np.abs(S) ** 2)
    ctrl = Fxlms(4, 8, mu, sensor_weights=q, normalized=normalized)
    e, Y, _, N = run_tonal(ctrl, S, D, 120)
    wh = 2 * np.pi * 17.0 * H
    ss = fxlms_steady_state(S, D, ctrl.effective_mu(S), wh, sensor_weights=q)
    assert_matches_steady_state(Y, ss, N)
    assert np.linalg.norm(ss.mean - opt.u) < 0.025 * np.linalg.norm(opt.u)
    slow = fxlms_steady_state(S, D, ctrl.effective_mu(S) / 100, wh, sensor_weights=q)
    assert np.linalg.norm(slow.mean - opt.u) < 3e-4 * np.linalg.norm(opt.u)
    assert time_attenuation_db(e, D, q, N) == pytest.approx(opt.total_attenuation_db, abs=0.5)
    assert opt.total_attenuation_db < -3.0  # the test has teeth: real reduction


def test_sensor_weights_change_the_solution():
    S, D = random_plant(8, 2, seed=3)
    q1, q2 = np.ones(8), np.ones(8)
    q2[0] = 50.0
    N = 1 / (17.0 * H)
    Ys = []
    for q in (q1, q2):
        ctrl = Fxlms(2, 8, slowest_mu(S, q, 10.0, N), sensor_weights=q)
        _, Y, _, _ = run_tonal(ctrl, S, D, 120)
        ss = fxlms_steady_state(S, D, ctrl.mu, 2 * np.pi * 17.0 * H, sensor_weights=q)
        assert_matches_steady_state(Y, ss, N)
        u = optimal_harmonic_control(-S, D, q).u
        assert np.linalg.norm(ss.mean - u) < 0.025 * np.linalg.norm(u)
        Ys.append(ss.mean)
    assert np.linalg.norm(Ys[0] - Ys[1]) > 0.1 * np.linalg.norm(Ys[0])


def test_underdetermined_converges_to_minimum_norm_cancellation():
    """E = 2 < R = 4, from zero: exact cancellation, no ripple, minimum-norm Y."""
    S, D = random_plant(2, 4, seed=4)
    N = 1 / (17.0 * H)
    lam = np.linalg.eigvalsh(S.conj().T @ S)[-2:]          # the two non-zero modes
    ctrl = Fxlms(4, 2, 2.0 / (4.0 * lam.min() * N))
    e, Y, _, _ = run_tonal(ctrl, S, D, 60)
    np.testing.assert_allclose(Y[-1], np.linalg.pinv(S) @ D, rtol=1e-3)
    assert np.max(np.abs(e[-int(N):])) < 1e-3 * np.max(np.abs(D))


@pytest.mark.parametrize("normalized", [False, True])
def test_leak_gives_effort_weighted_optimum(normalized):
    """alpha < 1  <->  beta = 2 (1 - alpha) / mu_eff (averaged theory)."""
    S, D = random_plant(8, 4, seed=5)
    N = 1 / (17.0 * H)
    wh = 2 * np.pi * 17.0 * H
    mu = slowest_mu(S, np.ones(8), 10.0, N)
    if normalized:
        mu *= np.sum(np.abs(S) ** 2)
    lam_min = np.linalg.eigvalsh(S.conj().T @ S).min()
    ctrl = Fxlms(4, 8, mu, normalized=normalized)
    mu_eff = ctrl.effective_mu(S)
    beta_target = 0.5 * lam_min                              # a clearly visible effort weight
    ctrl.leak = 1.0 - beta_target * mu_eff / 2.0
    beta = leak_effort_weight(mu_eff, ctrl.leak)
    assert beta == pytest.approx(beta_target, rel=1e-9)
    _, Y, _, _ = run_tonal(ctrl, S, D, 120)
    ss = fxlms_steady_state(S, D, mu_eff, wh, leak=ctrl.leak)
    assert_matches_steady_state(Y, ss, N)
    u_beta = optimal_harmonic_control(-S, D, effort_weight=beta).u
    u_0 = optimal_harmonic_control(-S, D).u
    assert np.linalg.norm(ss.mean - u_beta) < 0.025 * np.linalg.norm(u_beta)
    # mu -> 0 at constant beta: the bias vanishes, the effort-weighted optimum is exact
    slow = fxlms_steady_state(S, D, mu_eff / 100, wh, leak=1 - beta * mu_eff / 200)
    assert np.linalg.norm(slow.mean - u_beta) < 3e-4 * np.linalg.norm(u_beta)
    assert np.linalg.norm(u_0 - u_beta) > 0.1 * np.linalg.norm(u_beta)  # teeth


def test_fir_secondary_path_true_dynamics():
    """Real FIR path (delay + decaying taps): e_k = d_k - sum_i h_i y_{k-i}."""
    E, R, L, f = 3, 2, 8, 17.0
    rng = np.random.default_rng(6)
    taps = rng.normal(size=(L, E, R)) * 1e-3 * np.exp(-0.4 * np.arange(L))[:, None, None]
    taps[0] = 0.0                                   # one-sample delay
    omega = 2 * np.pi * f
    S = np.einsum("ier,i->er", taps, np.exp(-1j * omega * H * np.arange(L)))
    D = rng.normal(size=E) + 1j * rng.normal(size=E)
    N = 1 / (f * H)
    ctrl = Fxlms(R, E, slowest_mu(S, np.ones(E), 5.0, N))
    n = int(80 * N)
    y_buf = np.zeros((L, R))                        # y_buf[i] = y_{k-i}
    e_hist, Y_hist = np.empty((n, E)), np.empty((n, R), complex)
    y_next = np.zeros(R)
    for k in range(n):
        phi = omega * k * H
        y_buf = np.roll(y_buf, 1, axis=0)
        y_buf[0] = y_next
        e = (D * np.exp(1j * phi)).real - np.einsum("ier,ir->e", taps, y_buf)
        Y_hist[k] = ctrl.amplitudes
        y_next = ctrl.step(phi, S, e, phase_out=omega * (k + 1) * H)
        e_hist[k] = e
    opt = optimal_harmonic_control(-S, D)
    Yc = last_period_mean(Y_hist, N)
    assert np.linalg.norm(Yc - opt.u) < 0.01 * np.linalg.norm(opt.u)
    att = time_attenuation_db(e_hist, D, np.ones(E), N)
    assert att == pytest.approx(opt.total_attenuation_db, abs=0.5)


def test_mu_zero_keeps_output_zero():
    S, D = random_plant(8, 4)
    ctrl = Fxlms(4, 8, 0.0, leak=0.9)
    _, _, y, _ = run_tonal(ctrl, S, D, 5)
    assert np.all(y == 0.0)
    assert np.all(ctrl.weights == 0.0)


@pytest.mark.parametrize("normalized", [False, True])
def test_leak_with_zero_error_is_exactly_geometric(normalized):
    """W <- alpha W + 0: one rounding of a product, so bitwise alpha * w each step."""
    S, _ = random_plant(8, 4)
    alpha = 0.97
    ctrl = Fxlms(4, 8, 1e3, leak=alpha, normalized=normalized)
    w0 = np.random.default_rng(1).normal(size=(4, 2)) * 100
    ctrl.reset(w0)
    for k in range(200):
        w_old = ctrl.weights
        ctrl.step(0.01 * k, S, np.zeros(8))
        assert np.array_equal(ctrl.weights, alpha * w_old)
    np.testing.assert_allclose(ctrl.weights, alpha ** 200 * w0, rtol=1e-12)


def periods_to(ctrl, S, D, level, f, n_periods):
    """First period at which the excess error |S (Y - u_opt)| / |S u_opt| < level."""
    _, Y, _, N = run_tonal(ctrl, S, D, n_periods, f=f)
    u = optimal_harmonic_control(-S, D).u
    r = np.linalg.norm((Y - u) @ S.T, axis=1) / np.linalg.norm(S @ u)
    k = np.flatnonzero(r < level)
    assert k.size, "did not converge"
    return k[0] / N


def test_normalized_convergence_independent_of_gain_and_frequency():
    tau = 4.0
    # SISO, 100x gain difference, and different frequencies (mu set per N).
    t = []
    for s, f in ((2e-3 * np.exp(0.4j), 15.0), (0.2 * np.exp(-2.1j), 19.0)):
        S, D = np.array([[s]]), np.array([1.0 + 0.5j])
        ctrl = Fxlms(1, 1, mu_for_time_constant(tau, 1 / (f * H)), normalized=True)
        t.append(periods_to(ctrl, S, D, 0.1, f, 30))
    assert max(t) / min(t) < 1.5
    for ti in t:      # theory: |E| ~ exp(-t / tau), so -20 dB after tau ln 10 periods
        assert ti == pytest.approx(tau * np.log(10), rel=0.3)
    # MIMO, same plant shape scaled 100x, same mu.  (Normalisation removes the
    # gain, not the conditioning: mode i still has tau p / lambda_i.)
    mu = 10 * mu_for_time_constant(tau, 1 / (17.0 * H))
    S, D = random_plant(8, 4, seed=7)
    t = [periods_to(Fxlms(4, 8, mu, normalized=True), g * S, D, 0.1, 17.0, 80)
         for g in (0.1, 10.0)]
    assert max(t) / min(t) < 1.5
    # the plain step would not do it: same mu scaled for the 0.1x plant, 10x plant
    mu_plain = mu / np.sum(np.abs(0.1 * S) ** 2)
    with pytest.raises(ControllerDiverged):
        periods_to(Fxlms(4, 8, mu_plain, max_amplitude=1e9), 10.0 * S, D, 0.1, 17.0, 80)


DIAG = np.diag([3e-3 * np.exp(0.7j), 2e-3 * np.exp(-1.2j), 4e-3 * np.exp(2.5j)])


@pytest.mark.parametrize("theta_deg", [60.0, -60.0])
@pytest.mark.parametrize("kind", ["siso", "diagonal"])
def test_phase_error_up_to_60_degrees_converges(kind, theta_deg):
    """Averaged theory: mode factor 1 - mu |s|^2 e^{-j theta} / 2, stable for
    |theta| < 90 deg when every mode is slow against the period (tau >> 1/(4 pi));
    here the fastest mode has tau >= 2 periods for a correct estimate."""
    S = DIAG[:1, :1] if kind == "siso" else DIAG
    n = S.shape[0]
    D = np.array([1.0, -0.5 + 0.8j, 0.3j])[:n]
    N = 1 / (17.0 * H)
    ctrl = Fxlms(n, n, 2.0 / (2.0 * np.max(np.abs(S)) ** 2 * N))
    e, _, _, N = run_tonal(ctrl, S, D, 120, s_hat=S * np.exp(1j * np.deg2rad(theta_deg)))
    assert time_attenuation_db(e, D, np.ones(n), N, 2) < -40.0


@pytest.mark.parametrize("kind", ["siso", "diagonal"])
def test_phase_error_120_degrees_diverges(kind):
    S = DIAG[:1, :1] if kind == "siso" else DIAG
    n = S.shape[0]
    D = np.ones(n, complex)
    u_opt = optimal_harmonic_control(-S, D).u
    ctrl = Fxlms(n, n, 2.0 / (2.0 * np.max(np.abs(S)) ** 2 / (17.0 * H)),
                 max_amplitude=100 * np.max(np.abs(u_opt)))
    with pytest.raises(ControllerDiverged, match="weights"):
        run_tonal(ctrl, S, D, 200, s_hat=S * np.exp(1j * np.deg2rad(120.0)))


def test_force_limit_saturates_without_windup_then_converges():
    S, D = np.array([[1e-3 * np.exp(0.3j)]]), np.array([1.0 - 0.2j])
    u_opt = optimal_harmonic_control(-S, D).u                # |u_opt| ~ 1020 N
    limit = 400.0
    N = 1 / (17.0 * H)
    ctrl = Fxlms(1, 1, mu_for_time_constant(5.0, N), normalized=True, force_limit=limit)
    _, Y, y, _ = run_tonal(ctrl, S, D, 40)
    assert np.max(np.abs(y)) <= limit * (1 + 1e-12)
    assert np.max(np.abs(Y)) <= limit * (1 + 1e-12)
    assert np.max(np.hypot(*ctrl.weights.T)) <= limit * (1 + 1e-12)
    # SISO: the constrained optimum is u_opt scaled radially onto the circle.
    # Period mean: the residual at the limit causes a 2-phi ripple (~1.7 % at
    # tau = 5) and a bias (0.3 %), hence 1 %.
    np.testing.assert_allclose(last_period_mean(Y, N), u_opt * limit / np.abs(u_opt), rtol=0.01)
    ctrl.force_limit = None          # no windup: converges like a fresh start from the limit
    _, Y, _, _ = run_tonal(ctrl, S, D, 40)
    np.testing.assert_allclose(Y[-1], u_opt, rtol=1e-3)  # exact cancellation: no ripple


def test_force_limit_mimo_bounded_then_optimal():
    S, D = random_plant(8, 4, seed=8)
    u_opt = optimal_harmonic_control(-S, D).u
    limit = 0.5 * np.max(np.abs(u_opt))
    N = 1 / (17.0 * H)
    ctrl = Fxlms(4, 8, slowest_mu(S, np.ones(8), 5.0, N), force_limit=limit)
    _, Y, y, _ = run_tonal(ctrl, S, D, 60)
    assert np.max(np.abs(y)) <= limit * (1 + 1e-12)
    assert np.max(np.abs(Y)) <= limit * (1 + 1e-12)
    assert np.max(np.abs(Y[-1])) == pytest.approx(limit, rel=1e-9)  # active: it saturates
    ctrl.force_limit = None
    _, Y, _, _ = run_tonal(ctrl, S, D, 60)
    assert np.linalg.norm(last_period_mean(Y, N) - u_opt) < 0.01 * np.linalg.norm(u_opt)


def test_output_and_phase_out():
    S, _ = random_plant(8, 4)
    ctrl = Fxlms(4, 8, 1e5)
    e = np.linspace(-1, 1, 8)
    y = ctrl.step(0.3, S, e, phase_out=0.5)
    w = ctrl.weights
    np.testing.assert_allclose(y, w[:, 0] * np.cos(0.5) + w[:, 1] * np.sin(0.5), rtol=1e-12)
    np.testing.assert_allclose(ctrl.output(0.5), y, rtol=1e-15)
    # filtered reference definition: dw_r = mu sum_e x'_er e_e
    z = S * np.exp(0.3j)
    dw = 1e5 * np.stack([(z.real * e[:, None]).sum(0), ((-1j * z).real * e[:, None]).sum(0)], 1)
    np.testing.assert_allclose(w, dw, rtol=1e-12)


@pytest.mark.parametrize("kwargs, match", [
    (dict(n_actuators=0), "n_actuators"),
    (dict(n_sensors=2.5), "n_sensors"),
    (dict(mu=-1e-3), "mu must be"),
    (dict(mu=np.nan), "mu must be"),
    (dict(leak=0.0), r"leak must be in \(0, 1\]"),
    (dict(leak=1.01), r"leak must be in \(0, 1\]"),
    (dict(sensor_weights=np.ones(7)), r"sensor_weights must have shape \(8,\).*\(7,\)"),
    (dict(sensor_weights=-np.ones(8)), ">= 0"),
    (dict(sensor_weights=np.zeros(8)), "not all zero"),
    (dict(force_limit=0.0), "force_limit"),
    (dict(force_limit=np.inf), "force_limit"),
    (dict(max_amplitude=-1.0), "max_amplitude"),
    (dict(reg=-1.0), "reg"),
])
def test_bad_constructor_arguments(kwargs, match):
    args = dict(n_actuators=4, n_sensors=8, mu=1e-3) | kwargs
    with pytest.raises(ValueError, match=match):
        Fxlms(**args)


def test_bad_step_inputs():
    S, _ = random_plant(8, 4)
    ctrl = Fxlms(4, 8, 1e-3)
    with pytest.raises(ValueError, match=r"error must have shape \(8,\), got \(7,\)"):
        ctrl.step(0.0, S, np.zeros(7))
    with pytest.raises(ValueError, match=r"s_hat must have shape \(8, 4\), got \(4, 8\)"):
        ctrl.step(0.0, S.T, np.zeros(8))
    with pytest.raises(ValueError, match="error must be a numeric array"):
        ctrl.step(0.0, S, "abc")
    with pytest.raises(ValueError, match="phase must be a finite"):
        ctrl.step(np.nan, S, np.zeros(8))
    with pytest.raises(ValueError, match=r"weights must have shape \(4, 2\)"):
        ctrl.reset(np.zeros((2, 4)))
    ctrl.step(0.0, S.tolist(), [0.0] * 8)      # lists are accepted


def test_divergence_raises():
    S, D = random_plant(8, 4)
    ctrl = Fxlms(4, 8, 1e9, max_amplitude=1e8)   # far above the stability limit
    with pytest.raises(ControllerDiverged, match=r"weights\[\d\].*bound 100000000.0") as info:
        run_tonal(ctrl, S, D, 10)
    assert info.value.value >= 1e8 and info.value.bound == 1e8
    ctrl = Fxlms(4, 8, 1.0, max_amplitude=np.inf)
    e = np.zeros(8)
    e[3] = np.nan
    with pytest.raises(ControllerDiverged, match=r"error\[3\]"):
        ctrl.step(0.0, S, e)
    ctrl.reset()
    assert np.all(ctrl.weights == 0.0)


# --- two harmonics on the same error signals ------------------------------------------------------
def run_two_harmonics(ctrl, S, D, n_periods, f=17.0):
    """e_k = sum_h Re((D_h - S_h Y_h,k) e^{j h phi_k}); returns (Y (n, H, R), e (n, E), N)."""
    N = 1.0 / (f * H)
    n = int(round(n_periods * N))
    Y_hist, e_hist = np.empty((n,) + S.shape[::2], complex), np.empty((n, S.shape[1]))
    for k in range(n):
        phi = 2 * np.pi * f * k * H
        Y = ctrl.amplitudes
        e = sum(((D[i] - S[i] @ Y[i]) * np.exp(1j * h * phi)).real for i, h in enumerate(ctrl.harmonics))
        ctrl.step(phi, list(S), e)
        Y_hist[k], e_hist[k] = Y, e
    return Y_hist, e_hist, N


def two_harmonic_plant(E, R, seed=7):
    rng = np.random.default_rng(seed)
    S = 1e-3 * (np.eye(E, R)[None] * 2 + 0.5 * (rng.normal(size=(2, E, R)) + 1j * rng.normal(size=(2, E, R))))
    D = rng.normal(size=(2, E)) + 1j * rng.normal(size=(2, E))
    return S, D


def test_two_harmonics_converge_to_both_optima():
    """E = R = 3: each harmonic's optimum cancels its error exactly; the cores see each other's errors
    only as a ripple at (h - h') phi, so both converge to their own optimum (no residual, no bias).
    tau = 4 periods: the slowest modes of this plant (lambda / p = 0.18 and 0.08) need 22 and 49 periods
    per e-fold; 400 periods leave ~3e-4, 1e-2 relative is used."""
    from davi.control import HarmonicsFxlms
    S, D = two_harmonic_plant(3, 3)
    N = 1.0 / (17.0 * H)
    ctrl = HarmonicsFxlms((1, 2), 3, 3, mu=mu_for_time_constant(4, N), normalized=True)
    Y, e, N = run_two_harmonics(ctrl, S, D, 400)
    for i in range(2):
        opt = optimal_harmonic_control(-S[i], D[i])
        assert opt.total_attenuation_db < -100
        assert np.linalg.norm(last_period_mean(Y[:, i], N) - opt.u) < 1e-2 * np.linalg.norm(opt.u)
    assert np.sqrt(np.mean(e[-int(N):] ** 2)) < 1e-2 * np.sqrt(np.mean(e[:int(N)] ** 2))


def test_two_harmonics_reach_the_jointly_limited_optimum():
    """E = 6 > R = 2 with a leak and |Y_1r| + |Y_2r| <= limit binding: the projected FXLMS (projection in
    the metric of the steps) converges to the optimum of the sum of both harmonics' costs with the
    leak's effort weights beta_h = 2 (1 - alpha) / mu_eff,h under the joint limit
    (constrained_harmonic_control). tau = 40 periods keeps the 2-phi ripple bias ~1/(4 pi tau) = 0.2 %;
    2 % on the amplitudes (measured 0.3 %)."""
    from davi.control import HarmonicsFxlms
    from davi.control.harmonic_optimum import constrained_harmonic_control
    S, D = two_harmonic_plant(6, 2, seed=3)
    S[1] *= 3.0                                   # the 2nd harmonic's path is stronger: different mu_eff
    N = 1.0 / (17.0 * H)
    leak = 1 - 2e-4
    ctrl = HarmonicsFxlms((1, 2), 2, 6, mu=mu_for_time_constant(40, N), leak=leak, normalized=True)
    beta = [leak_effort_weight(m, leak) for m in ctrl.effective_mus(list(S))]
    free = constrained_harmonic_control(-S, D, None, effort_weights=beta)
    ctrl.force_limit = limit = 0.6 * np.abs(free).sum(axis=0).min()
    Y, e, N = run_two_harmonics(ctrl, S, D, 600)
    target = constrained_harmonic_control(-S, D, limit, effort_weights=beta)
    mean = np.array([last_period_mean(Y[:, i], N) for i in range(2)])
    print(f"joint limit {limit:.1f} N: |Y1|+|Y2| = {np.abs(mean).sum(axis=0)}, error vs optimum "
          f"{np.linalg.norm(mean - target) / np.linalg.norm(target):.2e}")
    assert np.all(np.abs(Y[-1]).sum(axis=0) <= limit * (1 + 1e-12))       # never beyond the limit
    assert np.allclose(np.abs(target).sum(axis=0), limit, rtol=1e-6)      # the limit binds
    assert np.linalg.norm(mean - target) < 2e-2 * np.linalg.norm(target)
