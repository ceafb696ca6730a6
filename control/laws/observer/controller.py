"""The hub-load observer (control/laws/observer/phasor.py) as a sampled controller in the time loop.

Same sampling, reference, hold, delays and logs as every law (:class:`~davi.control.laws.common.sampled.SampledController`)
(its Ŝ carries every known delay); besides Ŝ it has a model primary path P(f) from the six hub-load
components to its error sensors, from the same linearised plant as Ŝ, times the one-step read delay
e^{-jωh} (the error read at a sample is that of the step before). The path error of
``[fxlms] path_error_gain_db`` / ``path_error_phase_deg`` is on Ŝ only.
"""
from __future__ import annotations

import numpy as np

from davi.control.laws.common.sampled import SampledController
from davi.control.laws.common.secondary_path import SecondaryPath
from davi.control.laws.observer.phasor import PhasorObserver


class ObserverController(SampledController):
    """Sampled hub-load observer: ``path`` as for SampledController, ``primary`` from
    :func:`~davi.control.laws.common.secondary_path.primary_path`;
    ``start_gain`` / ``start_periods``: the observer's start-up floor, used only when the controller
    starts with the run (``switch_on_time`` 0: the plant at rest, the load fading in)."""

    def __init__(self, path: SecondaryPath, primary: SecondaryPath, step_size: float,
                 time_constant_periods: float, source_reg: float, effort_reg: float,
                 force_limit: float | None = None, switch_on_time: float = 0.0, transient=None,
                 slow_time_constant_periods: float | None = None, start_gain: float | None = None,
                 start_periods: float = 1.0, **sampling):
        super().__init__(path, step_size, switch_on_time, **sampling)
        self.primary = primary
        for k in self.harmonics:
            primary(primary.freq_hz[0], k)
        self.law = PhasorObserver(self.harmonics, path.table.shape[2], len(self.channels),
                                    primary.table.shape[2], time_constant_periods, source_reg, effort_reg,
                                    force_limit, transient=transient, sample_period=1.0 / self.sample_rate_hz,
                                    slow_time_constant_periods=slow_time_constant_periods,
                                    start_gain=start_gain if start_gain and switch_on_time <= 0.0 else None,
                                    start_periods=start_periods)

    def effort_weights(self, frequency_hz: float) -> list[float]:
        """β_h of each harmonic at bΩ = ``frequency_hz`` (the observer's effort weight)."""
        return [self.law.effort_weight(s) for s in self.s_hats(frequency_hz)]

    def control_step(self, phase_hat: float, f_hat: float, signals: np.ndarray) -> np.ndarray:
        return self.law.step(phase_hat, signals, lambda: (
            f_hat, self.s_hats(f_hat), [self.primary(f_hat, k) for k in self.harmonics],
            [complex(self.path_factor(k * f_hat)) for k in self.harmonics]))
