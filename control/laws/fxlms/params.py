"""The [fxlms] table (control.toml): the shared sampling keys and the seed's FXLMS."""
from __future__ import annotations

from dataclasses import dataclass

from davi.model.params_base import flag, integer, integers, positive, quantity, text, vector


@dataclass(frozen=True)
class FxlmsParams:
    """The ``[fxlms]`` table: the sampling keys every law shares (rate, delay, reference, harmonics, band,
    force limit, switch-on, path error) and the seed's FXLMS keys (normalized, time_constant_periods, leak)."""
    normalized: bool = flag("normalised step (divide by the filtered-reference power)")
    time_constant_periods: float = positive("periods", "convergence time constant of a SISO loop with exact estimate")
    leak: float = quantity("-", 0.0, 1.0, lo_open=True, doc="alpha of eq. (31)")
    force_limit: float = positive("N", "actuator amplitude limit")
    switch_on_time: float = quantity("s", 0.0, None, doc="controller off before this time")
    band_hz: tuple = vector("Hz", 2, 0.1, 500.0, doc="band of the tabulated secondary path")
    band_points: int = integer(2, 100000, "points of the secondary-path table")
    harmonics: tuple = integers(1, 2, "harmonics of bΩ controlled, one set of weights each (1: bΩ, 2: 2bΩ)")
    reference: str = text(("tachometer", "exact"), "the controller's rotor phase: estimated from tachometer pulses, "
                          "or the exact one (studies of the control law alone)")
    sample_rate_hz: float = quantity("Hz", 10.0, 1e6, doc="controller sample rate (a whole multiple of the "
                                     "integration step's period), zero-order hold on the outputs")
    computation_delay_samples: int = integer(0, 100, "controller periods between reading an error and its output")
    path_error_gain_db: float = quantity("dB", -40.0, 40.0, doc="gain error g of the controller's Ŝ = 10^(g/20) e^(jφ) S")
    path_error_phase_deg: float = quantity("deg", -180.0, 180.0, doc="phase error φ of Ŝ (phasor convention of the loads)")

    def check(self):
        if self.band_hz[1] <= self.band_hz[0]:
            return f"band_hz = {list(self.band_hz)} must be increasing"
        h = list(self.harmonics)
        if h != sorted(set(h)):
            return f"harmonics = {h} must be increasing without repeats, e.g. [1] or [1, 2]"
        nyquist = 0.5 * self.sample_rate_hz
        if max(h) * self.band_hz[1] >= nyquist:
            return (f"harmonic {max(h)} of band_hz {list(self.band_hz)} reaches {max(h) * self.band_hz[1]:g} Hz, "
                    f"at or above the controller's Nyquist frequency sample_rate_hz / 2 = {nyquist:g} Hz")
        return None
