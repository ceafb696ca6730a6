"""davi.control: FXLMS and the study of the controllers.

The FXLMS core and the optimal harmonic bound import numpy only.
"""
from davi.control.laws.fxlms.lms import (
    ControllerDiverged,
    Fxlms,
    amplitudes_to_weights,
    leak_effort_weight,
    mu_for_time_constant,
    weights_to_amplitudes,
)
from davi.control.laws.common.command import project_amplitude_sum
from davi.control.laws.fxlms.harmonics import HarmonicsFxlms
from davi.control.harmonic_optimum import (
    FxlmsSteadyState,
    HarmonicOptimum,
    constrained_harmonic_control,
    fxlms_steady_state,
    harmonic_cost,
    optimal_harmonic_control,
)

__all__ = [
    "ControllerDiverged",
    "Fxlms",
    "FxlmsSteadyState",
    "HarmonicOptimum",
    "HarmonicsFxlms",
    "amplitudes_to_weights",
    "constrained_harmonic_control",
    "fxlms_steady_state",
    "harmonic_cost",
    "leak_effort_weight",
    "mu_for_time_constant",
    "optimal_harmonic_control",
    "project_amplitude_sum",
    "weights_to_amplitudes",
]
