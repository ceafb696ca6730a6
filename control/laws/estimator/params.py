"""The [estimator] table (control.toml): the hub-load estimator's keys."""
from __future__ import annotations

from dataclasses import dataclass

from davi.model.params_base import integer, positive, quantity


@dataclass(frozen=True)
class EstimatorParams:
    memory_periods: float = positive("periods", "memory of the least-squares hub-load estimate (exponential "
                                     "weight, periods of bΩ)", hi=1e4)
    band_hz: float = quantity("Hz", 0.0, 50.0, doc="bandwidth of its band-pass at h x bΩ on the error and the "
                              "model's channels (0: none)")
    gain: float = quantity("-", 0.0, 1.0, lo_open=True, doc="relaxation of the estimate towards the least-squares "
                           "fit per period of bΩ (1: the fit itself)")
    start_gain: float = quantity("-", 0.0, 1.0, lo_open=True, doc="relaxation at the start of a controller started "
                                 "with the run (plant at rest), relaxing to gain")
    start_periods: float = positive("periods", "e-folding of that start gain's relaxation", hi=1e4)
    update_samples: int = integer(1, 10000, "controller samples between updates of the estimate and the command")
    source_reg: float = quantity("-", 0.0, 1.0, doc="regularisation of the estimate towards the previous one, "
                                 "relative to the mean information per parameter")
    effort_reg: float = quantity("-", 0.0, 1.0, doc="effort weight β relative to tr(ŜᴴŜ) / R")

    def check(self):
        if self.start_gain < self.gain:
            return (f"start_gain = {self.start_gain:g} must be >= gain = {self.gain:g} "
                    "(allowed range: [gain, 1])")
        return None
