"""The seed's multichannel FXLMS (section 5): weights adapted by the filtered-reference LMS."""
from __future__ import annotations

from davi.control.laws.fxlms.params import FxlmsParams
from davi.control.laws.law import Law, LawInputs


def build(inputs: LawInputs, params: FxlmsParams):
    """The :class:`~davi.control.laws.fxlms.controller.FxlmsController` of ``inputs``."""
    from davi.control.laws.fxlms.controller import FxlmsController
    return FxlmsController(inputs.path, inputs.scenario.solver.step_size, params.time_constant_periods,
                           leak=params.leak, force_limit=params.force_limit, switch_on_time=inputs.switch_on,
                           normalized=params.normalized, mu_scale=inputs.mu_scale, **inputs.sampling_args)


LAW = Law("fxlms", FxlmsParams, "fxlms", build, "the seed's FXLMS (control/laws/fxlms/lms.py)")
