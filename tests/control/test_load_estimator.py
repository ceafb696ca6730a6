"""The hub-load estimator (control/laws/estimator/load_estimator.py) on a synthetic two-mass plant stepped exactly.

The plant is the model itself (model/state_space.py's modal form, written out here step by step), so
with the true path the regression is exact: the estimate must find the load, whatever the command
does. With a path error Ŝ = c S the loop is that of the module docstring: stable for g / |c| <
2 cos(arg c) at relaxation g per period, and its fixed point cancels the error at the sensors.
"""
import math

import numpy as np
import pytest

from davi.control.laws.estimator.load_estimator import LoadEstimator, UnitResponseModel
from davi.model.state_space import ModalSystem

H_STEP, F_HZ = 1e-3, 17.0
M = np.diag([1.0, 0.5])
K = np.array([[3.0e4, -1.0e4], [-1.0e4, 1.0e4]])
D = 1e-3 * K                                   # 4-8 % damping: the command steps stop ringing within a second
B_HUB = np.array([[1.0], [0.0]])
B_ACT = np.array([[-1.0, 0.0], [1.0, 1.0]])                 # two actuators: the two sensors can be cancelled
LOAD = np.array([3.0 - 2.0j])


def transfer(B, w):
    return np.linalg.solve(K - w * w * M + 1j * w * D, B)          # displacement per unit force (2, k)


def run(path_error: complex, gain: float, seconds: float, free=()):
    sys = ModalSystem(M, K, D, H_STEP)
    hub, act = sys.inputs(B_HUB, "foh"), sys.inputs(B_ACT, "zoh")
    out = sys.outputs(Cq=np.eye(2))
    model = UnitResponseModel(sys.Ez, hub.Gz0, hub.Gz1, act.Gz1, out.Yz, np.zeros((2, 1)), np.zeros((2, 2)), H_STEP)
    est = LoadEstimator(model, (1,), 2, memory_periods=8.0, source_reg=1e-6, effort_reg=0.0, path_error=path_error,
                        gain=gain, steady_start=True, band_hz=16.0, free_modes=free)
    w = 2 * math.pi * F_HZ
    delay = np.exp(-1j * w * H_STEP)                               # the read: one step before the sample
    S_hat = -transfer(B_ACT, w) * delay * path_error                 # the continuous table, like control's
    P = transfer(B_HUB, w) * delay
    z = (hub.Gz0 + hub.Gz1 * np.exp(1j * w * H_STEP)) / (np.exp(1j * w * H_STEP) - sys.Ez)[:, None] @ LOAD
    zc = (hub.Gz0 + hub.Gz1 * np.exp(-1j * w * H_STEP)) / (np.exp(-1j * w * H_STEP) - sys.Ez)[:, None] @ LOAD.conj()
    z = 0.5 * (z * np.exp(-1j * w * H_STEP) + zc * np.exp(1j * w * H_STEP))   # the plant in steady state at t = -h
    load_prev, force, errors = (LOAD[0] * np.exp(-1j * w * H_STEP)).real, np.zeros(2), []
    for k in range(int(seconds / H_STEP)):
        t = k * H_STEP
        load = (LOAD[0] * np.exp(1j * w * t)).real
        z = sys.Ez * z + hub.Gz0[:, 0] * load_prev + hub.Gz1[:, 0] * load + act.Gz1 @ force   # step t-h -> t
        load_prev = load
        y = (out.Yz @ z).real                                         # read at t, used at the sample t + h
        force = est.step(w * (t + H_STEP), F_HZ, y, lambda: ([S_hat], [P]))
        errors.append(float(y @ y))
    return np.sqrt(np.array(errors)), est, S_hat / path_error, P


def test_with_the_true_path_the_estimate_is_the_load_and_the_error_vanishes():
    err, est, S, P = run(1.0, 0.15, 3.0)
    assert np.allclose(est.source_estimate[0], LOAD, rtol=1e-3)       # the regression is exact
    # the command is the table optimum: it leaves what the continuous table misses of the discrete hold
    assert np.allclose(S @ est.amplitudes[0], P @ LOAD, rtol=1e-3)
    assert err[-100:].max() < 0.15 * err[:50].max()


def test_free_decay_columns_do_not_disturb_a_steady_case():
    err, est, _, _ = run(1.0, 0.15, 3.0, free=np.arange(2))
    assert np.allclose(est.source_estimate[0], LOAD, rtol=1e-3)
    assert err[-100:].max() < 0.15 * err[:50].max()


@pytest.mark.parametrize("c, gain, converges", [(10 ** (-3 / 20) * np.exp(0.7j), 0.15, True),
                                                (0.3 * np.exp(1j * np.radians(110.0)), 1.0, False)])
def test_path_error_margin(c, gain, converges):
    """Ŝ = c S: -3 dB and 40° at g = 0.15 (g / |c| = 0.21 < 2 cos 40° = 1.53) converges, and the fixed point still
    cancels (internal model); 0.3 e^{j110°} at g = 1 (beyond ±90° no gain is stable) does not: the estimate chases its
    own path error."""
    assert (gain / abs(c) < 2 * math.cos(np.angle(c))) == converges
    err, est, S, P = run(c, gain, 6.0)
    if converges:
        assert err[-100:].max() < 0.3 * err[:50].max()
        assert np.allclose(S @ est.amplitudes[0], P @ LOAD, rtol=0.1)
    else:
        assert err[-100:].max() > err[:50].max()


def test_bad_settings_are_refused():
    sys = ModalSystem(M, K, D, H_STEP)
    hub, act = sys.inputs(B_HUB, "foh"), sys.inputs(B_ACT, "zoh")
    model = UnitResponseModel(sys.Ez, hub.Gz0, hub.Gz1, act.Gz1, sys.outputs(Cq=np.eye(2)).Yz, np.zeros((2, 1)),
                              np.zeros((2, 2)), H_STEP)
    for kwargs, message in (({"memory_periods": 0.0}, "memory_periods"), ({"gain": 1.5}, "gain"),
                            ({"start_gain": 0.05}, "start_gain"), ({"band_hz": -1.0}, "bandwidth_hz")):
        with pytest.raises(ValueError, match=message):
            LoadEstimator(model, (1,), 2, **kwargs)
    with pytest.raises(ValueError, match="error channels"):
        LoadEstimator(model, (1,), 3)
