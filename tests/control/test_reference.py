"""The controller's reference (numpy only): the tachometer pulses and the pulse-timing estimator.

The estimator's phase error during a speed ramp (100 % -> 95 % NR in 2 s, 0.425 Hz/s) must stay
within :func:`phase_error_bound`, and the bound must be tight enough to mean something (the
measured worst case is within a factor 2 of it: measured 0.58 deg vs 0.59 deg bound without jitter at
4 pulses/rev, 0.72 vs 0.80 deg with 10 µs jitter and a 1 µs timer, 10.3 vs 11.5 deg at 1 pulse/rev
with 100 µs).
"""
import dataclasses
import math

import numpy as np
import pytest

from davi.control.laws.common.reference import (ExactReference, PulseTimingEstimator, Tachometer, TachometerReference,
                                    phase_error_bound)
from davi.model.loads import RotorLoad
from davi.model.params import load_scenario

H = 5e-4
RAMP = ((0.0, 17.0), (1.0, 17.0), (3.0, 16.15))       # 0.425 Hz/s


def ramp_load(duration=5.0):
    p = dataclasses.replace(load_scenario().rotor_load, case="profile", speed_profile=RAMP, duration=duration)
    return RotorLoad(p)


def estimator_errors(tach, load, duration=5.0):
    ref = TachometerReference(tach)
    err, f_err, first = [], [], None
    for n in range(1, int(round(duration / H)) + 1):
        t = n * H
        est = ref(t, load.phase_rad(t), load.frequency_hz(t))
        if est is None:
            continue
        first = t if first is None else first
        err.append(math.remainder(load.phase_rad(t) - est[0], 2 * math.pi))
        f_err.append(est[1] - load.frequency_hz(t))
    return np.abs(err), np.abs(f_err), first


@pytest.mark.parametrize("pulses, jitter, resolution", [(4, 0.0, 0.0), (4, 1e-5, 1e-6), (1, 1e-4, 1e-5),
                                                        (16, 1e-5, 1e-6)])
def test_estimator_phase_error_on_a_ramp_is_within_the_bound(pulses, jitter, resolution):
    load = ramp_load()
    tach = Tachometer(pulses, 4, jitter, resolution, seed=3)
    err, f_err, first = estimator_errors(tach, load)
    timing = np.abs(np.subtract(tach.captured_times, tach.true_times))
    assert timing.max() <= tach.timing_error_bound_s + 1e-12
    if jitter:
        assert timing.max() > 0.5 * jitter                                  # the jitter is really there
    bound = phase_error_bound(tach.delta, 16.15, 17.0, 0.425, tach.timing_error_bound_s, H)
    print(f"{pulses}/rev, jitter {jitter:g} s, timer {resolution:g} s: max phase error "
          f"{np.degrees(err.max()):.3f} deg, bound {np.degrees(bound):.3f} deg, locked after {first:.3f} s")
    assert err.max() <= bound
    assert err.max() > 0.5 * bound
    # locked after the second pulse: 2 intervals of 4/(P 17 Hz) at most
    assert first <= 2 * 4 / (pulses * 17.0) + H


def test_estimator_is_exact_at_constant_speed_without_timing_errors():
    """At constant bΩ the two-point estimate is exact (only the crossing interpolation, < 1e-9 s, remains)."""
    p = dataclasses.replace(load_scenario().rotor_load, case="tone", tone_hz=17.3)
    err, f_err, _ = estimator_errors(Tachometer(4, 4), RotorLoad(p), duration=1.0)
    assert err.max() < 1e-9 and f_err.max() < 1e-9


def test_tachometer_is_reproducible_and_seeded():
    load = ramp_load()
    runs = []
    for seed in (1, 1, 2):
        tach = Tachometer(4, 4, 1e-5, 1e-6, seed=seed)
        estimator_errors(tach, load, duration=1.0)
        runs.append(np.array(tach.captured_times))
    assert np.array_equal(runs[0], runs[1]) and not np.array_equal(runs[0], runs[2])


def test_capture_not_known_before_its_time():
    """A pulse captured late (positive jitter) is used only from its capture time on."""
    est = PulseTimingEstimator(2 * math.pi)
    est.add([(0, 0.0), (1, 0.1), (2, 0.2 + 5e-5)])
    phase, f = est(0.2)
    assert f == pytest.approx(10.0) and phase == pytest.approx(2 * math.pi * 2.0)
    phase, f = est(0.2 + 1e-4)
    assert f == pytest.approx(1 / (0.1 + 5e-5))


def test_exact_reference_passes_through():
    assert ExactReference()(1.0, 2.0, 17.0) == (2.0, 17.0)


@pytest.mark.parametrize("kwargs, pattern", [
    ({"pulses_per_rev": 0}, r"tachometer\.pulses_per_rev must be an integer >= 1, got 0"),
    ({"pulses_per_rev": 2.5}, r"tachometer\.pulses_per_rev must be an integer >= 1"),
    ({"jitter_s": -1e-6}, r"tachometer\.jitter_s must be a number >= 0"),
])
def test_bad_tachometer_settings(kwargs, pattern):
    args = {"pulses_per_rev": 4, "blades": 4, **kwargs}
    with pytest.raises(ValueError, match=pattern):
        Tachometer(**args)


def test_a_checkpoint_replays_the_same_pulses():
    """restore(checkpoint()) puts the sensor (its jitter's generator included) and the estimator back:
    the same calls after it give the same estimates and the same captured pulses."""
    load = ramp_load(1.0)
    ref = TachometerReference(Tachometer(4, 4, jitter_s=1e-5, resolution_s=1e-6, seed=3))
    t = np.arange(0.0, 1.0, H)
    phase, freq = load.phase_rad(t), load.frequency_hz(t)
    for k in range(400):
        ref(t[k], phase[k], freq[k])
    state, before = ref.checkpoint(), len(ref.tachometer.captured_times)
    first = [ref(t[k], phase[k], freq[k]) for k in range(400, 1200)]
    captured = list(ref.tachometer.captured_times)
    ref.restore(state)
    again = [ref(t[k], phase[k], freq[k]) for k in range(400, 1200)]
    assert again == first and ref.tachometer.captured_times == captured
    assert len(captured) >= before + 5                        # pulses (with jitter) in between
