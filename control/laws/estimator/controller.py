"""The hub-load estimator (control/laws/estimator/load_estimator.py) as a sampled controller in the time loop.

Same sampling, reference, hold, delays and logs as every law (:class:`~davi.control.laws.common.sampled.SampledController`).
Besides Ŝ it has the primary path P(f) (control/laws/common/secondary_path.py) and a time-domain
copy of the linearised plant from the same model as Ŝ (:func:`unit_response_model`): the modal form
of model/state_space.py at the integration step, the hub load on a first-order hold, the actuator
force held over each step behind the amplifier's first-order current loop, the error channels read
as the engines read them. The path error of ``[fxlms] path_error_gain_db`` / ``path_error_phase_deg``
is on the controller's model only (Ŝ and the command it believes the plant receives).
"""
from __future__ import annotations

import numpy as np

from davi.control.laws.common.sampled import SampledController
from davi.control.laws.estimator.stretch import Stretches, eligible      # its kernel loaded with the module (model/jit.py)
from davi.control.laws.estimator.load_estimator import LoadEstimator, UnitResponseModel
from davi.control.laws.common.secondary_path import SecondaryPath


def unit_response_model(lp, channels, step_size: float, amplifier_gain: float = 1.0,
                        dynamic_hz: float | None = 100.0, force_hold: str = "foh") -> UnitResponseModel:
    """The controller's time-domain model of the linearised plant ``lp`` on ``channels`` at ``step_size``:
    the elastic modes below ``dynamic_hz`` stepped, the others (and the overdamped ones) in their
    quasi-static periodic steady state at bΩ (None: every mode stepped). ``force_hold``: the actuator
    force between samples as the Exudyn integrator sees it, its step-end values interpolated ("foh":
    the trapezoidal rule takes the load at both ends of a step), or held ("zoh").
    """
    from davi.model.engine_linear import HUB_HOLD, channel_rows
    from davi.model.state_space import ModalSystem
    sys = ModalSystem.of(lp, step_size)
    hub = sys.inputs(lp.B_hub, HUB_HOLD)
    act = sys.inputs(lp.B_act, force_hold)
    n_hub = lp.B_hub.shape[1]
    rows = sys.outputs(**channel_rows(lp, channels), B=np.hstack([lp.B_hub, lp.B_act]))
    sees_rigid = rows.Yr.size and np.abs(rows.Yr).max() > 0.0
    rigid = (sys.Phi_r, hub.Gr0, hub.Gr1, act.Gr1, rows.Yr) if sees_rigid else None
    f = sys.lam.imag / (2 * np.pi)
    keep = np.ones(len(f), dtype=bool) if dynamic_hz is None else (f > 0) & (f < dynamic_hz)
    parts = [(sys.Ez[k], hub.Gz0[k], hub.Gz1[k], act.Gz1[k], np.ascontiguousarray(rows.Yz[:, k]), act.Gz0[k])
             for k in (keep, ~keep)]
    residual = parts[1] if (~keep).any() else None
    return UnitResponseModel(*parts[0][:4], parts[0][4], rows.Yu[:, :n_hub], rows.Yu[:, n_hub:],
                             step_size, float(amplifier_gain), rigid, residual,
                             None if force_hold == "zoh" else parts[0][5])


def free_modes(model: UnitResponseModel, primary: SecondaryPath, low_hz: float = 1.0, factor: float = 2.0) -> np.ndarray:
    """Indices of the elastic modes between ``low_hz`` and ``factor`` x the top of the band: the modes whose
    free decay the estimate carries (an unknown initial state of the structure, e.g. after the load's onset)."""
    f = np.abs(np.log(model.ez).imag) / (2 * np.pi * model.step_size)
    return np.flatnonzero((f > low_hz) & (f < factor * primary.freq_hz[-1]) & (np.log(model.ez).imag > 0))


class EstimatorController(SampledController):
    """Sampled hub-load estimator: ``path`` as for SampledController, ``primary`` the primary path P(f)
    (control.laws.common.secondary_path.primary_path), ``model`` from :func:`unit_response_model`. A controller
    switched on after the start (``switch_on_time`` > 0: onto a steady tone) starts its model in the
    periodic steady state, one started with the run (plant at rest) from rest."""

    def __init__(self, path: SecondaryPath, primary: SecondaryPath, model: UnitResponseModel, step_size: float,
                 memory_periods: float, update_samples: int, source_reg: float, effort_reg: float, band_hz: float,
                 gain: float = 0.15, start_gain: float | None = None, start_periods: float = 15.0,
                 force_limit: float | None = None, switch_on_time: float = 0.0, path_error: complex = 1.0,
                 **sampling):
        super().__init__(path, step_size, switch_on_time, path_error=path_error, **sampling)
        self.primary = primary
        for k in self.harmonics:
            primary(primary.freq_hz[0], k)
        mid = primary(0.5 * (primary.freq_hz[0] + primary.freq_hz[-1]), self.harmonics[0])
        norms = np.linalg.norm(mid, axis=0)
        scale = 1.0 / np.maximum(norms, 1e-12 * norms.max(initial=1.0))     # unit primary-path norm per component
        self.law = LoadEstimator(model, self.harmonics, len(self.channels), memory_periods, update_samples,
                                   source_reg, effort_reg, force_limit, path_error=path_error,
                                   steps_per_sample=self.m, delay_samples=self.delay, column_scale=scale,
                                   band_hz=band_hz, free_modes=free_modes(model, primary),
                                   gain=gain, start_gain=start_gain if switch_on_time <= 0.0 else None,
                                   start_periods=start_periods)

    def effort_weights(self, frequency_hz: float) -> list[float]:
        """β_h of each harmonic at bΩ = ``frequency_hz`` (the estimator's effort weight)."""
        return [self.law.effort_weight(s) for s in self.s_hats(frequency_hz)]

    def paths_at(self, f_hat: float) -> tuple[list, list]:
        """(Ŝ, P) of each harmonic at bΩ = ``f_hat``: what the estimator's update reads."""
        return self.s_hats(f_hat), [self.primary(f_hat, k) for k in self.harmonics]

    def control_step(self, phase_hat: float, f_hat: float, signals: np.ndarray) -> np.ndarray:
        return self.law.step(phase_hat, f_hat, signals, lambda: self.paths_at(f_hat))

    def free_samples(self) -> int:
        """The samples until the estimator's next update: their commands need no error."""
        return self.law.free_samples()

    def law_read_ahead(self, signals: np.ndarray) -> None:
        self.law.read_ahead(signals, self.paths_at)

    def stretches(self, plant):
        """The compiled loop over the blocks between two tachometer pulses on the linear engine's
        ``plant`` (model.engine_block.BlockPlant), or None where it does not apply
        (control/laws/estimator/stretch.py)."""
        return Stretches(self, plant) if eligible(self) else None
