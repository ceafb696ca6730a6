"""Figures of the seed's Tables 4-6 computed from saved results (never inside the time loop)."""
from __future__ import annotations

import numpy as np

from davi.model.params import ActuatorParams
from davi.model.params_base import ParameterError
from davi.model.results import SimulationResult


def zone_points(zones, sensor_names) -> dict[str, list[str]]:
    """cockpit and cabin from control.toml, global = every accelerometer; unknown names raise."""
    out = {"cockpit": list(zones.cockpit), "cabin": list(zones.cabin), "global": list(sensor_names)}
    for zone, points in out.items():
        missing = [p for p in points if p not in sensor_names]
        if missing:
            raise ParameterError(f"control.toml zones.{zone}: unknown points {missing} (known: {list(sensor_names)})")
    return out


def zone_rms(res: SimulationResult, zones: dict[str, list[str]]) -> dict[str, float]:
    """sqrt(mean over the zone's points and over the run of |a|², all three axes) [m/s²]."""
    mean_square = res.stat("mean_square", "sensor_acc")          # (Ns, 3), over every solver step
    out = {}
    for zone, points in zones.items():
        idx = [res.sensor_names.index(p) for p in points]
        out[zone] = float(np.sqrt(np.mean(np.sum(mean_square[idx], axis=1))))
    return out


def rms_change_pct(controlled: dict, passive: dict) -> dict[str, float]:
    """(RMS controlled / RMS passive - 1) x 100 per zone."""
    return {z: 100.0 * (controlled[z] / passive[z] - 1.0) for z in passive}


def actuator_figures(res: SimulationResult, p: ActuatorParams) -> dict[str, dict[str, float]]:
    """Tables 5-6 per actuator: max force [N], peak Joule power [W], mean power, voltage [V], current [A],
    from the run's statistics over every solver step (exact for compact files too)."""
    from davi.model.actuator import coil_figures       # here: the actuator's module loads compiled kernels (0.4 s)
    coil = coil_figures(p, res.stat("abs_max", "current"), res.stat("abs_max", "voltage"), res.stat("mean", "power"))
    figures = {"max_force_n": res.stat("abs_max", "actuator_force"), **coil}
    return {k: {name: float(v[i]) for i, name in enumerate(res.actuator_names)} for k, v in figures.items()}


def vertex_rms(fuselage_c: np.ndarray, qdd_second_moment: np.ndarray, columns: np.ndarray | None = None) -> np.ndarray:
    """(Nv,) RMS acceleration magnitude per mesh vertex [m/s²] from C (3 Nv, n) and E[q̈ q̈ᵀ] (n, n).

    ``columns``: the coordinates C's columns stand for, when C holds only those (the fuselage's
    own; the others' columns are zeros): the same RMS at a fraction of the products. The products
    are taken in C's dtype (float32 rows: twice as fast, 5e-6 relative, for the maps' colours)."""
    if columns is not None:
        qdd_second_moment = qdd_second_moment[np.ix_(columns, columns)]
    product = fuselage_c @ qdd_second_moment.astype(fuselage_c.dtype, copy=False)     # one BLAS product
    per_row = np.einsum("ij,ij->i", product, fuselage_c)
    return np.sqrt(np.maximum(per_row.reshape(-1, 3).sum(axis=1, dtype=float), 0.0))


def moving_rms(t: np.ndarray, y: np.ndarray, window: float) -> np.ndarray:
    """Moving RMS over ``window`` seconds of y (T, ...) along time (uniform steps); NaN for the first window."""
    n = max(int(round(window / max(t[1] - t[0], 1e-12))), 1)
    sq = np.cumsum(np.concatenate([np.zeros((1,) + y.shape[1:]), y * y]), axis=0)
    out = np.sqrt(np.maximum(sq[n:] - sq[:-n], 0.0) / n)
    return np.concatenate([np.full((n - 1,) + y.shape[1:], np.nan), out])


def demodulate(res: SimulationResult, harmonic: int, periods: int = 4) -> np.ndarray:
    """(T, Ns, 3) complex phasors of the accelerations at ``harmonic`` x bΩ: the mean of 2 a e^{-j h φ} over
    ``periods`` bΩ periods of rotor phase centred on each sample (trapezoidal in φ, window ends
    interpolated), so the other harmonics of bΩ cancel whatever the speed profile; shorter windows at
    the ends of the run."""
    out = demodulate_signals(res.phase, res.sensor_acc.reshape(len(res.phase), -1), harmonic, periods)
    return out.reshape(res.sensor_acc.shape)


def demodulate_signals(phi: np.ndarray, y: np.ndarray, harmonic: int = 1, periods: float = 4) -> np.ndarray:
    """(T, k) complex phasors of the signals y (T, k) at ``harmonic`` x the rotor phase ``phi`` (T,), as
    :func:`demodulate`."""
    z = 2.0 * y * np.exp(-1j * harmonic * phi)[:, None]
    cum = np.concatenate([np.zeros((1, z.shape[1]), dtype=complex),
                          np.cumsum(0.5 * (z[1:] + z[:-1]) * np.diff(phi)[:, None], axis=0)])
    half = np.pi * periods
    lo, hi = np.maximum(phi - half, phi[0]), np.minimum(phi + half, phi[-1])
    flat = cum.view(float)                  # (T, 2 k): each column's real and imaginary parts
    window = interp_columns(hi, phi, flat) - interp_columns(lo, phi, flat)
    return window.view(complex) / (hi - lo)[:, None]


def interp_columns(x: np.ndarray, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """(len(x), k): ``np.interp(x, xp, fp[:, i])`` for every column i of fp (T, k) at once (the
    bracket of each x found once for all columns; the same to round-off); xp increasing, x within
    [xp[0], xp[-1]]."""
    j = np.clip(np.searchsorted(xp, x, side="right") - 1, 0, len(xp) - 2)
    below, out = np.take(fp, j, axis=0), np.take(fp, j + 1, axis=0)
    out -= below
    out *= ((x - xp[j]) / (xp[j + 1] - xp[j]))[:, None]
    out += below
    return out


def harmonic_zone_rms(res: SimulationResult, zones: dict[str, list[str]], harmonic: int) -> dict[str, float]:
    """Zone RMS [m/s²] of one harmonic: sqrt(mean over points, axes and run of |phasor|² / 2), x 3 axes
    summed as in :func:`zone_rms`."""
    z = demodulate(res, harmonic)
    out = {}
    for zone, points in zones.items():
        idx = [res.sensor_names.index(p) for p in points]
        out[zone] = float(np.sqrt(np.mean(np.sum(np.abs(z[:, idx, :]) ** 2, axis=2)) / 2))
    return out


WINDOW_S, WINDOW_STEP_S, WINDOW_START_S = 0.5, 0.125, 1.0    # worst_window_change_db's windows


def window_levels(res: SimulationResult, zones: dict[str, list[str]], window: float = WINDOW_S,
                  step: float = WINDOW_STEP_S, start: float = WINDOW_START_S):
    """(window start times (W,), {zone: (W,) mean |a|² over the zone's points, three axes summed}) of one
    run over windows of ``window`` s starting every ``step`` s from ``start`` while they fit in the
    run (its stored histories): :func:`window_change_db`'s part that needs no other run."""
    t = res.time
    starts = np.arange(start, t[-1] - window + 1e-9, step) if len(t) >= 2 else np.zeros(0)
    lo, hi = np.searchsorted(t, starts), np.searchsorted(t, starts + window)
    levels = {}
    for zone, points in zones.items():
        idx = [res.sensor_names.index(p) for p in points]
        power = np.sum(res.sensor_acc[:, idx, :].astype(float) ** 2, axis=(1, 2)) / len(idx)
        cum = np.concatenate([[0.0], np.cumsum(power)])
        levels[zone] = (cum[hi] - cum[lo]) / np.maximum(hi - lo, 1)
    return starts, levels


def window_change_db(res: SimulationResult, passive: SimulationResult, zones: dict[str, list[str]],
                     window: float = WINDOW_S, step: float = WINDOW_STEP_S, start: float = WINDOW_START_S,
                     levels=None):
    """(window start times (W,), {zone: (W,) 20 log10(RMS controlled / RMS passive) [dB]}) over windows of
    ``window`` s starting every ``step`` s from ``start`` while they fit in both runs; the zone RMS as in
    :func:`zone_rms` (mean over the zone's points and the window of |a|², three axes), from the stored
    histories (both runs must share their time stamps). ``levels``: the two runs' :func:`window_levels`
    (controlled, passive) when already made."""
    t = res.time
    n = min(len(t), len(passive.time))
    if n < 2 or not np.allclose(t[:n], passive.time[:n], atol=1e-9):
        raise ValueError("window_change_db: the controlled and passive runs must share their time stamps")
    (starts, controlled), (starts_p, reference) = levels or (window_levels(r, zones, window, step, start)
                                                            for r in (res, passive))
    w = min(len(starts), len(starts_p))          # the windows in both runs (the same start times)
    return starts[:w], {zone: 10.0 * np.log10(np.maximum(controlled[zone][:w], 1e-300) /
                                              np.maximum(reference[zone][:w], 1e-300)) for zone in zones}


def worst_window_change_db(res: SimulationResult, passive: SimulationResult, zones: dict[str, list[str]],
                           levels=None) -> dict:
    """{zone: the largest :func:`window_change_db` [dB]} (None when the run is too short for a window);
    ``levels``: as for :func:`window_change_db`."""
    _, changes = window_change_db(res, passive, zones, levels=levels)
    return {z: (float(np.max(c)) if len(c) else None) for z, c in changes.items()}
