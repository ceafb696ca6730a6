"""The hub-load estimator: the hub load fitted by least squares on the model's time responses, the
command that cancels it under an effort weight."""
from __future__ import annotations

from davi.control.laws.estimator.params import EstimatorParams
from davi.control.laws.law import Law, LawInputs


def build(inputs: LawInputs, params: EstimatorParams):
    """The :class:`~davi.control.laws.estimator.controller.EstimatorController` of ``inputs``."""
    from davi.control.laws.common.secondary_path import primary_path
    from davi.control.laws.estimator.controller import EstimatorController, unit_response_model
    from davi.model.actuator import CurrentAmplifier
    f, sc = inputs.sampling, inputs.scenario
    h = sc.solver.step_size
    primary = primary_path(inputs.model_lp, inputs.channels, f.band_hz, f.band_points, f.harmonics, h)
    model = unit_response_model(inputs.model_lp, inputs.channels, h, CurrentAmplifier(sc.actuator, h).a)
    return EstimatorController(inputs.path, primary, model, h, params.memory_periods, params.update_samples,
                               params.source_reg, params.effort_reg, params.band_hz, params.gain,
                               params.start_gain, params.start_periods, force_limit=f.force_limit,
                               switch_on_time=inputs.switch_on, **inputs.sampling_args)


LAW = Law("estimator", EstimatorParams, "estimator", build,
          "the hub-load estimator on the model's time responses (control/laws/estimator/load_estimator.py)",
          legacy_prefix="estimator_")
