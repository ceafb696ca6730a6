"""Rotor hub loads of the seed's eq. (12) and the rotor reference phase (pure numpy).

bΩ(t) [Hz] is piecewise linear in time through points (t_i, f_i), held before the first and after
the last: a tone is one point, the sweep is (0, sweep_start_hz) -> (duration, sweep_end_hz) (its
rate follows from the load case's duration), a profile is ``speed_profile``. The rotor reference
phase is φ(t) = 2π ∫_0^t bΩ dt, integrated exactly (quadratic on each segment), so it is
continuous with a continuous rate. Harmonic i (1: bΩ, 2: 2bΩ) of hub component c is
A_ic cos(i φ(t) - φ_ic), faded in by (1 - cos) over ``ramp_time``.
"""
from __future__ import annotations

import bisect
import math

import numpy as np

from .params import RotorLoadParams

COMPONENTS = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
HARMONICS = (1, 2)          # the load model's harmonics of bΩ


def speed_points(p: RotorLoadParams) -> list[tuple[float, float]]:
    """The (t [s], bΩ [Hz]) points of the load case."""
    if p.case == "tone":
        return [(0.0, p.tone_hz)]
    if p.case == "sweep":
        return [(0.0, p.sweep_start_hz), (p.duration, p.sweep_end_hz)]
    return [(float(t), float(f)) for t, f in p.speed_profile]


class RotorLoad:
    """Hub load and rotor phase as functions of time [s]."""

    def __init__(self, p: RotorLoadParams):
        self.p = p
        pts = speed_points(p)
        self.t = [t for t, _ in pts]
        self.f = [f for _, f in pts]
        if any(b <= a for a, b in zip(self.t, self.t[1:])):
            raise ValueError(f"rotor_load.speed_profile times must increase, got {self.t}")
        self.rate = [(f1 - f0) / (t1 - t0) for t0, t1, f0, f1 in zip(self.t, self.t[1:], self.f, self.f[1:])]
        self.rate.append(0.0)                                      # held past the last point
        cycles = [0.0]                                             # ∫ bΩ dt from t_0 to t_i [cycles]
        for i in range(len(self.t) - 1):
            dt = self.t[i + 1] - self.t[i]
            cycles.append(cycles[-1] + self.f[i] * dt + 0.5 * self.rate[i] * dt * dt)
        self.cycles = cycles
        self.cycles0 = self._cycles(0.0)                           # so that φ(0) = 0
        self.amp = np.array([p.amplitudes, p.amplitudes_2], dtype=float)          # (2, 6)
        self.phase = np.radians(np.array([p.phases_deg, p.phases_2_deg]))         # (2, 6)

    def _segment(self, t: float) -> int:
        return max(bisect.bisect_right(self.t, t) - 1, 0)

    def _cycles(self, t: float) -> float:
        i = self._segment(t)
        dt = t - self.t[i]
        if dt < 0.0:                                               # before the first point: f_0 held
            return self.f[0] * dt
        return self.cycles[i] + self.f[i] * dt + 0.5 * self.rate[i] * dt * dt

    def _segments(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(segment index, time into the segment) for an array of times."""
        i = np.maximum(np.searchsorted(self.t, t, side="right") - 1, 0)
        return i, t - np.asarray(self.t)[i]

    def frequency_hz(self, t):
        """bΩ(t) [Hz] (a number, or an array for an array of times)."""
        if np.ndim(t):
            i, dt = self._segments(np.asarray(t, dtype=float))
            return np.asarray(self.f)[i] + np.asarray(self.rate)[i] * np.maximum(dt, 0.0)
        i = self._segment(t)
        return self.f[i] + self.rate[i] * max(t - self.t[i], 0.0)

    def phase_rad(self, t):
        """Rotor reference phase φ(t) = 2π ∫_0^t bΩ dt [rad] of the bΩ harmonic (a number, or an
        array for an array of times)."""
        if np.ndim(t):
            i, dt = self._segments(np.asarray(t, dtype=float))
            f, rate, cyc = np.asarray(self.f)[i], np.asarray(self.rate)[i], np.asarray(self.cycles)[i]
            cycles = np.where(dt < 0.0, self.f[0] * dt, cyc + f * dt + 0.5 * rate * dt * dt)
            return 2.0 * math.pi * (cycles - self.cycles0)
        return 2.0 * math.pi * (self._cycles(t) - self.cycles0)

    def frequency_range(self, t_end: float | None = None) -> tuple[float, float]:
        """(min, max) of bΩ [Hz] over [0, t_end] (default: the load case's duration)."""
        t_end = self.p.duration if t_end is None else t_end
        values = [self.frequency_hz(0.0), self.frequency_hz(t_end)]
        values += [f for t, f in zip(self.t, self.f) if 0.0 < t < t_end]
        return min(values), max(values)

    def envelope(self, t):
        """(1 - cos) fade-in factor at t [s] (a number or an array of times)."""
        tr = self.p.ramp_time
        if tr <= 0.0:
            return np.ones_like(np.asarray(t, dtype=float))
        return 0.5 * (1.0 - np.cos(np.pi * np.clip(np.asarray(t, dtype=float) / tr, 0.0, 1.0)))

    def hub_load(self, t) -> np.ndarray:
        """(6,) hub force [N] and moment [N m] in the aircraft frame, eq. (12); (T, 6) for T times."""
        phi = np.asarray(self.phase_rad(np.asarray(t, dtype=float)))[..., None, None]
        harm = np.array([[1.0], [2.0]])
        return self.envelope(t)[..., None] * np.sum(self.amp * np.cos(harm * phi - self.phase), axis=-2)

    def harmonic_phasor(self, harmonic: int = 1) -> np.ndarray:
        """(6,) complex amplitudes of harmonic ``harmonic`` (1: bΩ, 2: 2bΩ), load = Re(P e^{j h φ})."""
        if harmonic not in HARMONICS:
            raise ValueError(f"the hub load has harmonics {list(HARMONICS)} of bΩ, not {harmonic!r}")
        return self.amp[harmonic - 1] * np.exp(-1j * self.phase[harmonic - 1])
