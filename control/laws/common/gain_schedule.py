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

    def __init__(self, gain: float, slow_gain: float):
        self.gain = self.gain_now = self.gain_ceiling = float(gain)
        self.slow_gain = min(float(slow_gain), self.gain)
        self._over = 0                 # updates in a row with the error above the disturbance estimate
        self._mean = None              # running mean of the disturbance power

    def update(self, error_power: float, disturbance_power: float) -> bool:
        """One update's powers; True when the gain was cut."""
        m = self._mean
        m = disturbance_power if m is None else m + self.slow_gain * (disturbance_power - m)
        self._mean = m
        reference = max(disturbance_power, NOTCH_FLOOR * m)
        self._over = self._over + 1 if error_power > ERROR_RATIO * reference else 0
        if self._over >= PERSISTENCE:
            self.gain_now = max(self.slow_gain, 0.5 * self.gain_now)
            self.gain_ceiling = max(self.slow_gain, CEILING_FACTOR * self.gain_ceiling)
            return True
        self.gain_now = min(self.gain_ceiling, self.gain_now * (1.0 + self.slow_gain))
        return False
