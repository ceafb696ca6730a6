"""The self-tuning law: the path from the actuators to the error sensors identified in flight
(a Kalman filter on the per-period phasors), a cautious command on it, a small probe where the
command alone does not identify the path, and a supervisor; it may follow another law until the
supervisor's first intervention."""
from __future__ import annotations

from davi.control.laws.law import Law, LawInputs
from davi.control.laws.selftuning.params import SelfTuningParams


def build(inputs: LawInputs, params: SelfTuningParams):
    """The :class:`~davi.control.laws.selftuning.controller.SelfTuningController` of ``inputs``."""
    from davi.control.laws.selftuning.controller import SelfTuningController
    inner = None if params.follow == "none" else inputs.build_law(params.follow)
    return SelfTuningController(inputs.path, inputs.scenario.solver.step_size, inputs.sampling.force_limit,
                                switch_on_time=inputs.switch_on, inner=inner, law_options=params.options(),
                                **inputs.sampling_args)


LAW = Law("selftuning", SelfTuningParams, "selftuning", build,
          "in-flight identification of the actuator paths, a cautious command and a supervisor, following "
          "another law until the supervisor's first intervention (control/laws/selftuning/)")
