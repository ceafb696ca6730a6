"""A gain that follows the loop's own error (shared by control.observer and control.laws.estimator.load_estimator).

At each update the loop compares its error power with its own estimate of the disturbance power.
While ``PERSISTENCE`` updates in a row have the error above ``ERROR_RATIO`` x the disturbance (the
control adds vibration: a path error beyond the loop's margin), the gain halves (down to the slow
gain) and the ceiling it recovers to is lowered by ``CEILING_FACTOR``: the loop settles on a gain it
tolerates. Otherwise the gain recovers by the factor 1 + slow gain per update, up to the ceiling.
The disturbance compared with is taken no lower than ``NOTCH_FLOOR`` x its running mean (time
constant 1 / slow gain updates): where the passive level dips (the 17 Hz notch of the sweep, ~30 dB
down) the residual of the tracking alone exceeds it, and a cut there would only slow the tracking.
"""
from __future__ import annotations

ERROR_RATIO = 1.5        # error / disturbance-estimate power above which the gain is halved (+1.8 dB)
CEILING_FACTOR = 0.8     # ... and the gain it recovers to lowered by this factor
NOTCH_FLOOR = 0.1        # the disturbance power compared with is at least this x its running mean (-10 dB)
PERSISTENCE = 3          # updates in a row above that ratio before the gain is lowered


class ErrorGainSchedule:
    """``gain`` the nominal gain, ``slow_gain`` (<= gain) the lowest; :attr:`gain_now` the gain to use."""

    def __init__(self, gain: float, slow_gain: float, floor: float = NOTCH_FLOOR):
        self.gain = self.gain_now = self.gain_ceiling = float(gain)
        self.floor = float(floor)
        self.slow_gain = min(float(slow_gain), self.gain)
        self._over = 0                 # updates in a row with the error above the disturbance estimate
        self._mean = None              # running mean of the disturbance power

    def mean_disturbance(self, disturbance_power: float) -> float:
        """The running mean of the disturbance power, updated with this update's."""
        m = self._mean
        self._mean = disturbance_power if m is None else m + self.slow_gain * (disturbance_power - m)
        return self._mean

    def update(self, error_power: float, disturbance_power: float) -> bool:
        """One update's powers; True when the gain was cut."""
        m = self.mean_disturbance(disturbance_power)
        reference = max(disturbance_power, self.floor * m)
        self._over = self._over + 1 if error_power > ERROR_RATIO * reference else 0
        if self._over >= PERSISTENCE:
            self.gain_now = max(self.slow_gain, 0.5 * self.gain_now)
            self.gain_ceiling = max(self.slow_gain, CEILING_FACTOR * self.gain_ceiling)
            return True
        self.gain_now = min(self.gain_ceiling, self.gain_now * (1.0 + self.slow_gain))
        return False


class Supervisor:
    """The error schedule of a loop that identifies its own plant, with the interventions it may add.

    Each update it is given the loop's error power, its disturbance estimate's power, whether the
    command sits at the force limit and how far the identified model misses the data (the
    identifier's normalised innovation power, about 1 when the model explains the data). It keeps
    :class:`ErrorGainSchedule` as the one definition of "the error is above what the loop expects",
    and adds:

    - **re-identify** when the schedule cuts the gain (the first cut of an episode), when the
      command is pinned at the force limit while the error grows, or when the innovation stays
      above ``MISMATCH`` for ``PERSISTENCE`` updates (the plant changed: a mass event, a fault);
    - **zero force** when the error still exceeds ``ERROR_RATIO`` x the disturbance after the gain
      reached the slow gain, for ``off_updates`` updates in a row: the actuators go to zero force for
      ``hold_updates`` updates, while the loop re-identifies, then resume at the slow gain. The error
      of the hold's second half is the aircraft's passive level, measured: after the hold, an error
      ``ERROR_RATIO`` x above it for ``PERSISTENCE`` updates is zero force again, for twice as long (at
      most 8 x ``hold_updates``), whatever the identified model says.

    :attr:`log` lists every intervention as {"t_s", "reason", "action"}.
    """

    MISMATCH = 30.0        # normalised innovation power above which the model misses the data

    def __init__(self, gain: float, slow_gain: float, off_updates: int = 12, hold_updates: int = 24,
                 take_over_floor: float = NOTCH_FLOOR):
        self.schedule = ErrorGainSchedule(gain, slow_gain, floor=take_over_floor)
        self.off_updates, self.hold_updates = int(off_updates), int(hold_updates)
        self.log: list[dict] = []
        self._cutting = False
        self._mismatch = 0
        self._stuck = 0
        self._off = 0                  # updates left at zero force
        self._hold = hold_updates      # the current hold's length
        self._held_powers: list[float] = []
        self._above_passive = 0
        self.passive_power = None      # the error power measured in the second half of the last hold
        self._last_error = None
        self._growing = 0

    @property
    def gain_now(self) -> float:
        return 0.0 if self._off else self.schedule.gain_now

    @property
    def off(self) -> bool:
        """Whether the actuators are held at zero force now."""
        return self._off > 0

    def note(self, t: float, reason: str, action: str) -> None:
        self.log.append({"t_s": round(float(t), 4), "reason": reason, "action": action})

    def take_over(self, t: float, error_power: float, disturbance_power: float, pinned: bool) -> bool:
        """While the loop follows another law: True when it should take over: when the schedule would
        cut the gain (the error above the disturbance estimate, taken no lower than ``take_over_floor``
        x its running mean), or the command is pinned at the force limit while the error grows."""
        cut = self.schedule.update(error_power, disturbance_power)
        growing = self._last_error is not None and error_power > self._last_error
        self._last_error = error_power
        self._growing = self._growing + 1 if (pinned and growing) else 0
        if cut:
            self.note(t, f"error power {error_power / max(disturbance_power, 1e-300):.2g} x the disturbance "
                      "estimate", "take over from the followed law; re-identify")
        elif self._growing >= PERSISTENCE:
            self.note(t, "force at its limit while the error grows", "take over from the followed law; re-identify")
        else:
            return False
        self.schedule = ErrorGainSchedule(self.schedule.gain, self.schedule.slow_gain)    # its own from here
        self._growing = 0
        return True

    def review(self, t: float, error_power: float, disturbance_power: float, pinned: bool,
               innovation: float) -> bool:
        """One update; True when the loop should identify its plant again."""
        if self._off:
            self._off -= 1
            if self._off < self._hold / 2:           # the hold's second half: the plant rang out, this is passive
                self._held_powers.append(error_power)
            if not self._off:
                self.passive_power = sum(self._held_powers) / max(len(self._held_powers), 1)
                self._held_powers = []
                self.schedule.gain_now = self.schedule.slow_gain
                self.note(t, "zero-force hold over", "resume at the slow gain")
            return False
        self._above_passive = (self._above_passive + 1 if self.passive_power is not None
                               and error_power > ERROR_RATIO * self.passive_power else 0)
        if self._above_passive >= PERSISTENCE:      # worse than the aircraft without control, as measured
            self._above_passive = 0
            self._zero_force(t, f"error power {error_power / self.passive_power:.2g} x the passive level measured at "
                             "zero force", 2 * self._hold)
            return True
        reidentify = False
        cut = self.schedule.update(error_power, disturbance_power)
        if cut and not self._cutting:
            self.note(t, f"error power {error_power / max(disturbance_power, 1e-300):.2g} x the disturbance "
                       "estimate", f"gain cut to {self.schedule.gain_now:.3g}; re-identify")
            reidentify = True
        self._cutting = cut
        growing = self._last_error is not None and error_power > self._last_error
        self._last_error = error_power
        self._growing = self._growing + 1 if (pinned and growing) else 0
        if self._growing == PERSISTENCE:
            self.note(t, "force at its limit while the error grows", "re-identify")
            reidentify = True
        self._mismatch = self._mismatch + 1 if innovation > self.MISMATCH else 0
        if self._mismatch == PERSISTENCE:
            self.note(t, f"identified model misses the data (innovation {innovation:.3g})", "re-identify")
            reidentify = True
        at_floor = self.schedule.gain_now <= self.schedule.slow_gain * (1.0 + 1e-12)
        over = error_power > ERROR_RATIO * disturbance_power
        self._stuck = self._stuck + 1 if (at_floor and over) else 0
        if self._stuck >= self.off_updates:
            self._stuck = 0
            self._zero_force(t, "error above the disturbance estimate at the slow gain", self.hold_updates)
            reidentify = True
        return reidentify

    def _zero_force(self, t: float, reason: str, hold: int) -> None:
        """The actuators to zero force for ``hold`` updates (at most 8 x ``hold_updates``), logged."""
        self._hold = self._off = min(int(hold), 8 * self.hold_updates)
        self.note(t, reason, f"actuators to zero force for {self._hold} periods; re-identify")
