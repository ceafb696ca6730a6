"""The hub-load observer (control.observer) as a sampled controller in the time loop.

Same sampling, reference, hold, delays and logs as :class:`~davi.control.adapter.FxlmsController`
(its Ŝ carries every known delay); besides Ŝ it has a model primary path P(f) from the six hub-load
components to its error sensors, from the same linearised plant as Ŝ, times the one-step read delay
e^{-jωh} (the error read at a sample is that of the step before). The path error of
``[fxlms] path_error_gain_db`` / ``path_error_phase_deg`` is on Ŝ only.
"""
from __future__ import annotations

import numpy as np

from davi.control.adapter import FxlmsController
from davi.control.observer import PhasorObserver
from davi.control.secondary_path import SecondaryPath, channel_response


def primary_path(lp, channels, band_hz, points: int, harmonics, step_size: float) -> SecondaryPath:
    """P(f) of each harmonic on the bΩ table of Ŝ: D = P F (E, 6) for hub-load phasors F, with the read delay."""
    freq = np.linspace(band_hz[0], band_hz[1], points)
    tables = {int(h): channel_response(lp, channels, h * freq, lp.B_hub) for h in harmonics}
    return SecondaryPath.from_tables(channels, freq, tables).scaled(
        lambda f: np.exp(-2j * np.pi * np.asarray(f) * step_size))


class ObserverController(FxlmsController):
    """Sampled hub-load observer: ``path`` as for FxlmsController, ``primary`` from :func:`primary_path`;
    ``start_gain`` / ``start_periods``: the observer's start-up floor, used only when the controller
    starts with the run (``switch_on_time`` 0: the plant at rest, the load fading in)."""

    def __init__(self, path: SecondaryPath, primary: SecondaryPath, step_size: float,
                 time_constant_periods: float, source_reg: float, effort_reg: float,
                 force_limit: float | None = None, switch_on_time: float = 0.0, transient=None,
                 slow_time_constant_periods: float | None = None, start_gain: float | None = None,
                 start_periods: float = 1.0, **sampling):
        super().__init__(path, step_size, time_constant_periods, force_limit=force_limit,
                         switch_on_time=switch_on_time, **sampling)
        self.primary = primary
        for k in self.harmonics:
            primary(primary.freq_hz[0], k)
        self.fxlms = PhasorObserver(self.harmonics, path.table.shape[2], len(self.channels),
                                    primary.table.shape[2], time_constant_periods, source_reg, effort_reg,
                                    force_limit, transient=transient, sample_period=1.0 / self.sample_rate_hz,
                                    slow_time_constant_periods=slow_time_constant_periods,
                                    start_gain=start_gain if start_gain and switch_on_time <= 0.0 else None,
                                    start_periods=start_periods)

    def effort_weights(self, frequency_hz: float) -> list[float]:
        """β_h of each harmonic at bΩ = ``frequency_hz`` (the observer's effort weight)."""
        return [self.fxlms.effort_weight(s) for s in self.s_hats(frequency_hz)]

    def control_step(self, phase_hat: float, f_hat: float, signals: np.ndarray) -> np.ndarray:
        return self.fxlms.step(phase_hat, signals, lambda: (
            f_hat, self.s_hats(f_hat), [self.primary(f_hat, k) for k in self.harmonics],
            [complex(self.path_factor(k * f_hat)) for k in self.harmonics]))
