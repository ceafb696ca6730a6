"""The quasi-static hub-load observer: the hub load estimated from the demodulated errors, the
command that cancels it under an effort weight."""
from __future__ import annotations

from davi.control.laws.law import Law, LawInputs
from davi.control.laws.observer.params import ObserverParams


def build(inputs: LawInputs, params: ObserverParams):
    """The :class:`~davi.control.laws.observer.controller.ObserverController` of ``inputs``."""
    from davi.control.laws.common.secondary_path import primary_path
    from davi.control.laws.observer.controller import ObserverController
    from davi.control.laws.observer.transient import transient_model
    f, h = inputs.sampling, inputs.scenario.solver.step_size
    primary = primary_path(inputs.model_lp, inputs.channels, f.band_hz, f.band_points, f.harmonics, h)
    transient = transient_model(inputs.model_lp, inputs.channels) if params.transient_model else None
    return ObserverController(inputs.path, primary, h, params.time_constant_periods, params.source_reg,
                              params.effort_reg, force_limit=f.force_limit, switch_on_time=inputs.switch_on,
                              transient=transient, slow_time_constant_periods=params.slow_time_constant_periods,
                              start_gain=params.start_gain, start_periods=params.start_periods,
                              **inputs.sampling_args)


LAW = Law("observer", ObserverParams, "observer", build,
          "the quasi-static hub-load observer (control/laws/observer/phasor.py)", legacy_prefix="observer_")
