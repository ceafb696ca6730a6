"""FXLMS in the Exudyn loop on the coarse plant: secondary-path table, convergence to the optimal
harmonic bound, divergence handling, fail-fast run inputs.

Physics that sets the run lengths (coarse plant, 17 Hz tone, h = 0.5 ms, N = 117.6 steps/period):
fuselage modes at 16.1 and 17.6 Hz with zeta = 0.019 ring for ~0.5 s (8 periods) after any
change. FXLMS with a steady-state Ŝ is only valid when adaptation is slower than that: controller
1 at tau = 8-10 periods barely converges (-5 dB after 4 s), at 16 it does (-35 dB after 5 s).
So tau = 16 periods is used, not the 3-5 one might hope for. Controller 1's two modes have
lambda/p = 0.91 and 0.09 (the seats move almost together).

Passive reference: the load fade-in (0.3 s) also excites 6-11 Hz modes that ring 1-3 s, so the
broadband error level right before an early switch-on is not the steady disturbance. Comparisons
against the optimal bound therefore use the bΩ harmonic of the error signals (least-squares fit
over the last second) against the linear d, which test_plant checks against the nonlinear
steady state within 3 %.
"""
import dataclasses

import numpy as np
import pytest

from davi.model.step_logic import ControllerBase
from davi.control.laws.fxlms.controller import FxlmsController
from davi.control.config import load_control
from davi.control.laws.fxlms.lms import leak_effort_weight
from davi.control.harmonic_optimum import optimal_harmonic_control
from davi.control.runs import RunSpec, make_controller, run_one
from davi.control.laws.common.secondary_path import SecondaryPath, channel_response, expand_channels
from davi.control.tone import tone_figures
from davi.model.checks import fit_harmonic
from davi.model.loads import RotorLoad
from davi.model.simulate import SimulationError, simulate

pytestmark = pytest.mark.slow

TONE_HZ = 17.0
SWITCH_ON = 1.0     # s: the load fade-in (0.3 s) is over, the controller starts from zero weights


def tone_plant(plant, duration):
    """The coarse plant with the 8 kN hub tone at 17 Hz (0.3 s fade-in) as its load case."""
    s = plant.scenario
    load = dataclasses.replace(s.rotor_load, case="tone", tone_hz=TONE_HZ, duration=duration, ramp_time=0.3)
    return dataclasses.replace(plant, scenario=dataclasses.replace(s, rotor_load=load))


def with_fxlms(control, **changes):
    """The seed's FXLMS law (not the shipped default) with ``changes`` to the [fxlms] table."""
    return dataclasses.replace(control, algorithm="fxlms", algorithms={},
                               fxlms=dataclasses.replace(control.fxlms, **changes))


def disturbance_and_path(lp, plant, channels):
    """(d (E,), G (E, 4)) at 17 Hz: e = d + G u for actuator amplitudes u (harmonic_optimum.py convention)."""
    G = channel_response(lp, channels, TONE_HZ, lp.B_act)[0]
    d = channel_response(lp, channels, TONE_HZ, lp.B_hub)[0] @ RotorLoad(plant.scenario.rotor_load).harmonic_phasor()
    return d, G


def harmonic_error(res, window=1.0):
    """(E,) complex bΩ phasors of the error signals over the last ``window`` s."""
    keep = res.time >= res.time[-1] - window
    return np.array([fit_harmonic(res.time[keep], res.error_signals[keep, i], TONE_HZ)
                     for i in range(res.error_signals.shape[1])])


@pytest.fixture(scope="module")
def control():
    return load_control()


# --- secondary-path table (linear plant only) -----------------------------------------------
@pytest.fixture(scope="module")
def every_channel(coarse_linear):
    return expand_channels(["*", "pilot_seat:x", "deck_3:y", "strut_FR", "strut_RL"], coarse_linear.sensor_names)


@pytest.fixture(scope="module")
def path(coarse_linear, control, every_channel):
    f = control.fxlms
    return SecondaryPath(coarse_linear, every_channel, f.band_hz, f.band_points)


def test_table_sign_is_minus_g(path, coarse_linear, every_channel):
    """Seed convention e = d - S y against the plant's e = d + G y: Ŝ = -G, exactly on the grid."""
    for f in (path.freq_hz[0], 17.0, path.freq_hz[-1]):
        G = channel_response(coarse_linear, every_channel, f, coarse_linear.B_act)[0]
        assert np.allclose(path(f), -G, rtol=1e-12, atol=0.0)


def test_table_interpolation_off_grid(path, coarse_linear, every_channel):
    """Midpoints of the 0.025 Hz grid (worst case for linear interpolation) against direct solves.

    Interpolation error ~ df^2/8 |S''| with |S''| ~ |S| / (zeta f)^2 near the 16.1/17.6 Hz modes
    (zeta f = 0.33 Hz): 0.025^2 / (8 * 0.33^2) = 7e-4, so < 1e-3 relative (Frobenius norm).
    """
    mid = path.freq_hz[:-1] + 0.5 * np.diff(path.freq_hz)
    direct = -channel_response(coarse_linear, every_channel, mid, coarse_linear.B_act)
    err = [np.linalg.norm(path(f) - s) / np.linalg.norm(s) for f, s in zip(mid, direct)]
    assert max(err) < 1e-3, f"worst {max(err):.2e} at {mid[int(np.argmax(err))]:.4f} Hz"
    f = 17.0 + 0.0113          # an arbitrary off-grid point
    s = -channel_response(coarse_linear, every_channel, f, coarse_linear.B_act)[0]
    assert np.linalg.norm(path(f) - s) / np.linalg.norm(s) < 1e-3


@pytest.mark.parametrize("f", [13.99, 20.01, 5.0])
def test_table_out_of_band_raises(path, f):
    with pytest.raises(ValueError, match=r"outside the tabulated secondary path \[14, 20\] Hz.*band_hz"):
        path(f)


# --- controller 1: E = 2 < R = 4, exact cancellation possible ------------------------------
SEATS_DURATION = 6.0    # s: 5 s of control at tau = 16 periods


@pytest.fixture(scope="module")
def seats_run(coarse_plant, coarse_linear, control):
    plant = tone_plant(coarse_plant, SEATS_DURATION)
    ctrl = make_controller(coarse_linear, plant.scenario, with_fxlms(control, time_constant_periods=16.0), "1",
                           switch_on=SWITCH_ON)
    res = simulate(plant, ctrl, duration=SEATS_DURATION, label="controller_1", progress=False)
    return plant, ctrl, res


def test_seats_cancelled(seats_run, record_property):
    """tone_figures attenuation (last 1 s vs the 1 s before switch-on): the optimum is exact cancellation;
    -20 dB after 5 s is the seed's pilot-seat figure (-21.2 dB), measured here about -30 dB."""
    _, _, res = seats_run
    figs = tone_figures(res, SWITCH_ON)
    record_property("attenuation_db", figs["attenuation_db"])
    record_property("time_to_20db_s", figs["time_to_20db_s"])
    print(f"controller 1 at 17 Hz: attenuation {np.round(figs['attenuation_db'], 1)} dB, "
          f"bΩ -20 dB {figs['time_to_20db_s']} s after switch-on, forces {figs['force_amplitude_n']}")
    assert figs["channels"] == ["pilot_seat:z", "copilot_seat:z"]
    assert max(figs["attenuation_db"]) <= -20.0
    # tone_figures' convergence time (level within 1 dB of the last second's) is the run length here,
    # since the level is still falling: test the rate instead. The fast mode (lambda/p = 0.91) has the
    # time constant tau p / lambda = 17.6 periods = 1.04 s, i.e. 8.4 dB/s; the slow mode (0.09) and
    # the plant's ringing slow the total: measured 6.1 dB/s from 0.5 s to 4.5 s after switch-on.
    t, e = res.time, res.error_signals

    def level(a):
        window = (t >= a) & (t < a + 0.5)
        return 10 * np.log10(np.mean(np.sum(e[window] ** 2, axis=1)))
    rate = (level(SWITCH_ON + 0.5) - level(SWITCH_ON + 4.5)) / 4.0
    record_property("decay_db_per_s", rate)
    assert 4.0 < rate < 9.0, rate
    # the weights have settled (within 10 % of their final value) well before the end (measured 2.4 s)
    assert 0.5 < figs["weights_settling_time_s"] < SEATS_DURATION - SWITCH_ON - 1.5


def test_seats_forces_match_minimum_norm_optimum(seats_run, coarse_linear):
    """With E < R the optimum is a 2-dim family; FXLMS from zero weights stays in range(Ŝᴴ), so it
    converges to the minimum-norm member (what lstsq returns). 10 %: the slow mode (lambda/p = 0.09)
    still carries ~3 % after 5 s, plus Ŝ vs nonlinear plant (< 3 %)."""
    plant, ctrl, _ = seats_run
    d, G = disturbance_and_path(coarse_linear, plant, ctrl.channels)
    opt = optimal_harmonic_control(G, d)
    assert opt.total_attenuation_db < -100          # exact cancellation
    u = ctrl.law.amplitudes[0]
    assert np.linalg.norm(u - opt.u) / np.linalg.norm(opt.u) < 0.10
    assert np.allclose(np.abs(u), np.abs(opt.u), rtol=0.10, atol=0.05 * np.abs(opt.u).max())


def test_hook_records_weights_and_channels(seats_run, coarse_plant):
    """One controller state per step after switch-on (8 = 2 weights x 4 actuators); error columns
    are the expanded channel names (sanity of the hook, not a timing)."""
    _, ctrl, res = seats_run
    h = coarse_plant.scenario.solver.step_size
    K = len(res.controller_time)
    assert res.controller_state.shape == (K, 8)
    assert abs(K - (SEATS_DURATION - SWITCH_ON) / h) <= 2
    assert res.controller_time[0] >= SWITCH_ON
    assert res.error_sensor_names == ["pilot_seat:z", "copilot_seat:z"] == list(ctrl.channels)
    assert res.error_signals.shape == (len(res.time), 2)
    assert res.meta["status"] == "completed"
    # the recorded weights end at the controller's final state
    assert np.allclose(res.controller_state[-1], ctrl.law.weights.ravel())
    # actuator force is off before switch-on and on after
    assert np.all(res.actuator_force[res.time < SWITCH_ON - 0.01] == 0.0)
    assert np.abs(res.actuator_force[res.time > SWITCH_ON + 1.0]).max() > 1.0


# --- controller 6: E = 23 > R = 4, the bound with the leak's effort weight --------------------
GLOBAL_DURATION = 5.0
GLOBAL_LEAK = 0.9993     # 1 - alpha = 7e-4 per step: every mode converges within 1/(7e-4) steps = 0.7 s


@pytest.mark.parametrize("cid", ["6", "1"])
def test_controller_reaches_the_effort_weighted_bound(coarse_plant, coarse_linear, control, cid):
    """23 vertical channels, 4 actuators. The unregularised optimum (about -37 dB) hinges on modes
    with lambda/p = 6e-5 .. 0.02 of ĜᴴG, i.e. time constants of 800 to 3e5 periods at tau = 16: no
    run of seconds gets there. The leak bounds every mode's time constant (0.7 s here) and is
    equivalent to the effort weight beta = 2 (1 - alpha) / mu_eff (Elliott), so the loop must reach
    optimal_harmonic_control(G, d, effort_weight=beta). 1 dB on the total error power at bΩ and
    10 % on the forces: the remaining transient after 4 s (5.7 leak time constants) is < 1 % and the
    2-phi ripple bias is O(1 / (4 pi tau)) = 0.5 %; measured 0.03 dB and 1.6 %.
    Controller 1 (E = 2 < R = 4) cancels exactly without effort weight; with the same leak its
    bound is finite and the same 1 dB applies."""
    plant = tone_plant(coarse_plant, GLOBAL_DURATION)
    cfg = with_fxlms(control, time_constant_periods=16.0, leak=GLOBAL_LEAK)
    ctrl = make_controller(coarse_linear, plant.scenario, cfg, cid, switch_on=SWITCH_ON)
    assert len(ctrl.channels) == (len(coarse_linear.sensor_names) if cid == "6" else 2)
    res = simulate(plant, ctrl, duration=GLOBAL_DURATION, label=f"controller_{cid}", progress=False)
    d, G = disturbance_and_path(coarse_linear, plant, ctrl.channels)
    beta = leak_effort_weight(ctrl.law.effective_mus(ctrl.s_hats(TONE_HZ))[0], GLOBAL_LEAK)
    bound = optimal_harmonic_control(G, d, effort_weight=beta)
    unregularised = optimal_harmonic_control(G, d)
    e = harmonic_error(res)
    measured_db = 10 * np.log10(np.sum(np.abs(e) ** 2) / np.sum(np.abs(d) ** 2))
    print(f"controller {cid}: {measured_db:.2f} dB at bΩ, bound {bound.total_attenuation_db:.2f} dB (beta {beta:.3g}), "
          f"unregularised bound {unregularised.total_attenuation_db:.2f} dB; "
          f"bΩ -20 dB after {tone_figures(res, SWITCH_ON)['time_to_20db_s']} s")
    assert bound.total_attenuation_db < -3.0                 # a real reduction, not a trivial bound
    assert abs(measured_db - bound.total_attenuation_db) < 1.0
    u = ctrl.law.amplitudes[0]
    assert np.linalg.norm(u - bound.u) / np.linalg.norm(bound.u) < 0.10
    # the tolerances discriminate: the bounds of half and twice the leak's effort weight are each
    # more than 1 dB and 10 % away (measured 1.9-2.9 dB, 29-58 %), and the unregularised one farther
    for other in (optimal_harmonic_control(G, d, effort_weight=k * beta) for k in (0.5, 2.0)):
        assert abs(measured_db - other.total_attenuation_db) > 1.0
        assert np.linalg.norm(u - other.u) / np.linalg.norm(other.u) > 0.10
    assert measured_db - unregularised.total_attenuation_db > 3.0


# --- controller 5: strut forces --------------------------------------------------------------
def test_strut_channels_have_the_sign_of_the_linear_model(coarse_plant, coarse_linear):
    """The hook's strut_XX signal must be the result's strut_force (which test_plant checks against
    (k_b + jω c_b) C_strut q of the linear model, the basis of Ŝ), logged at the time it was read:
    equal sample for sample (a one-step shift of the time stamp is 3 % of the amplitude at 17 Hz)."""
    class Probe(ControllerBase):
        channels = ["strut_FR", "strut_RL", "pilot_seat"]

        def update(self, t, phase, f, signals):
            return np.zeros(4)

    plant = tone_plant(coarse_plant, 0.4)
    res = simulate(plant, Probe(), duration=0.4, progress=False)
    keep = slice(200, None)          # after the first 0.1 s
    assert np.abs(res.strut_force[keep, 0]).max() > 50.0     # N magnitude: a force, not an acceleration
    sensor = res.sensor_names.index("pilot_seat")
    # against the linear model's strut force k_b C_strut q + c_b C_strut q' computed from the run's
    # coordinates (independent of the sign the result file and the hook apply to Exudyn's force); the
    # channel is the dynamic part about the equilibrium, so q is taken about it too
    lp = coarse_linear
    elong = (res.q.astype(float) - coarse_plant.equilibrium.q0) @ lp.C_strut.T   # (T, 4) elongation [m]
    linear_force = lp.strut_stiffness * elong + lp.strut_damping * np.gradient(elong, res.time, axis=0)
    for col, signal in ((0, linear_force[:, 0]), (1, linear_force[:, 3]), (2, res.sensor_acc[:, sensor, 2])):
        hook, reference = res.error_signals[keep, col], signal[keep]
        assert np.corrcoef(hook, reference)[0, 1] > 0.99, res.error_sensor_names[col]
        ratio = np.dot(hook, reference) / np.dot(reference, reference)      # same sign and size
        assert 0.95 < ratio < 1.05, (res.error_sensor_names[col], ratio)
    # and logged at the time it was read: sample for sample the result's own outputs at that time
    for col, signal in ((0, res.strut_force[:, 0]), (1, res.strut_force[:, 3]), (2, res.sensor_acc[:, sensor, 2])):
        scale = np.abs(signal[keep]).max()
        assert np.allclose(res.error_signals[:, col], signal, rtol=0.0, atol=1e-9 * scale), res.error_sensor_names[col]


STRUT_DURATION = 3.5


def test_strut_force_controller_converges(coarse_plant, coarse_linear, control):
    """Controller 5 (E = R = 4, lambda/p = 0.21 .. 0.29, well conditioned): tau = 4 periods gives mode
    time constants of 14-19 periods (0.8-1.1 s), slower than the 0.5 s ring of the plant modes; after
    2.5 s of control every strut force is down by more than 10 dB (about -13 dB with the sign fixed)."""
    plant = tone_plant(coarse_plant, STRUT_DURATION)
    ctrl = make_controller(coarse_linear, plant.scenario, with_fxlms(control, time_constant_periods=4.0), "5",
                           switch_on=SWITCH_ON)
    assert ctrl.channels == ["strut_FR", "strut_FL", "strut_RR", "strut_RL"]
    res = simulate(plant, ctrl, duration=STRUT_DURATION, label="controller_5", progress=False)
    assert np.abs(res.error_signals[res.time < SWITCH_ON]).max() > 50.0       # N, strut forces
    figs = tone_figures(res, SWITCH_ON)
    print(f"controller 5: attenuation {np.round(figs['attenuation_db'], 1)} dB")
    assert max(figs["attenuation_db"]) < -10.0


# --- divergence and fail-fast inputs -------------------------------------------------------
def test_divergent_step_stops_with_message_and_partial_result(coarse_plant, coarse_linear, control):
    """Plain mu = 1e6 (N/(m/s²))²: mu |s|² ~ 10 per step, the weights grow ~5x per step from switch-on."""
    duration, t_on = 1.0, 0.5
    plant = tone_plant(coarse_plant, duration)
    s = plant.scenario                 # the amplifier's limits would hold the force (and the loop) bounded
    plant = dataclasses.replace(plant, scenario=dataclasses.replace(
        s, actuator=dataclasses.replace(s.actuator, amplifier_limits=False)))
    f = control.fxlms
    path = SecondaryPath(coarse_linear, ["pilot_seat:z", "copilot_seat:z"], f.band_hz, f.band_points)
    ctrl = FxlmsController(path, plant.scenario.solver.step_size, f.time_constant_periods, mu=1e6,
                           normalized=False, switch_on_time=t_on)
    with pytest.raises(SimulationError) as err:
        simulate(plant, ctrl, duration=duration, label="runaway", progress=False)
    msg = str(err.value)
    print(msg)
    assert msg.startswith("runaway: ")
    assert "at t = 0.5" in msg                                   # when: within 0.1 s of switch-on
    assert any(w in msg for w in ("out of bounds", "diverged", "non-finite"))   # why
    assert "simulated time reached" in msg
    part = err.value.partial
    assert t_on < err.value.t_reached < duration
    assert part.time[-1] < duration
    assert part.meta["status"].startswith("stopped")
    assert np.all(np.isfinite(part.sensor_acc[part.time < t_on]))


@pytest.mark.parametrize("changes, pattern", [
    ({"controller_id": "7"}, r"unknown controller '7'"),
    ({"controller_id": "1", "tone_hz": 25.0}, r"the load case spans bΩ = 25-25 Hz, outside the tabulated secondary "
                                              r"path \[14\.0, 20\.0\] Hz"),
    ({"controller_id": "1", "case": "sweep", "tone_hz": None}, None),     # control: the sweep is in band
])
def test_run_one_fails_fast(tmp_path, monkeypatch, changes, pattern):
    """Bad controller ids and out-of-band tones fail before the plant is built (build is replaced
    by a trap that raises)."""
    import davi.model.build

    class Built(Exception):
        pass

    def trap(*a, **k):
        raise Built

    monkeypatch.setattr(davi.model.build, "build", trap)
    fields = {"controller_id": None, "case": "tone", "tone_hz": 17.0, **changes}
    spec = RunSpec("x", out=str(tmp_path / "x.npz"), preset="coarse", duration=2.0, progress=False, **fields)
    if pattern is None:
        with pytest.raises(Built):
            run_one(spec)
    else:
        with pytest.raises(ValueError, match=pattern):
            run_one(spec)
    assert not (tmp_path / "x.npz").exists()
