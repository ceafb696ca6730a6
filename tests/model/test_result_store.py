"""Result files: compact (thinned float32 histories + exact statistics) vs full (every step)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from davi.control.metrics import actuator_figures, zone_rms
from davi.model.params import load_scenario
from davi.model.results import COMPACT_RATE_HZ, SimulationResult, history_statistics

SIZE_GOAL_BYTES = 5_000_000      # per 10 s run, compact


def _result(n_t=4001, n=9, dt=5e-4, seed=0) -> SimulationResult:
    rng = np.random.default_rng(seed)
    t = np.arange(n_t) * dt
    z = lambda *s: rng.standard_normal(s)
    return SimulationResult(
        time=t, sensor_names=["a", "b", "c"], sensor_acc=z(n_t, 3, 3), actuator_names=["FR", "FL", "RR", "RL"],
        actuator_force=z(n_t, 4), actuator_velocity=z(n_t, 4), strut_force=z(n_t, 4), current=z(n_t, 4),
        voltage=z(n_t, 4), power=z(n_t, 4), hub_load=z(n_t, 6), frequency_hz=17 + 0 * t, phase=2 * np.pi * 17 * t,
        error_sensor_names=["a:z"], error_signals=z(n_t, 1), q=z(n_t, n).astype(np.float32),
        qdd_second_moment=np.cov(z(n, 50)), controller_time=t, controller_state=z(n_t, 8),
        meta={"label": "x", "status": "completed"})


def test_compact_thins_to_the_stated_rate_and_keeps_exact_statistics(tmp_path):
    res = _result()
    full = SimulationResult.load(res.save(tmp_path / "full", store="full"))
    compact = SimulationResult.load(res.save(tmp_path / "compact"))       # compact is the default
    assert compact.meta["store"] == "compact" and full.meta["store"] == "full"
    step = compact.time[1] - compact.time[0]
    assert step == pytest.approx(1 / COMPACT_RATE_HZ) and compact.meta["stored_step_s"] == pytest.approx(step)
    assert len(compact.time) == len(res.time[::8]) and compact.q.shape == (len(compact.time), 9)
    assert compact.controller_state.shape == (len(compact.time), 8)
    np.testing.assert_allclose(compact.sensor_acc, res.sensor_acc[::8], rtol=1e-6, atol=1e-6)   # float32 samples
    # full keeps every step in float64, as before
    assert np.array_equal(full.time, res.time) and np.array_equal(full.sensor_acc, res.sensor_acc)
    assert np.array_equal(full.q, res.q) and full.sensor_acc.dtype == np.float64
    # the statistics of both files are those of every step, exactly
    exact = history_statistics(res)
    for key, value in exact.items():
        assert np.array_equal(compact.stats[key], value) and np.array_equal(full.stats[key], value), key
    assert np.array_equal(compact.qdd_second_moment, res.qdd_second_moment)
    zones = {"cockpit": ["a", "b"], "global": ["a", "b", "c"]}
    assert zone_rms(compact, zones) == zone_rms(full, zones) == zone_rms(res, zones)
    # and they are what the thinned histories alone would not give
    thinned = dataclasses.replace(compact, stats=None)
    assert zone_rms(thinned, zones) != zone_rms(res, zones)
    act = load_scenario().actuator
    assert actuator_figures(compact, act) == actuator_figures(full, act) == actuator_figures(res, act)
    assert (tmp_path / "compact.npz").stat().st_size < 0.25 * (tmp_path / "full.npz").stat().st_size


def test_unknown_store_is_refused(tmp_path):
    with pytest.raises(ValueError, match="store 'tiny': use one of compact, full"):
        _result(n_t=10).save(tmp_path / "x", store="tiny")
    assert not list(tmp_path.iterdir())


def test_files_without_statistics_still_load(tmp_path):
    """Results written before the statistics existed: computed from their (every-step) histories."""
    res = _result(n_t=50)
    path = res.save(tmp_path / "old", store="full")
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files if not k.startswith("stat.")}
    np.savez(path, **arrays)
    back = SimulationResult.load(path)
    assert back.stats is None
    np.testing.assert_array_equal(back.stat("abs_max", "current"), np.max(np.abs(res.current), axis=0))


@pytest.mark.slow
def test_a_10_s_coarse_run_stays_under_the_size_goal(tmp_path):
    """The largest result of the study (controller 6: 23 error channels, 8 weights) for the whole 10 s sweep."""
    from davi.control.runs import RunSpec, run_one
    from davi.viewer.artifacts import load_result
    info = run_one(RunSpec("controller_6", "6", str(tmp_path / "controller_6.npz"), "coarse", progress=False))
    assert info["status"] == "completed"
    size = (tmp_path / "controller_6.npz").stat().st_size
    print(f"10 s coarse compact result (controller 6): {size / 1e6:.2f} MB")
    assert size <= SIZE_GOAL_BYTES
    res = SimulationResult.load(tmp_path / "controller_6.npz")
    assert res.time[-1] == pytest.approx(10.0, abs=5e-3) and len(res.error_sensor_names) == 23
    viewer = load_result(tmp_path / "controller_6.npz")          # the viewer's validator accepts it
    assert viewer.q.shape == res.q.shape and viewer.meta["store"] == "compact"
