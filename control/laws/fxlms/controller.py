"""The seed's FXLMS as a sampled controller in the time loop (control/laws/common/sampled.py: the
sampling, reference, hold and delays it shares with the other laws)."""
from __future__ import annotations

import numpy as np

from davi.control.laws.common.sampled import SampledController
from davi.control.laws.common.secondary_path import SecondaryPath
from davi.control.laws.fxlms.harmonics import HarmonicsFxlms
from davi.control.laws.fxlms.lms import leak_effort_weight, mu_for_time_constant


class FxlmsController(SampledController):
    """Sampled FXLMS of one or more harmonics: Ŝ from the table at the estimated bΩ, ZOH outputs.

    ``mu`` follows the estimated rotor speed so that the time constant stays ``time_constant_periods``
    periods of bΩ for every harmonic (normalised variant).
    """

    def __init__(self, path: SecondaryPath, step_size: float, time_constant_periods: float,
                 leak: float = 1.0, force_limit: float | None = None, switch_on_time: float = 0.0,
                 normalized: bool = True, mu_scale: float = 1.0, sensor_weights=None, mu: float | None = None,
                 **sampling):
        super().__init__(path, step_size, switch_on_time, **sampling)
        self.tau, self.mu_scale, self.fixed_mu = time_constant_periods, mu_scale, mu
        if mu is not None and mu <= 0:
            raise ValueError(f"mu must be > 0, got {mu!r}")
        self.law = HarmonicsFxlms(self.harmonics, n_actuators=path.table.shape[2], n_sensors=len(self.channels),
                                  mu=mu or 1.0, leak=leak, sensor_weights=sensor_weights, normalized=normalized,
                                  force_limit=force_limit)
        # (bΩ estimate, its mu, its Ŝ list): the tachometer's estimate holds between pulses, so the
        # samples in between share them (the Ŝ arrays are read, never written, by the steps)
        self._at = (None, None, None)

    def mu_for(self, frequency_hz: float) -> float:
        """The step size at bΩ = ``frequency_hz``: τ periods of bΩ at the controller's rate."""
        if self.fixed_mu is not None:
            return self.fixed_mu
        return self.mu_scale * mu_for_time_constant(self.tau, self.sample_rate_hz / frequency_hz)

    def effort_weights(self, frequency_hz: float) -> list[float]:
        """β_h = 2 (1 - α) / mu_eff,h of each harmonic at bΩ = ``frequency_hz``: the effort weight the
        leak implies (:func:`~davi.control.laws.fxlms.lms.leak_effort_weight`)."""
        mu = self.law.mu
        self.law.mu = self.mu_for(frequency_hz)
        mus = self.law.effective_mus(self.s_hats(frequency_hz))
        self.law.mu = mu
        return [leak_effort_weight(m, self.law.cores[0].leak) for m in mus]

    def control_step(self, phase_hat: float, f_hat: float, signals: np.ndarray) -> np.ndarray:
        f_last, mu, s_hats = self._at
        if f_hat != f_last or self.law.mu != mu:
            mu, s_hats = self.mu_for(f_hat), self.s_hats(f_hat)
            self.law.mu = mu
            self._at = (f_hat, self.law.mu, s_hats)
        return self.law.step(phase_hat, s_hats, signals)
