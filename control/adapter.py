"""FXLMS in the Exudyn time loop: the object the plant's pre-step hook calls (model.simulate.Controller)."""
from __future__ import annotations

import numpy as np

from davi.control.fxlms import Fxlms, mu_for_time_constant
from davi.control.secondary_path import SecondaryPath


class FxlmsController:
    """Reference from the rotor phase, Ŝ from the table at the current bΩ, one FXLMS step per time step.

    The hook passes the signals of the previous step (phase φ(t - h)) and wants the forces for
    the step ending at t (phase φ(t)); the force of a step appears in the signals read at the
    next one, so the measured path is Ŝ with no extra delay. ``mu`` follows the rotor speed so
    that the time constant stays ``time_constant_periods`` periods (normalised variant).
    """

    def __init__(self, path: SecondaryPath, step_size: float, time_constant_periods: float,
                 leak: float = 1.0, force_limit: float | None = None, switch_on_time: float = 0.0,
                 normalized: bool = True, mu_scale: float = 1.0, sensor_weights=None, mu: float | None = None):
        self.path, self.h = path, step_size
        self.channels = path.channels
        self.tau, self.mu_scale, self.fixed_mu = time_constant_periods, mu_scale, mu
        self.switch_on_time = switch_on_time
        if mu is not None and mu <= 0:
            raise ValueError(f"mu must be > 0, got {mu!r}")
        self.fxlms = Fxlms(n_actuators=path.table.shape[2], n_sensors=len(self.channels), mu=mu or 1.0,
                           leak=leak, sensor_weights=sensor_weights, normalized=normalized,
                           force_limit=force_limit)
        self._prev_phase = None
        self.zero = np.zeros(self.fxlms.n_actuators)
        self.log_t, self.log_w = [], []

    def update(self, t: float, phase: float, frequency_hz: float, signals: np.ndarray) -> np.ndarray:
        prev, self._prev_phase = self._prev_phase, phase
        if t < self.switch_on_time or prev is None:
            return self.zero
        s_hat = self.path(frequency_hz)
        if self.fixed_mu is None:
            n = 1.0 / (frequency_hz * self.h)
            self.fxlms.mu = self.mu_scale * mu_for_time_constant(self.tau, n)
        y = self.fxlms.step(prev, s_hat, signals, phase_out=phase)
        self.log_t.append(t)
        self.log_w.append(self.fxlms.weights)
        return y

    def state_history(self) -> tuple[np.ndarray, np.ndarray]:
        """(times (K,), weights (K, 2 R): w_FR0, w_FR1, w_FL0, ...) recorded while the controller was on."""
        return np.asarray(self.log_t), np.asarray(self.log_w).reshape(-1, 2 * self.fxlms.n_actuators)
