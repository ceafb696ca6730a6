"""Tonal control by a hub-load observer in the demodulated (phasor) domain (numpy only).

Convention of the seed's FXLMS (:mod:`davi.control.laws.fxlms.lms`): ``e = d - S y``, commands
``y_r = Re(Y_r e^{j h phi})`` per harmonic h of the reference phase phi.  The disturbance at the
error sensors is modelled as the response of the hub load: ``D(f) = P(f) F`` with ``P`` (E, n) the
model primary path from the n hub-load components to the error sensors at h x bΩ = h f (with the
one-step read delay) and ``F`` (n,) the hub-load phasor relative to the reference phase -- constant
while the rotor speed sweeps (the load turns with the rotor), so a good estimate of F carries over
the band: the command follows the frequency through P(f) and Ŝ(f) without re-adapting.

Per harmonic, over blocks of one period of the reference (phi from phi_b to phi_b + 2 pi, N_b
samples; the whole period cancels the other harmonics and the 2 h phi image of the demodulation)::

    ê_b   = (2 / N_b) sum_k e_k e^{-j h phi_k}              demodulated error
    z_b   = ê_b + Ŝ Y_b - K C r̄_b                           = P F (the disturbance), see below
    F_b+1 = F_b + g (P^H P + eps I)^-1 P^H (z_b - P F_b)    regularised Gauss-Newton step on |z - P F|^2
    Y_b+1 = L_b+1 F_b+1,  L = (Ŝ^H Ŝ + beta I)^-1 Ŝ^H P     effort-weighted optimum for D = P F

then ``Y`` is projected on the force limit ``sum_h |Y_hr| <= force_limit``
(:func:`~davi.control.laws.fxlms.harmonics.project_amplitude_sum`).  P and Ŝ are taken at the block's
estimated bΩ.  ``g`` = 1 / ``time_constant_periods``; ``eps = source_reg * tr(P^H P) / n`` keeps the
directions of F the sensors barely see at this frequency where they were (they are learned as the
frequency moves, the "memory" of the band); ``beta = effort_reg * tr(Ŝ^H Ŝ) / R`` regularises the
weak directions of Ŝ (the effort weight of the bound, :meth:`PhasorObserver.effort_weight`).

The ringing term (``transient``, :mod:`davi.control.laws.observer.transient`): a step ΔY of the command leaves
the plant's modes ringing, in the phasor domain r_m' = (λ_m - j h ω) r_m, r_m jumping by
½ b_m ΔY / (λ_m - j h ω) at the step; r̄_b is its mean over the block
(r_b (e^{a T} - 1) / (a T), a = λ - j h ω), C the modes' outputs at the error sensors and K = Ŝ / S
the controller's factor (known delays, path error). Only the observer's own steps
``ΔY = L_b+1 (F_b+1 - F_b)`` drive it: the command's slow drift as L follows bΩ stays in z, so the
estimate keeps integral action on the true residual (its fixed point is ê = 0 in the observed
directions), while the ringing its own updates cause does not feed back -- without it the loop
diverged at g = 1/4 to 1/6 on the seats' 17 Hz tone (the 16-18 Hz modes ring for about 0.5 s).

The gain follows the loop's own error: g_b = g until ``PERSISTENCE`` periods in a row have an
error power |ê_b|² above ``ERROR_RATIO`` x the disturbance estimate's |z_b|² (the control adds
vibration: a path error beyond the margin below) -- |z_b|² taken no lower than ``NOTCH_FLOOR`` x its
running mean over 1 / g_slow periods, since where the passive level dips (the 17 Hz notch of the
sweep, ~30 dB down) the residual of the tracking alone exceeds it and a cut there only slows the
tracking out of the notch; then g_b halves (down to g_slow = 1 /
``slow_time_constant_periods``) and the gain it recovers to (by the factor 1 + g_slow per period) is
lowered by ``CEILING_FACTOR``: the loop settles on a gain it tolerates.  Start-up from rest (a
controller started with the run, ``start_gain`` given): the load fades in and the plant rings up
while the estimate lags, so the gain is kept above ``g + (g_0 - g) e^(-b / n_0)`` (``start_gain``
g_0, ``start_periods`` n_0, b the completed blocks) until the first gain cut ends it for good; a
later switch-on onto a steady disturbance keeps g (the adapter passes no start gain).

Why it converges (quasi-static plant, one harmonic, true path S, x = P F̂): with Ŝ = S,
``z_b = P F`` whatever Y is -- the observation does not depend on the command, the loop is open
and F̂ converges geometrically, factor ``1 - g`` per period in the observed directions.  With a path
error Ŝ = c S (c = gamma e^{j theta}) and full control (Ŝ L = 1 on the range, L the command map),
``z_b = P F + (1 - 1/c) x_b``, so ``x_b+1 = x_b + g (P F - x_b / c)``: factor ``1 - g / c``, stable for
``g / gamma < 2 cos theta`` -- at g = 1 and gamma = 1 up to theta = ±60°, at g = 1/2 and
-3 dB (gamma = 0.71) up to ±69°.  The fixed point is ``x = c P F``, i.e. ``S Y = P F``: the model
error in the gain and phase of Ŝ does not bias the converged command (internal model).  Where it
stops: beyond that phase (the test on a synthetic plant shows both sides), and when the plant's
own transients are not quasi-static within a period (lightly damped modes near h f ring for
several periods: with the path error the ringing term is off by K's error too, and the loop
needs a time constant of the order of the modes' decay; measured in benchmarks/bench_limit.py).
"""
from __future__ import annotations

import math

import numpy as np

from davi.control.laws.common.command import ControllerDiverged, TonalCommand, check_positive_int, project_amplitude_sum
from davi.control.laws.common.gain_schedule import ErrorGainSchedule

__all__ = ["PhasorObserver", "regularised_solve"]

TWO_PI = 2.0 * math.pi


def regularised_solve(A: np.ndarray, b: np.ndarray, reg: float) -> np.ndarray:
    """x = (A^H A + eps I)^-1 A^H b with ``eps = reg * tr(A^H A) / n`` (A (m, n)); reg = 0 with a
    rank-deficient A gives the minimum-norm least-squares solution."""
    AhA = A.conj().T @ A
    n = AhA.shape[0]
    eps = reg * AhA.trace().real / n
    if eps > 0:
        return np.linalg.solve(AhA + eps * np.eye(n), A.conj().T @ b)
    return np.linalg.lstsq(A, b, rcond=None)[0]


class PhasorObserver(TonalCommand):
    """Hub-load observer and effort-weighted command per harmonic (module docstring).

    ``harmonics``: e.g. (1,) or (1, 2); ``n_sources``: the hub-load components n of P.
    ``time_constant_periods``: 1 / g, > 0 (periods of the reference); ``source_reg`` eps and
    ``effort_reg`` beta (relative, >= 0); ``force_limit`` [N] on ``sum_h |Y_hr|`` or None;
    ``max_source`` [N]: divergence guard on |F̂| (ControllerDiverged).
    :meth:`step` takes the phase, the error sample and the paths at the current bΩ.
    """

    def __init__(self, harmonics, n_actuators, n_sensors, n_sources, time_constant_periods=2.0,
                 source_reg=1e-3, effort_reg=1e-3, force_limit=None, max_source=1e12, transient=None,
                 sample_period=None, slow_time_constant_periods=None, start_gain=None, start_periods=1.0):
        self.harmonics = tuple(check_positive_int("harmonic", h) for h in harmonics)
        if not self.harmonics or len(set(self.harmonics)) != len(self.harmonics):
            raise ValueError(f"harmonics must be distinct integers >= 1, got {harmonics!r}")
        self.n_actuators = check_positive_int("n_actuators", n_actuators)
        self.n_sensors = check_positive_int("n_sensors", n_sensors)
        self.n_sources = check_positive_int("n_sources", n_sources)
        if not time_constant_periods > 0:
            raise ValueError(f"time_constant_periods must be > 0, got {time_constant_periods!r}")
        for name, v in (("source_reg", source_reg), ("effort_reg", effort_reg)):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
        if force_limit is not None and not (math.isfinite(force_limit) and force_limit > 0):
            raise ValueError(f"force_limit must be positive and finite (N) or None, got {force_limit!r}")
        self.gain = 1.0 / float(time_constant_periods)
        self.slow_gain = self.gain if slow_time_constant_periods is None else min(self.gain, 1.0 / slow_time_constant_periods)
        self._gains = ErrorGainSchedule(self.gain, self.slow_gain)     # control/laws/common/gain_schedule.py
        self.source_reg, self.effort_reg = float(source_reg), float(effort_reg)
        if start_gain is not None and not (math.isfinite(start_gain) and 0 < start_gain <= 1):
            raise ValueError(f"start_gain must be in (0, 1] or None, got {start_gain!r}")
        if not (math.isfinite(start_periods) and start_periods > 0):
            raise ValueError(f"start_periods must be finite and > 0 (periods), got {start_periods!r}")
        self.start_gain, self.start_periods = start_gain, float(start_periods)
        self._starting = start_gain is not None and start_gain > self.gain   # the start-up floor is on
        self.force_limit, self.max_source = force_limit, float(max_source)
        H = len(self.harmonics)
        self._Y = np.zeros((H, self.n_actuators), dtype=complex)
        self._F = np.zeros((H, self.n_sources), dtype=complex)
        self._acc = np.zeros((H, self.n_sensors), dtype=complex)
        self._count = 0
        self._start = None                       # phase at which the current block started
        self._h = np.array(self.harmonics, dtype=float)
        self.blocks = 0                          # completed observer updates
        self.transient = transient
        if transient is not None:
            if not (sample_period and sample_period > 0):
                raise ValueError(f"a transient model needs the sample period > 0 [s], got {sample_period!r}")
            if transient.b.shape[1] != self.n_actuators or transient.c.shape[0] != self.n_sensors:
                raise ValueError(f"transient model shapes b {transient.b.shape}, c {transient.c.shape} do not "
                                 f"match {self.n_actuators} actuators and {self.n_sensors} sensors")
            self._ring = np.zeros((H, len(transient.lam)), dtype=complex)    # δ per harmonic and mode
        self.sample_period = sample_period

    @property
    def source_estimate(self) -> np.ndarray:
        """(H, n) complex hub-load phasors F̂ [N, N m]."""
        return self._F.copy()

    @property
    def gain_now(self) -> float:
        """The gain of the error schedule (control/laws/common/gain_schedule.py) now."""
        return self._gains.gain_now

    @property
    def gain_ceiling(self) -> float:
        return self._gains.gain_ceiling

    def _schedule(self, error_power: float, disturbance_power: float) -> None:
        """One period's error and disturbance-estimate powers to the gain schedule; a cut ends the
        start-up floor for good."""
        if self._gains.update(error_power, disturbance_power):
            self._starting = False

    @property
    def gain_used(self) -> float:
        """The update's gain at this block: g_b of the schedule, not below the start-up floor
        g + (g_0 - g) e^(-b / n_0) (b completed blocks) while that is on (module docstring)."""
        if not self._starting:
            return self.gain_now
        return max(self.gain_now, self.gain + (self.start_gain - self.gain) * math.exp(-self.blocks / self.start_periods))

    def _command_map(self, S, P) -> np.ndarray:
        """(R, n): Y = (Ŝ^H Ŝ + beta I)^-1 Ŝ^H P F."""
        return np.linalg.solve(S.conj().T @ S + self.effort_weight(S) * np.eye(self.n_actuators), S.conj().T @ P)

    def output(self, phase: float) -> np.ndarray:
        """Commands y (R,) [N] at ``phase`` with the current amplitudes."""
        return (self._Y * np.exp(1j * self._h * phase)[:, None]).real.sum(axis=0)

    def step(self, phase, error, paths) -> np.ndarray:
        """Accumulate one error sample (E,) at ``phase``; at the end of a period update F̂ and Y with
        ``paths()`` -> (bΩ [Hz], Ŝ (E, R) of each harmonic, P (E, n) of each harmonic, the factor Ŝ / S
        of each harmonic (known delays, path error: it scales the transient model)), called only then.
        Returns the commands y (R,) at ``phase``."""
        if not math.isfinite(phase):
            raise ValueError(f"phase must be a finite float [rad], got {phase!r}")
        if self._start is None:
            self._start = self._last = phase
        rot = np.exp(-1j * self._h * phase)
        self._acc += rot[:, None] * error
        self._count += 1
        step = phase - self._last
        self._last = phase
        if phase + step - self._start >= TWO_PI * (1.0 - 1e-9):      # the next sample starts a new period
            self._update(*paths())
            self._start = self._start + TWO_PI if phase + step - self._start < 2 * TWO_PI else phase + step
        return (self._Y * rot.conj()[:, None]).real.sum(axis=0)

    def _update(self, frequency_hz, s_hats, p_hats, factors):
        e_hat = (2.0 / self._count) * self._acc
        if not np.all(np.isfinite(e_hat)):
            bad = int(np.flatnonzero(~np.all(np.isfinite(e_hat), axis=0))[0])
            raise ControllerDiverged(f"error[{bad}] (input non-finite)", math.nan, math.inf)
        tr = self.transient
        if tr is not None:          # the ringing left by the observer's own command steps, mean over the block
            a = tr.lam[None, :] - 1j * TWO_PI * frequency_hz * self._h[:, None]     # (H, m)
            aT = a * (self._count * self.sample_period)
            decay = np.exp(aT)
            ringing = self._ring * np.expm1(aT) / aT
            self._ring *= decay
        kept = np.empty_like(self._Y)            # the command of the old estimate on the new paths
        zs = []
        for i, (S, P) in enumerate(zip(s_hats, p_hats)):
            z = e_hat[i] + S @ self._Y[i]
            if tr is not None:
                z -= factors[i] * (tr.c @ ringing[i])
            zs.append(z)
        self._schedule(float(np.sum(np.abs(e_hat) ** 2)), float(sum(np.vdot(z, z).real for z in zs)))
        for i, (S, P, z) in enumerate(zip(s_hats, p_hats, zs)):
            command = self._command_map(S, P)
            kept[i] = command @ self._F[i]
            self._F[i] += self.gain_used * regularised_solve(P, z - P @ self._F[i], self.source_reg)
            self._Y[i] = command @ self._F[i]
        if self.force_limit is not None:
            self._Y[...] = project_amplitude_sum(self._Y, self.force_limit)
            kept = project_amplitude_sum(kept, self.force_limit)
        if tr is not None:          # each mode's envelope jumps by ½ b ΔY / (λ - jω) at the step
            self._ring += 0.5 * ((self._Y - kept) @ tr.b.T) / a
        big = float(np.abs(self._F).max())
        if not big < self.max_source:
            raise self.source_diverged(big)
        self._acc[...] = 0.0
        self._count = 0
        self.blocks += 1
