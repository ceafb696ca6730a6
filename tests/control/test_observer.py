"""The hub-load observer (control/laws/observer/phasor.py) on a synthetic quasi-static tonal plant, and its settings.

Plant: e_k = Re((P F - S Y) e^{j phi_k}), 32 samples per period (the block demodulation is exact), the
observer given Ŝ = c S with c = gamma e^{j theta}. The module docstring predicts the residual phasor
to shrink by |1 - g / c| per period (g = 1 / time_constant_periods), so the loop converges for
g / gamma < 2 cos theta and diverges beyond; at the fixed point S Y = P F whatever c is.
"""
import re

import numpy as np
import pytest

from davi.control.config import controller_algorithm, load_control
from davi.control.laws.observer.phasor import PhasorObserver
from davi.model.params_base import ParameterError
from davi.model.paths import data_dir

N = 32                       # samples per period


def plant(seed=3, E=3, R=3, n=2):
    rng = np.random.default_rng(seed)
    S = rng.normal(size=(E, R)) + 1j * rng.normal(size=(E, R))
    P = rng.normal(size=(E, n)) + 1j * rng.normal(size=(E, n))
    F = rng.normal(size=n) + 1j * rng.normal(size=n)
    return S, P, F


def run(c: complex, tau: float, periods: int, seed=3, slow=None):
    """Residual phasor norms |P F - S Y| per period of the observer with Ŝ = c S (effort weight 0)."""
    S, P, F = plant(seed)
    obs = PhasorObserver((1,), S.shape[1], S.shape[0], P.shape[1], tau, source_reg=0.0, effort_reg=0.0,
                         slow_time_constant_periods=slow)
    norms = []
    paths = lambda: (17.0, [c * S], [P], [c])          # noqa: E731
    for k in range(periods * N + 1):
        phase = 2 * np.pi * k / N
        Y = obs.amplitudes[0]
        if k % N == 0:
            norms.append(np.linalg.norm(P @ F - S @ Y))
        e = (np.exp(1j * phase) * (P @ F - S @ Y)).real
        obs.step(phase, e, paths)
    return np.array(norms), obs, (S, P, F)


@pytest.mark.parametrize("gamma_db, theta_deg, tau", [(0.0, 0.0, 2.0), (0.0, 50.0, 1.0), (-3.0, 40.0, 1.0),
                                                      (3.0, -40.0, 1.0), (-3.0, 65.0, 2.0)])
def test_converges_at_the_predicted_rate_and_to_the_exact_cancellation(gamma_db, theta_deg, tau):
    c = 10 ** (gamma_db / 20) * np.exp(1j * np.radians(theta_deg))
    norms, obs, (S, P, F) = run(c, tau, 400)
    predicted = abs(1 - 1 / (tau * c))
    assert predicted < 1
    rates = norms[2:11] / norms[1:10]
    assert np.allclose(rates, predicted, rtol=1e-6, atol=1e-9), (rates, predicted)
    assert norms[-1] < 1e-4 * norms[0]
    assert np.allclose(S @ obs.amplitudes[0], P @ F, rtol=1e-4)         # internal model: no bias from c


@pytest.mark.parametrize("gamma_db, theta_deg, tau", [(0.0, 70.0, 1.0), (-3.0, 75.0, 2.0), (0.0, -100.0, 8.0)])
def test_diverges_beyond_the_predicted_phase_margin(gamma_db, theta_deg, tau):
    c = 10 ** (gamma_db / 20) * np.exp(1j * np.radians(theta_deg))
    assert abs(1 - 1 / (tau * c)) > 1                 # g / gamma > 2 cos theta
    norms, _, _ = run(c, tau, 120)
    assert norms[-1] > 10 * norms[1]


def test_the_error_schedule_finds_a_gain_the_path_error_tolerates():
    """Ŝ = 0.5 e^{50j} S at g = 1 diverges (|1 - 1/c| > 1); with g_slow = 1/8 (|1 - 1/(8c)| < 1) the gain is
    lowered once the error outgrows the disturbance estimate, and the loop converges. Quasi-statically the
    error / estimate ratio of a diverging loop tends to 1 / |c - 1| (here 1.28, above the threshold sqrt(1.5));
    a path error with |c - 1| > 0.82 diverges unseen here, in the real plant the modes' ringing shows it."""
    c = 0.5 * np.exp(1j * np.radians(50.0))
    assert abs(1 - 1 / c) > 1 > abs(1 - 1 / (8 * c)) and 1 / abs(c - 1) > np.sqrt(1.5)
    norms, obs, (S, P, F) = run(c, 1.0, 400, slow=8.0)
    assert obs.gain_now < 1.0
    assert norms[-1] < 1e-3 * norms[0]
    assert np.allclose(S @ obs.amplitudes[0], P @ F, rtol=1e-2)


@pytest.mark.parametrize("dip_error, cut", [(0.05, False), (0.5, True)])
def test_the_schedule_ignores_a_dip_of_the_disturbance_but_not_an_error_above_its_usual_level(dip_error, cut):
    """A notch of the passive level (disturbance power 1 -> 0.01 for 10 periods): a tracking residual of 0.05
    there (5x the dip, below 1.5 x 0.1 x the running mean ~ 0.15) keeps the gain; an error of 0.5 cuts it."""
    obs = PhasorObserver((1,), 2, 2, 2, 4.0, slow_time_constant_periods=24.0)
    for _ in range(30):
        obs._schedule(0.01, 1.0)
    for _ in range(10):
        obs._schedule(dip_error, 0.01)
    assert (obs.gain_now < obs.gain) == cut
    assert (obs.gain_ceiling < obs.gain) == cut


def test_start_floor_relaxes_to_the_tracking_gain_and_ends_at_a_gain_cut():
    obs = PhasorObserver((1,), 2, 2, 2, 4.0, slow_time_constant_periods=24.0, start_gain=0.6, start_periods=15.0)
    for b in (0, 15, 60):
        obs.blocks = b
        assert obs.gain_used == pytest.approx(0.25 + 0.35 * np.exp(-b / 15.0))
    obs.blocks = 5
    for _ in range(3):
        obs._schedule(10.0, 1.0)          # the error outgrows the disturbance: cut, and the floor is off for good
    assert obs.gain_used == obs.gain_now < 0.25
    assert PhasorObserver((1,), 2, 2, 2, 4.0, start_gain=0.2).gain_used == 0.25     # a floor below g: none
    with pytest.raises(ValueError, match="start_gain must be in"):
        PhasorObserver((1,), 2, 2, 2, 4.0, start_gain=1.5)


def test_force_limit_and_effort_weight():
    S, P, F = plant()
    obs = PhasorObserver((1,), 3, 3, 2, 1.0, source_reg=0.0, effort_reg=0.5, force_limit=1e-3)
    for k in range(5 * N + 1):
        phase = 2 * np.pi * k / N
        obs.step(phase, (np.exp(1j * phase) * (P @ F - S @ obs.amplitudes[0])).real, lambda: (17.0, [S], [P], [1.0]))
    assert np.all(np.abs(obs.amplitudes) <= 1e-3 * (1 + 1e-12))
    beta = obs.effort_weight(S)
    assert beta == pytest.approx(0.5 * np.sum(np.abs(S) ** 2) / 3)


def test_bad_arguments():
    with pytest.raises(ValueError, match="time_constant_periods must be > 0"):
        PhasorObserver((1,), 2, 2, 6, 0.0)
    with pytest.raises(ValueError, match="effort_reg must be finite and >= 0"):
        PhasorObserver((1,), 2, 2, 6, 1.0, effort_reg=-1.0)
    with pytest.raises(ValueError, match="harmonics must be distinct"):
        PhasorObserver((1, 1), 2, 2, 6, 1.0)


SHIPPED = data_dir() / "control.toml"


def test_algorithm_global_and_per_controller(tmp_path):
    text = SHIPPED.read_text()
    control = load_control()
    assert all(controller_algorithm(control, c) == control.algorithm for c in control.controllers)
    path = tmp_path / "control.toml"
    other = "fxlms" if control.algorithm == "observer" else "observer"
    path.write_text(text.replace('label = "nose"', f'label = "nose"\nalgorithm = "{other}"'))
    edited = load_control(path)
    assert controller_algorithm(edited, "4") == other
    assert controller_algorithm(edited, "3") == control.algorithm
    assert edited.controllers["4"] == control.controllers["4"]


@pytest.mark.parametrize("old, new, pattern", [
    ('label = "nose"', 'label = "nose"\nalgorithm = "pid"', r"controller_4\.algorithm = 'pid' is not one of estimator, observer, fxlms"),
    ("^memory_periods = ", "memory_periods = -", r"estimator\.memory_periods"),
    ("^gain = [^ ]*", "gain = 1.5", r"estimator\.gain = 1\.5 is outside the allowed range"),
    ("^update_samples = [^ ]*", "update_samples = 0", r"estimator\.update_samples"),
    ('^algorithm = "', 'algorithm = "lms', r"law\.algorithm = '.*' is not one of"),
    ("^time_constant_periods = 4", "time_constant_periods = -4", r"observer\.time_constant_periods"),
    ("^start_gain = 0.6", "start_gain = 1.5", r"observer\.start_gain = 1\.5 is outside the allowed range"),
])
def test_bad_settings_name_file_and_key(tmp_path, old, new, pattern):
    text = SHIPPED.read_text()
    assert re.search(old, text, flags=re.M)
    path = tmp_path / "control.toml"
    path.write_text(re.sub(old, new, text, count=1, flags=re.M))
    with pytest.raises(ParameterError, match=pattern) as err:
        load_control(path)
    assert str(path) in str(err.value)
