"""The controller's reference: what it knows of the rotor phase and bΩ (numpy only).

The plant hands every controller the TRUE rotor phase φ(t) of the bΩ harmonic and bΩ(t), which is
what a tachometer on the rotor shaft sees. A reference source turns them into the controller's
estimate (φ̂, f̂), or None while it has none yet:

* :class:`ExactReference` passes them through (studies of the control law alone);
* :class:`TachometerReference` = :class:`Tachometer` (the sensor: a pulse each 1/P of a rotor
  revolution, with timing jitter and a timer resolution) + :class:`PulseTimingEstimator`.

Estimator (pulse-timing extrapolation). Pulse k marks the bΩ phase k δ, δ = 2π b / P (b blades,
P pulses per revolution; the index pulse fixes k). With the last two captured pulse times
τ̃_{k-1} < τ̃_k <= t::

    ω̂ = δ / (τ̃_k - τ̃_{k-1}),      φ̂(t) = k δ + ω̂ (t - τ̃_k),      f̂ = ω̂ / 2π

Error bound (:func:`phase_error_bound`). Let τ̃_i = τ_i + ε_i with |ε_i| <= ε (jitter peak + timer
resolution), |dω/dt| <= a, T the true interval τ_k - τ_{k-1}, L >= |t - τ_k| (t stays on pulse k
until the first controller sample after τ̃_{k+1}, so L <= T_next + ε + T_c). With ω̄ = δ / T the
mean over the interval, |ω(τ_k) - ω̄| <= a T / 2 and |ω̄ - ω̂| <= 2 ε ω̄ / T̃, so::

    φ(t) - φ̂(t) = (ω(τ_k) - ω̂)(t - τ_k) + R + ω̂ ε_k,   |R| <= a (t - τ_k)² / 2
    |φ - φ̂| <= (a T / 2 + 2 ε ω̄ / T̃) L + a L² / 2 + ω̂ ε

On a ramp the first and second terms are the lag of a two-point speed estimate (≈ a T²); jitter
enters three times (the interval twice, the last pulse once). A constant phase offset would be
harmless (the weights absorb it); the bound is on the whole error.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["ExactReference", "PulseTimingEstimator", "Tachometer", "TachometerReference", "phase_error_bound"]


class ExactReference:
    """The true phase and bΩ, passed through."""
    name = "exact"

    def __call__(self, t: float, phase: float, frequency_hz: float):
        return phase, frequency_hz

    def ahead(self, ts: list, phases: list, freqs: list):
        """The estimates of one call per sample (t, phase, bΩ) in turn, as a list."""
        return list(zip(phases, freqs))


def _check(name, value, lo, integer=False):
    bad = (isinstance(value, bool) or not isinstance(value, (int, np.integer) if integer else (int, float))
           or not math.isfinite(value) or value < lo)
    if bad:
        raise ValueError(f"tachometer.{name} must be {'an integer' if integer else 'a number'} >= {lo}, got {value!r}")
    return value


class Tachometer:
    """Pulses each 1/P rotor revolution; captured times = floor((τ + jitter) / resolution) * resolution.

    ``jitter_s``: peak timing jitter, uniform in [-jitter_s, jitter_s] (seeded: a run is reproducible);
    ``resolution_s``: capture timer resolution (0: exact). Pulse k is where the true bΩ phase
    crosses k δ; the crossing time is interpolated between successive calls (phase linear in time
    over one integration step: error a h² / (8 ω), below 1e-9 s for |dbΩ/dt| <= 0.5 Hz/s, h <= 0.5 ms).
    """

    def __init__(self, pulses_per_rev: int, blades: int, jitter_s: float = 0.0, resolution_s: float = 0.0,
                 seed: int = 0):
        self.pulses_per_rev = _check("pulses_per_rev", pulses_per_rev, 1, integer=True)
        self.blades = _check("blades", blades, 1, integer=True)
        self.jitter_s = _check("jitter_s", jitter_s, 0.0)
        self.resolution_s = _check("resolution_s", resolution_s, 0.0)
        self.delta = 2.0 * math.pi * blades / pulses_per_rev        # bΩ phase between pulses [rad]
        self.rng = np.random.default_rng(seed)
        self._prev = None
        self._next = 0
        self.true_times, self.captured_times = [], []                # for checks: τ_k and τ̃_k

    @property
    def timing_error_bound_s(self) -> float:
        """ε: largest |captured - true| pulse time [s]."""
        return self.jitter_s + self.resolution_s

    def next_pulse_phase(self) -> float | None:
        """The bΩ phase [rad] of the next pulse, None before the first call."""
        return None if self._prev is None else self._next * self.delta

    def checkpoint(self) -> tuple:
        """Its state now, for :meth:`restore` (the jitter's generator and the logs' lengths included)."""
        return self._prev, self._next, self.rng.bit_generator.state, len(self.true_times), len(self.captured_times)

    def restore(self, state: tuple) -> None:
        """Back to a :meth:`checkpoint`: the calls since then can be made again, the same."""
        self._prev, self._next, generator, n_true, n_captured = state
        self.rng.bit_generator.state = generator
        del self.true_times[n_true:], self.captured_times[n_captured:]

    def quiet(self, t: float, phases: list) -> bool:
        """Observe a stretch of samples ending at ``t`` with the ``phases`` when no pulse falls among
        them (True; the state :meth:`observe` leaves there), else nothing (False)."""
        if self._prev is None or max(phases) >= self._next * self.delta:
            return False
        self._prev = (t, phases[-1])
        return True

    def observe(self, t: float, phase: float) -> list[tuple[int, float]]:
        """(k, captured time τ̃_k) of the pulses between the previous call and (t, phase)."""
        if self._prev is None:
            self._prev = (t, phase)
            self._next = math.ceil(phase / self.delta)
            return []
        t0, p0 = self._prev
        self._prev = (t, phase)
        out = []
        while self._next * self.delta <= phase:
            target = self._next * self.delta
            tau = t0 + (t - t0) * (target - p0) / (phase - p0) if phase > p0 else t
            captured = tau + (self.rng.uniform(-self.jitter_s, self.jitter_s) if self.jitter_s else 0.0)
            if self.resolution_s:
                captured = math.floor(captured / self.resolution_s) * self.resolution_s
            self.true_times.append(tau)
            self.captured_times.append(captured)
            out.append((self._next, captured))
            self._next += 1
        return out


class PulseTimingEstimator:
    """φ̂, f̂ from the last two captured pulses (module docstring); None until two have arrived."""

    def __init__(self, delta: float):
        self.delta = delta
        self._pending: list[tuple[int, float]] = []
        self._last = self._before = None

    def add(self, pulses) -> None:
        self._pending.extend(pulses)

    def __call__(self, t: float):
        while self._pending and self._pending[0][1] <= t:   # a capture is known once its time has passed
            self._before, self._last = self._last, self._pending.pop(0)
        if self._before is None:
            return None
        return self.extrapolated(t)

    @property
    def has_estimate(self) -> bool:
        """Whether two pulses are known (an estimate exists)."""
        return self._before is not None

    def next_known_time(self) -> float | None:
        """The time at which the next captured pulse becomes known, None without one pending."""
        return self._pending[0][1] if self._pending else None

    def checkpoint(self) -> tuple:
        """Its state now, for :meth:`restore`."""
        return list(self._pending), self._last, self._before

    def restore(self, state: tuple) -> None:
        """Back to a :meth:`checkpoint`."""
        pending, self._last, self._before = state
        self._pending = list(pending)

    def settled_until(self, t: float) -> bool:
        """Whether it has an estimate and no captured pulse becomes known up to t."""
        return self._before is not None and not (self._pending and self._pending[0][1] <= t)

    def extrapolated(self, t: float) -> tuple[float, float]:
        """(φ̂, f̂) at t from the last two pulses known (module docstring)."""
        (k, tk), (_, tb) = self._last, self._before
        w = self.delta / (tk - tb)
        return k * self.delta + w * (t - tk), w / (2.0 * math.pi)


class TachometerReference:
    """Tachometer + estimator: call at every integration step with the true (t, φ, bΩ)."""
    name = "tachometer"

    def __init__(self, tachometer: Tachometer):
        self.tachometer = tachometer
        self.estimator = PulseTimingEstimator(tachometer.delta)

    def __call__(self, t: float, phase: float, frequency_hz: float):
        self.estimator.add(self.tachometer.observe(t, phase))
        return self.estimator(t)

    def ahead(self, ts: list, phases: list, freqs: list):
        """The estimates of one call per sample (t, phase, bΩ) in turn, as a list, when no pulse falls
        among them and no captured pulse becomes known (the estimate extrapolates the last two);
        None otherwise, nothing observed: call once per sample."""
        if not (self.estimator.settled_until(ts[-1]) and self.tachometer.quiet(ts[-1], phases)):
            return None
        return [self.estimator.extrapolated(t) for t in ts]

    def quiet_samples(self, ts, phases) -> int:
        """How many of the samples (t, phase) in turn :meth:`ahead` would find quiet, at once: those
        before the next pulse and before a captured pulse becomes known (0 without an estimate yet)."""
        pulse, known_at = self.tachometer.next_pulse_phase(), self.estimator.next_known_time()
        if pulse is None or not self.estimator.has_estimate:
            return 0
        phases = np.asarray(phases)
        crossed = np.flatnonzero(np.maximum.accumulate(phases) >= pulse)
        quiet = len(phases) if not len(crossed) else int(crossed[0])
        if known_at is not None:
            known = np.flatnonzero(np.asarray(ts) >= known_at)
            quiet = min(quiet, int(known[0]) if len(known) else quiet)
        return quiet

    def checkpoint(self) -> tuple:
        """The sensor's and the estimator's state now, for :meth:`restore` (the jitter's generator included)."""
        return self.tachometer.checkpoint(), self.estimator.checkpoint()

    def restore(self, state: tuple) -> None:
        """Back to the state of a :meth:`checkpoint`: the calls since then can be made again, the same."""
        self.tachometer.restore(state[0])
        self.estimator.restore(state[1])


def phase_error_bound(delta: float, f_min: float, f_max: float, rate_hz_per_s: float, eps_s: float,
                      sample_period_s: float) -> float:
    """Bound [rad] on |φ - φ̂| of :class:`PulseTimingEstimator` (module docstring) for bΩ in [f_min, f_max]
    Hz changing at most ``rate_hz_per_s``, pulse timing errors <= ``eps_s`` and estimates taken
    every ``sample_period_s``."""
    w_min, w_max, a = 2 * math.pi * f_min, 2 * math.pi * f_max, 2 * math.pi * abs(rate_hz_per_s)
    T = delta / w_min                          # longest true pulse interval
    T_meas = delta / w_max - 2 * eps_s         # shortest measured interval
    if T_meas <= 0:
        raise ValueError("timing errors as large as the pulse interval: no bound")
    L = T + eps_s + sample_period_s
    w_hat = delta / T_meas
    return (a * T / 2 + 2 * eps_s * w_max / T_meas) * L + a * L * L / 2 + w_hat * eps_s
