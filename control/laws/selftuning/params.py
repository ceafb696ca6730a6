"""The [selftuning] table (control.toml): the self-tuning law's keys."""
from __future__ import annotations

from dataclasses import dataclass

from davi.model.params_base import integer, positive, quantity, text

FOLLOWED = ("estimator", "observer", "fxlms", "none")


@dataclass(frozen=True)
class SelfTuningParams:
    follow: str = text(FOLLOWED, "the law followed until the supervisor's first intervention (its own table's keys; "
                       "\"none\": self-tuning from the start)")
    gain: float = quantity("-", 0.0, 1.0, lo_open=True, doc="relaxation of the command towards the identified optimum "
                           "per period of bΩ")
    slow_time_constant_periods: float = positive("periods", "1 / the slowest gain the error schedule lowers it to",
                                                 hi=1e4)
    effort_reg: float = quantity("-", 0.0, 1.0, doc="effort weight β relative to tr(ĜᴴWĜ) / R")
    caution: float = quantity("-", 0.0, 10.0, doc="weight of the identified path's uncertainty in the command's "
                              "cost (0: certainty equivalence)")
    probe_limit: float = quantity("-", 0.0, 0.05, doc="largest probe amplitude per actuator, fraction of the force "
                                  "limit")
    probe_target: float = positive("-", "relative spread of the worst-known actuator combination above which "
                                   "the probe acts", hi=10.0)
    probe_hold: int = integer(1, 1000, "periods of bΩ each probe phase is held (four phases, 90° apart)")
    noise: float = positive("-", "what the quasi-static relation leaves out per period (ringing, chirp, sensor "
                            "noise), relative to the disturbance", hi=10.0)
    d_walk: float = quantity("-", 0.0, 10.0, doc="random walk of the disturbance per period, relative to itself")
    d_walk_per_hz: float = quantity("1/Hz", 0.0, 1e3, doc="the same per Hz that bΩ moves")
    g_walk: float = quantity("-", 0.0, 10.0, doc="random walk of the path per period, relative to a sensor row's norm")
    g_walk_per_hz: float = quantity("1/Hz", 0.0, 1e3, doc="the same per Hz that bΩ moves")
    prior_spread: float = positive("-", "the model's Ŝ as the prior: its spread relative to a row's norm", hi=100.0)
    take_over_floor: float = quantity("-", 0.0, 1.0, doc="while following, the disturbance power the error is "
                                      "compared with is at least this x its running mean")
    off_updates: int = integer(1, 10000, "periods at the slowest gain with the error above the disturbance before "
                               "the actuators go to zero force")
    hold_updates: int = integer(1, 10000, "periods the actuators stay at zero force while the loop re-identifies")

    def options(self) -> dict:
        """The keyword arguments of :class:`~davi.control.laws.selftuning.law.SelfTuningLaw`."""
        return dict(gain=self.gain, slow_gain=min(self.gain, 1.0 / self.slow_time_constant_periods),
                    effort_reg=self.effort_reg, caution=self.caution, probe_limit=self.probe_limit,
                    probe_target=self.probe_target, probe_hold=self.probe_hold, noise=self.noise,
                    d_walk=self.d_walk, d_walk_per_hz=self.d_walk_per_hz, g_walk=self.g_walk,
                    g_walk_per_hz=self.g_walk_per_hz, prior_spread=self.prior_spread,
                    take_over_floor=self.take_over_floor, off_updates=self.off_updates,
                    hold_updates=self.hold_updates)
