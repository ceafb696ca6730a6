"""The observer controller in the loop (coarse preset, linear engine): the seats' tone cancelled fast,
and the seed's FXLMS still selectable beside it."""
import re

import numpy as np
import pytest

from davi.control.runs import RunSpec, run_one
from davi.control.tone import tone_figures
from davi.model.paths import data_dir
from davi.model.results import SimulationResult


def control_with(tmp_path, **keys):
    text = (data_dir() / "control.toml").read_text()
    for k, v in keys.items():
        text, n = re.subn(rf"^{k} = [^#\n]*", f"{k} = {v}  ", text, flags=re.M)
        assert n == 1, k
    path = tmp_path / "control.toml"
    path.write_text(text)
    return str(path)


def seats_tone(tmp_path, algorithm):
    cf = control_with(tmp_path, algorithm=f'"{algorithm}"')
    info = run_one(RunSpec("controller_1", "1", str(tmp_path / f"{algorithm}.npz"), preset="coarse", control_file=cf,
                           case="tone", tone_hz=17.0, switch_on=1.5, duration=5.0, engine="linear", progress=False))
    assert info["status"] == "completed"
    res = SimulationResult.load(info["path"])
    assert res.meta["algorithm"] == algorithm
    figs = tone_figures(res, 1.5)
    print(f"{algorithm}: attenuation {np.round(figs['attenuation_db'], 1)} dB, bΩ -20 dB after "
          f"{figs['time_to_20db_s']} s, raw {figs['time_to_20db_raw_s']} s")
    return res, figs


def test_seats_tone_observer_beats_fxlms(tmp_path):
    """Measured (coarse): observer -29.9 dB, bΩ -20 dB after 2.06 s; FXLMS -25.8 dB after 2.30 s."""
    res, obs = seats_tone(tmp_path, "observer")
    _, fx = seats_tone(tmp_path, "fxlms")
    assert res.controller_state.shape[1] == 8               # the commands logged as weights (R, 2)
    assert max(obs["attenuation_db"]) < -25.0
    assert fx["time_to_20db_s"] is not None and obs["time_to_20db_s"] is not None
    assert obs["time_to_20db_s"] < fx["time_to_20db_s"] < 4.0


def sweep_change(tmp_path, algorithm, controller="3", duration=5.0):
    """Global RMS change vs passive [%] and the worst 0.5 s window [dB] of a short coarse sweep."""
    from davi.control.config import load_control
    from davi.control.metrics import rms_change_pct, worst_window_change_db, zone_points, zone_rms
    cf = control_with(tmp_path, algorithm=f'"{algorithm}"')
    base = dict(preset="coarse", control_file=cf, duration=duration, engine="linear", progress=False)
    passive = SimulationResult.load(run_one(RunSpec("passive", None, str(tmp_path / "p.npz"), **base))["path"])
    info = run_one(RunSpec(f"controller_{controller}", controller, str(tmp_path / f"{algorithm}.npz"), **base))
    assert info["status"] == "completed"
    res = SimulationResult.load(info["path"])
    zones = zone_points(load_control(cf).zones, passive.sensor_names)
    change = rms_change_pct(zone_rms(res, zones), zone_rms(passive, zones))["global"]
    worst = worst_window_change_db(res, passive, zones)["global"]
    print(f"{algorithm}: global {change:+.1f} %, worst window {worst:+.2f} dB")
    return change, worst


def test_sweep_estimator_tracks_where_fxlms_lags(tmp_path):
    """The fittings' sweep (coarse, 5 s: 15 -> 19 Hz at 0.8 Hz/s, twice the study's rate). Measured: estimator
    -74.6 % with every window below passive (worst -11.4 dB), FXLMS -34.8 % (worst +1.3 dB)."""
    est, est_worst = sweep_change(tmp_path, "estimator")
    fx, _ = sweep_change(tmp_path, "fxlms")
    assert est < -65.0 and est < fx - 25.0
    assert est_worst < 0.0
