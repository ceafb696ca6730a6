"""Cross-checks of the linearised plant: passive transmissibility notch and linear vs nonlinear."""
from __future__ import annotations

import dataclasses

import numpy as np

from .build import Plant
from .linear import LinearPlant, accelerance, frequency_response
from .modes import sensor_zone
from .simulate import simulate

HUB_FZ = 2   # column of B_hub


def transmissibility(lp: LinearPlant, freq_hz: np.ndarray) -> dict:
    """Passive response to a unit vertical hub force over ``freq_hz``.

    ``transmissibility``: |sum of the four vertical fitting forces| / |hub force| (the
    suspension path into the airframe); ``cabin_accelerance``: RMS over the cabin points of
    |a| per newton [m/s²/N]; notches are the minima of each within the band.
    """
    b = lp.B_hub[:, [HUB_FZ]]
    q = frequency_response(lp, freq_hz, b)[:, :, 0]                 # (F, n)
    w = 2 * np.pi * np.asarray(freq_hz)
    k_fit = lp.fitting_stiffness + 1j * w * lp.fitting_damping
    fit = k_fit[:, None] * (q @ lp.C_fitting.T)                    # (F, 4)
    t = np.abs(fit.sum(axis=1))
    cabin = [i for i, n in enumerate(lp.sensor_names) if sensor_zone(n) == "cabin"]
    acc = np.abs((-(w ** 2))[:, None] * (q @ lp.C_acc.T)).reshape(len(w), -1, 3)
    cab = np.sqrt(np.mean(np.sum(acc[:, cabin] ** 2, axis=2), axis=1))
    glob = np.sqrt(np.mean(np.sum(acc ** 2, axis=2), axis=1))
    return {"freq_hz": np.asarray(freq_hz), "transmissibility": t, "cabin_accelerance": cab,
            "global_accelerance": glob, "notch_hz": float(freq_hz[np.argmin(t)]),
            "cabin_notch_hz": float(freq_hz[np.argmin(cab)])}


def fit_harmonic(t: np.ndarray, y: np.ndarray, freq_hz: float) -> np.ndarray:
    """Complex amplitudes Y (per column) of y ≈ Re(Y e^{jωt}) + a + b t, least squares."""
    w = 2 * np.pi * freq_hz
    basis = np.column_stack([np.cos(w * t), -np.sin(w * t), np.ones_like(t), t - t.mean()])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return coef[0] + 1j * coef[1]


def tone_run(plant: Plant, freq_hz: float = 17.0, duration: float = 5.0, progress: bool = False,
             engine: str = "exudyn", linear_model=None):
    """Passive run (nonlinear by default, ``engine`` of :func:`simulate`) with the load case's harmonic-1
    hub load as a fixed tone, faded in over 1 s."""
    s = plant.scenario
    load = dataclasses.replace(s.rotor_load, case="tone", tone_hz=freq_hz, duration=duration,
                               ramp_time=1.0, amplitudes_2=(0.0,) * 6)
    tone_plant = dataclasses.replace(plant, scenario=dataclasses.replace(s, rotor_load=load))
    return simulate(tone_plant, None, duration=duration, label=f"tone {freq_hz:g} Hz", progress=progress,
                    engine=engine, linear_model=linear_model)


def linear_vs_nonlinear(plant: Plant, lp: LinearPlant, sensors: list[str], freq_hz: float = 17.0,
                        duration: float = 5.0, window: float = 1.5, progress: bool = False, res=None) -> dict:
    """Steady state of a nonlinear passive tone run against the linear accelerance (vertical axis).

    The last ``window`` seconds are fitted at ``freq_hz``; ``res`` reuses an existing :func:`tone_run`.
    """
    res = res if res is not None else tone_run(plant, freq_hz, duration, progress)
    keep = res.time >= res.time[-1] - window
    idx = [res.sensor_names.index(n) for n in sensors]
    measured = fit_harmonic(res.time[keep], res.sensor_acc[keep][:, idx, 2], freq_hz)
    load = plant.scenario.rotor_load
    phasor = np.array(load.amplitudes) * np.exp(-1j * np.radians(load.phases_deg))
    rows = lp.C_acc[[3 * lp.sensor_names.index(n) + 2 for n in sensors]]
    predicted = accelerance(lp, np.array([freq_hz]), lp.B_hub, rows)[0] @ phasor
    amp_err = np.abs(np.abs(measured) / np.abs(predicted) - 1)
    ph_err = np.degrees(np.abs(np.angle(measured / predicted)))
    return {"frequency_hz": freq_hz, "sensors": list(sensors),
            "nonlinear_amplitude": np.abs(measured).tolist(), "linear_amplitude": np.abs(predicted).tolist(),
            "amplitude_rel_error": amp_err.tolist(), "phase_error_deg": ph_err.tolist(),
            "nonlinear_re_im": np.column_stack([measured.real, measured.imag]).tolist(),
            "linear_re_im": np.column_stack([predicted.real, predicted.imag]).tolist(),
            "max_amplitude_rel_error": float(amp_err.max()), "max_phase_error_deg": float(ph_err.max()),
            "wall_time_s": res.meta["wall_time_s"]}
