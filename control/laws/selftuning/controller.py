"""The self-tuning law (control.laws.selftuning.law) as a sampled controller in the time loop.

Same sampling, reference, hold, delays and logs as every law
(:class:`~davi.control.laws.common.sampled.SampledController`). Its Ŝ (the controller's model, with
every known delay) is read once, as the identifier's prior at the first period's bΩ; a followed law
(``inner``, another law's controller on the same model) runs inside it until the supervisor's first
intervention. Nothing of the true plant is read.
"""
from __future__ import annotations

import numpy as np

from davi.control.laws.common.sampled import SampledController
from davi.control.laws.common.secondary_path import SecondaryPath
from davi.control.laws.selftuning.law import SelfTuningLaw


class SelfTuningController(SampledController):
    """``path``: the model's secondary-path table; ``inner``: the followed law's controller or None;
    ``law_options``: SelfTuningLaw's keyword arguments (SelfTuningParams.options)."""

    def __init__(self, path: SecondaryPath, step_size: float, force_limit: float, switch_on_time: float = 0.0,
                 inner: SampledController | None = None, law_options: dict | None = None, **sampling):
        super().__init__(path, step_size, switch_on_time, **sampling)
        self.law = SelfTuningLaw(self.harmonics, path.table.shape[2], len(self.channels), force_limit=force_limit,
                                 inner=inner, **(law_options or {}))
        self._paths = (None, None)

    def update(self, t: float, phase: float, frequency_hz: float, signals: np.ndarray) -> np.ndarray:
        self.law.time = t
        return super().update(t, phase, frequency_hz, signals)

    def commands_ahead(self, t, phase, frequency_hz):
        self.law.time = float(t[0])
        return super().commands_ahead(t, phase, frequency_hz)

    def effort_weights(self, frequency_hz: float) -> list[float]:
        """β_h of each harmonic at bΩ = ``frequency_hz`` on the model's Ŝ (what the bounds compare with)."""
        return [self.law.effort_weight(s, np.ones(s.shape[0])) for s in self.s_hats(frequency_hz)]

    def _s_hats(self, f_hat: float) -> list[np.ndarray]:
        if self._paths[0] != f_hat:
            self._paths = (f_hat, self.s_hats(f_hat))
        return self._paths[1]

    def control_step(self, phase_hat: float, f_hat: float, signals: np.ndarray) -> np.ndarray:
        return self.law.step(phase_hat, f_hat, signals, lambda: self._s_hats(f_hat))

    def free_samples(self) -> int:
        return self.law.free_samples()

    def law_read_ahead(self, signals: np.ndarray) -> None:
        self.law.read_ahead(signals)

    def periods(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per period of the run: (bΩ (K,) [Hz], whether the followed law commanded (K,), the identified
        path of the first harmonic (K, E, R), the probe (K, H, R) [N])."""
        log = self.law.period_log
        E, R, H = len(self.channels), self.law.n_actuators, len(self.harmonics)
        if not log:
            return np.zeros(0), np.zeros(0, bool), np.zeros((0, E, R), complex), np.zeros((0, H, R), complex)
        return (np.array([p[0] for p in log]), np.array([p[1] for p in log]),
                np.array([p[2][0] for p in log]), np.array([p[3] for p in log]))

    def report(self) -> dict:
        """The law's part of the run's metadata: the supervisor's interventions, when the loop took
        over from the followed law, the excitation and the channels found dead."""
        law = self.law
        ex = np.asarray(law.excitation_log, dtype=float).reshape(-1, 3)
        took = next((e["t_s"] for e in law.interventions if e["action"].startswith("take over")), None)
        return {"supervisor": list(law.interventions),
                "self_tuning": {
                    "followed": None if law.inner is None else type(law.inner).__name__,
                    "took_over_at_s": took if law.inner is not None else 0.0,
                    "worst_spread_p50": float(np.median(ex[:, 1])) if len(ex) else None,
                    "worst_spread_max": float(ex[:, 1].max()) if len(ex) else None,
                    "probe_active_fraction": float(np.mean(ex[:, 2] > 0)) if len(ex) else 0.0,
                    "probe_max_n": float(ex[:, 2].max()) if len(ex) else 0.0,
                    "dead_channels": [c for c, d in zip(self.channels, law.dead) if d]}}
