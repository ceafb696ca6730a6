"""Rotor hub loads of the seed's eq. (12) and the rotor reference phase (pure numpy).

bΩ(t) is fixed (tone) or swept linearly from ``sweep_start_hz`` to ``sweep_end_hz`` over the
run (phase-continuous chirp). Harmonic i of component c is A_ic cos(i φ(t) - φ_ic) with
φ(t) = 2π ∫ bΩ dt, faded in by (1 - cos) over ``ramp_time``.
"""
from __future__ import annotations

import math

import numpy as np

from .params import RotorLoadParams

COMPONENTS = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")


class RotorLoad:
    """Hub load and rotor phase as functions of time [s]."""

    def __init__(self, p: RotorLoadParams):
        self.p = p
        if p.case == "tone":
            self.f0, self.f1 = p.tone_hz, p.tone_hz
        else:
            self.f0, self.f1 = p.sweep_start_hz, p.sweep_end_hz
        self.rate = (self.f1 - self.f0) / p.duration        # Hz/s
        self.amp = np.array([p.amplitudes, p.amplitudes_2], dtype=float)          # (2, 6)
        self.phase = np.radians(np.array([p.phases_deg, p.phases_2_deg]))         # (2, 6)

    def frequency_hz(self, t: float) -> float:
        """bΩ(t) [Hz]."""
        return self.f0 + self.rate * t

    def phase_rad(self, t: float) -> float:
        """Rotor reference phase φ(t) = 2π (f0 t + rate t²/2) [rad] of the bΩ harmonic."""
        return 2.0 * math.pi * (self.f0 * t + 0.5 * self.rate * t * t)

    def envelope(self, t: float) -> float:
        tr = self.p.ramp_time
        if tr <= 0.0 or t >= tr:
            return 1.0
        return 0.5 * (1.0 - math.cos(math.pi * max(t, 0.0) / tr))

    def hub_load(self, t: float) -> np.ndarray:
        """(6,) hub force [N] and moment [N m] in the aircraft frame, eq. (12)."""
        phi = self.phase_rad(t)
        harm = np.array([[1.0], [2.0]])
        return self.envelope(t) * np.sum(self.amp * np.cos(harm * phi - self.phase), axis=0)

    def harmonic_phasor(self) -> np.ndarray:
        """(6,) complex amplitudes of the bΩ harmonic, load = Re(P e^{jφ})."""
        return self.amp[0] * np.exp(-1j * self.phase[0])
