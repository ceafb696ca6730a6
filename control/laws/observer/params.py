"""The [observer] table (control.toml): the quasi-static hub-load observer's keys."""
from __future__ import annotations

from dataclasses import dataclass

from davi.model.params_base import flag, positive, quantity


@dataclass(frozen=True)
class ObserverParams:
    time_constant_periods: float = positive("periods", "1 / gain of the hub-load update per period of bΩ")
    slow_time_constant_periods: float = positive("periods", "the slowest update (1 / gain) the gain is lowered "
                                                 "to while the error exceeds the disturbance")
    start_gain: float = quantity("-", 0.0, 1.0, doc="gain floor of the hub-load update of a controller started "
                                 "with the run (from rest); 0 or <= 1 / time constant: none")
    start_periods: float = positive("periods", "e-folding of that floor's relaxation to 1 / time_constant_periods",
                                    hi=1e4)
    source_reg: float = quantity("-", 0.0, 1.0, doc="regularisation of the hub-load update, relative to tr(PᴴP) / 6")
    effort_reg: float = quantity("-", 0.0, 1.0, doc="effort weight β relative to tr(ŜᴴŜ) / R")
    transient_model: bool = flag("subtract the modelled ringing of the plant's modes after each command change "
                                 "(control/laws/observer/transient.py) from the demodulated error")
