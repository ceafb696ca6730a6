"""worst_window_change_db (control/metrics.py) and the tone times to -20 dB (control/tone.py) on synthetic
signals whose answers are known in closed form."""
import dataclasses

import numpy as np
import pytest

from davi.control.metrics import window_change_db, worst_window_change_db
from davi.control.tone import error_levels, time_to_drop
from synthetic_results import SENSORS, sweep_result

ZONES = {"cockpit": ["pilot_seat", "copilot_seat"], "global": list(SENSORS)}


def scaled(res, factor):
    return dataclasses.replace(res, sensor_acc=res.sensor_acc * factor)


def test_uniform_reduction_is_the_same_in_every_window():
    passive = sweep_result("passive", 1.0, [], duration=2.0)
    starts, changes = window_change_db(scaled(passive, 0.5), passive, ZONES)
    assert np.allclose(starts, [1.0, 1.125, 1.25, 1.375, 1.5])
    for c in changes.values():
        assert np.allclose(c, 20 * np.log10(0.5))


def test_worst_window_sees_a_short_excess():
    passive = sweep_result("passive", 1.0, [], duration=2.0)
    factor = np.where((passive.time >= 1.2) & (passive.time < 1.4), 2.0, 0.5)[:, None, None]
    worst = worst_window_change_db(scaled(passive, factor), passive, ZONES)
    expected = 10 * np.log10((0.3 * 0.25 + 0.2 * 4.0) / 0.5)       # the 0.5 s windows holding all of it
    for z in ZONES:
        assert worst[z] == pytest.approx(expected, abs=0.05)
    whole_run = 10 * np.log10(np.mean(factor[:, 0, 0] ** 2))
    assert whole_run < 0 < worst["global"]                            # the whole-run figure hides it


def test_a_run_that_stopped_early_is_compared_over_the_windows_it_has():
    """The windows are those that fit in both runs, each run's levels made on its own (the study makes
    them as the results come): the same as comparing the passive run cut to the shorter one."""
    from davi.control.metrics import window_levels
    passive = sweep_result("passive", 1.0, [], duration=4.0)
    factor = np.where(passive.time < 2.0, 0.5, 2.0)[:, None, None]
    cut = len(passive.time) * 4 // 5
    short = dataclasses.replace(scaled(passive, factor), time=passive.time[:cut],
                                sensor_acc=(passive.sensor_acc * factor)[:cut])
    starts, changes = window_change_db(short, passive, ZONES)
    cut_passive = dataclasses.replace(passive, time=passive.time[:cut], sensor_acc=passive.sensor_acc[:cut])
    starts_cut, changes_cut = window_change_db(short, cut_passive, ZONES)
    assert np.array_equal(starts, starts_cut) and 5 < len(starts) < len(window_change_db(passive, passive, ZONES)[0])
    ahead = window_levels(short, ZONES), window_levels(passive, ZONES)
    for z in ZONES:
        assert np.allclose(changes[z], changes_cut[z], rtol=0, atol=1e-12)
        assert worst_window_change_db(short, passive, ZONES, levels=ahead)[z] == pytest.approx(np.max(changes[z]), abs=1e-12)


def test_worst_window_needs_the_same_time_stamps():
    passive = sweep_result("passive", 1.0, [], duration=2.0)
    other = sweep_result("passive", 1.0, [], duration=2.0, dt=1e-3)
    with pytest.raises(ValueError, match="share their time stamps"):
        worst_window_change_db(other, passive, ZONES)


def test_time_to_drop():
    t = np.arange(0.0, 6.0, 0.01)
    level = np.where(t < 2.0, 1.0, np.exp(-(t - 2.0) * np.log(10) / 0.5))   # -20 dB 1 s after t = 2
    assert time_to_drop(t, level, 2.0) == pytest.approx(1.0, abs=0.011)
    level[400] = 1.0                                                  # an excursion back at t = 4 s
    assert time_to_drop(t, level, 2.0) == pytest.approx(2.01, abs=0.011)
    assert time_to_drop(t, np.ones_like(t), 2.0) is None              # never down


def test_error_levels_of_a_tone_that_is_switched_off():
    t = np.arange(0.0, 4.0, 5e-4)
    phase = 2 * np.pi * 17.0 * t
    e = np.where(t < 2.0, 1.0, 0.0)[:, None] * np.cos(phase[:, None] + np.array([0.3, 1.0])) * [1.0, 0.5]
    res = sweep_result("c1", 1.0, ["pilot_seat:z", "copilot_seat:z"], duration=4.0)
    res = dataclasses.replace(res, time=t, phase=phase, frequency_hz=np.full_like(t, 17.0), error_signals=e)
    tone, raw = error_levels(res, e)
    mid = t < 1.5
    assert np.allclose(tone[mid & (t > 0.5)], 1.0 + 0.25, rtol=1e-3)       # Σ |phasor|²
    assert np.allclose(raw[mid & (t > 0.5)], 0.5 * (1.0 + 0.25), rtol=2e-2)  # mean Σ e²
    assert time_to_drop(t, tone, 2.0) == pytest.approx(1.5 / 17.0, abs=0.01)  # half the 3-period window


def test_the_tone_figures_read_the_true_signals_not_the_noise():
    """attenuation_db and the times to -20 dB come from the accelerations at the error sensors, without
    the measurement noise the controller reads (read_attenuation_db has it)."""
    from davi.control.tone import true_error_signals, tone_figures
    res = sweep_result("c1", 1.0, ["pilot_seat:z", "copilot_seat:x"], duration=4.0)
    t = res.time
    acc = np.zeros_like(res.sensor_acc)
    tone = np.where(t < 2.0, 1.0, 0.01) * np.cos(2 * np.pi * 17.0 * t)
    acc[:, res.sensor_names.index("pilot_seat"), 2] = tone
    acc[:, res.sensor_names.index("copilot_seat"), 0] = 0.5 * tone
    noise = 0.05 * np.random.default_rng(0).normal(size=(len(t), 2))
    res = dataclasses.replace(res, sensor_acc=acc, phase=2 * np.pi * 17.0 * t, frequency_hz=np.full_like(t, 17.0),
                              error_signals=np.stack([tone, 0.5 * tone], axis=1) + noise)
    assert np.array_equal(true_error_signals(res), np.stack([tone, 0.5 * tone], axis=1))
    figs = tone_figures(res, 2.0, window=1.0)
    assert np.allclose(figs["attenuation_db"], -40.0, atol=0.1)
    assert all(db > -30.0 for db in figs["read_attenuation_db"])        # the noise floor (-23, -17 dB)
    assert figs["time_to_20db_s"] is not None and figs["time_to_20db_s"] < 0.2
