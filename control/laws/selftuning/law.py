"""A self-tuning tonal controller: it identifies the path it controls in flight (numpy only).

Convention of the seed's FXLMS: commands ``y_r = Re(Y_hr e^{j h phi})`` per harmonic h of the
reference phase phi, error phasors ``ê = d - G Y``. Per harmonic and per period of the reference
(the whole period cancels the other harmonics and the 2 h phi image of the demodulation)::

    ê_b, Ŷ_b = (2 / N_b) Σ_k (e_k, y_k) e^{-j h phi_k}         demodulated error and command
    (d̂, Ĝ) <- Kalman update with (ê_b, Ŷ_b)                   identifier.PathIdentifier

The command demodulated from what was really sent is what the identifier pairs with the error,
whoever made it. Two ways of making it:

- **following** an inner law (``inner``: the hub-load estimator on the controller's model, the
  best law where its model is right): its commands go out unchanged while the identifier learns
  from them and the supervisor watches the error against the identified disturbance;
- **self-tuning**, from the supervisor's first intervention on (or from the start without an inner
  law): the cautious effort-weighted optimum for the identified (d̂, Ĝ), relaxed::

      Y*    = (Ĝᴴ W Ĝ + β I + κ C)⁻¹ Ĝᴴ W d̂
      Y_b+1 = Y_b + g_b (Y* - Y_b),  then the force limit, then + probe p_b+1

  starting from rest: the followed law's command is what went wrong, and unwinding it at the gain g
  would keep the excursion going.

**Caution** (Johnson's cautious self-tuning regulator). With G uncertain, the expected cost is
``|d̂ - Ĝ Y|²_W + Yᴴ C Y`` with ``C = Σ_i w_i c_i² P_GGᵀ`` (the identifier's relative covariance of
a row, scaled to row i and summed with the sensor weights): a direction of Y whose effect is not
known costs what its uncertainty could do; ``κ`` (``caution``) scales it (0: certainty
equivalence).

**Why it converges.** With Ĝ = G the update is Y_b+1 - Y_opt = (1 - g)(Y_b - Y_opt): geometric.
With an error the increment is ``g (ĜᴴWĜ + B)⁻¹ (Ĝᴴ W ê - B Y)``, stable while the eigenvalues of
(ĜᴴWĜ + B)⁻¹ĜᴴWG keep a positive real part: the 90° criterion on Ĝ's phase error, which the
identifier keeps as the payload, the airframe or a fault move the path. The relation is quasi-static:
the modes near bΩ ring for ~0.5 s after a command change, so g stays of the order of the inverse of
their decay in periods (``gain`` 0.12: ~8 periods).

**Excitation.** The command's own changes identify G along the directions the command moves in.
Where the identifier says a combination of actuators is known worse than ``probe_target`` (relative
spread, :meth:`PathIdentifier.excitation`: the persistent-excitation measure), a probe is added
along it: ``probe_limit`` x the force limit x min(1, spread / probe_target - 1), its phase turned by
90° every ``probe_hold`` periods (zero mean over four holds); while following, the probe rides on
the inner law's command.

**Sensor health.** A channel whose samples over a period are all zero is dead: weight 0 from then
on (nobody tells the controller). A channel whose broadband power (the period's sample power less
its tonal part) exceeds ``NOISY_RATIO`` x the median channel's gets the weight (median / its own),
so a noisy sensor does not steer the command. The inner law reads the channels as they are.

**Supervisor** (:class:`~davi.control.gain_schedule.Supervisor`, built on the error schedule): an
error above the identified disturbance, a command pinned at the force limit while the error grows,
or an innovation the model does not explain makes the loop self-tuning (when following) and
re-identifies (the covariance widened to the prior's spread); if the error stays above the
disturbance at the slowest gain the actuators go to zero force for a while, then the loop resumes.
Every intervention is logged (:attr:`interventions`).
"""
from __future__ import annotations

import math

import numpy as np

from davi.control.laws.common.command import ControllerDiverged, TonalCommand, project_amplitude_sum
from davi.control.laws.common.gain_schedule import Supervisor
from davi.control.laws.selftuning.identifier import PathIdentifier

TWO_PI = 2.0 * math.pi
NOISY_RATIO = 10.0       # broadband power over the median channel's above which a sensor's weight drops
PINNED = 0.99            # a command at this fraction of the force limit counts as pinned


class SelfTuningLaw(TonalCommand):
    """The loop of the module docstring for ``harmonics`` (e.g. (1,)), R actuators and E error channels.
    ``inner``: another law's sampled controller (control.laws.common.sampled.SampledController, e.g. the
    hub-load estimator's) to follow until the supervisor's first intervention; None: self-tuning from
    the start. ``paths()`` -> [Ŝ (E, R)] per harmonic at the current bΩ: the model's Ŝ, read once, as
    the identifier's prior."""

    def __init__(self, harmonics, n_actuators: int, n_sensors: int, *, gain: float, slow_gain: float,
                 effort_reg: float, caution: float, force_limit: float, probe_limit: float, probe_target: float,
                 probe_hold: int, noise: float, d_walk: float, d_walk_per_hz: float, g_walk: float,
                 g_walk_per_hz: float, prior_spread: float, off_updates: int = 12, hold_updates: int = 24,
                 inner=None, take_over_floor: float = 0.3, max_force_scale: float = 1e6):
        self.harmonics = tuple(int(h) for h in harmonics)
        self.n_actuators, self.n_sensors = int(n_actuators), int(n_sensors)
        if not 0 < gain <= 1 or not 0 < slow_gain <= gain:
            raise ValueError(f"gain must be in (0, 1] and slow_gain in (0, gain], got {gain!r}, {slow_gain!r}")
        if not (force_limit > 0 and math.isfinite(force_limit)):
            raise ValueError(f"force_limit must be finite and > 0 (N), got {force_limit!r}")
        if not 0 <= probe_limit <= 0.05:
            raise ValueError(f"probe_limit must be in [0, 0.05] (fraction of the force limit), got {probe_limit!r}")
        self.effort_reg, self.caution = float(effort_reg), float(caution)
        self.force_limit = float(force_limit)
        self.probe_limit, self.probe_target, self.probe_hold = float(probe_limit), float(probe_target), int(probe_hold)
        self._identifier_options = dict(noise=noise, d_walk=d_walk, d_walk_per_hz=d_walk_per_hz, g_walk=g_walk,
                                        g_walk_per_hz=g_walk_per_hz, prior_spread=prior_spread)
        self.supervisor = Supervisor(gain, slow_gain, off_updates, hold_updates, take_over_floor)
        self.inner = inner
        H = len(self.harmonics)
        self._h = np.array(self.harmonics, dtype=float)
        self._Y = np.zeros((H, self.n_actuators), dtype=complex)       # the own command state (no probe)
        self._probe_now = np.zeros((H, self.n_actuators), dtype=complex)
        self._acc_e = np.zeros((H, self.n_sensors), dtype=complex)
        self._acc_y = np.zeros((H, self.n_actuators), dtype=complex)
        self._power = np.zeros(self.n_sensors)
        self._count = 0
        self._start = self._last = self._step = None
        self._pending = None                       # (phases, commands, bΩ) of the last commands_ahead
        self.identifiers: list[PathIdentifier] | None = None
        self._f_last = None
        self.weights_e = np.ones(self.n_sensors)                      # sensor weights w_i
        self.dead = np.zeros(self.n_sensors, dtype=bool)
        self.blocks = 0
        self.max_force = max_force_scale * self.force_limit
        self.excitation_log: list[tuple[float, float, float]] = []     # (t, worst spread, probe amplitude [N])
        self.period_log: list[tuple] = []     # per period: (bΩ [Hz], following, [Ĝ per harmonic], probe (H, R))
        self.time = 0.0
        self.following = inner is not None

    @property
    def interventions(self) -> list[dict]:
        return self.supervisor.log

    @property
    def gain_now(self) -> float:
        return self.supervisor.gain_now

    @property
    def weights(self) -> np.ndarray:
        """(H, R, 2) the command now as FXLMS weights: the inner law's while following."""
        return self.inner.law.weights if self.following else self.as_weights(self._Y + self._probe_now)

    def effort_weight(self, G: np.ndarray, w: np.ndarray | None = None) -> float:
        """β = effort_reg tr(Ĝᴴ W Ĝ) / R."""
        w = self.weights_e if w is None else w
        return self.effort_reg * float(np.sum(w[:, None] * np.abs(G) ** 2)) / G.shape[1]

    # ------------------------------------------------------------------ one sample
    def step(self, phase: float, frequency_hz: float, error: np.ndarray, paths) -> np.ndarray:
        """One error sample (E,) at ``phase`` [rad] and bΩ ``frequency_hz``; returns the commands y (R,)."""
        if not math.isfinite(phase):
            raise ValueError(f"phase must be a finite float [rad], got {phase!r}")
        if self.following:
            y = self.inner.control_step(phase, frequency_hz, error) + self._own(phase, self._probe_now)
        else:
            y = self._own(phase, self._Y + self._probe_now)
        self._take(phase, frequency_hz, np.asarray(error, dtype=float), y, paths)
        return y

    def _own(self, phase: float, Y: np.ndarray) -> np.ndarray:
        return (Y * np.exp(1j * self._h * phase)[:, None]).real.sum(axis=0)

    def _take(self, phase: float, frequency_hz: float, error: np.ndarray, y: np.ndarray, paths) -> None:
        """Accumulate one sample; at the end of a period the update (with ``paths()``)."""
        if self._start is None:
            self._start = self._last = phase
        rot = np.exp(-1j * self._h * phase)[:, None]
        self._acc_e += rot * error
        self._acc_y += rot * y
        self._power += error * error
        self._count += 1
        self._step = phase - self._last if phase != self._last else self._step
        self._last = phase
        step = self._step or 0.0
        if step and phase + step - self._start >= TWO_PI * (1.0 - 1e-9):      # the next sample starts a new period
            self._update(frequency_hz, paths())
            self._start = self._start + TWO_PI if phase + step - self._start < 2 * TWO_PI else phase + step

    # ------------------------------------------------------------------ blocks (the linear engine's plans)
    def free_samples(self) -> int:
        """Samples the loop commands without their error: the inner law's while following, else up to
        one before the end of the period (margin one sample), none before two samples were seen."""
        if self._step is None:
            return 0
        left = int((TWO_PI * (1.0 - 1e-9) - (self._last + self._step - self._start)) / self._step) - 1
        if self.following:
            return max(0, min(self.inner.free_samples(), left))
        return max(0, left)

    def commands_ahead(self, phases, freqs, peek=None) -> np.ndarray:
        """(P, R) commands of the next P <= :meth:`free_samples` samples at the estimated ``phases``."""
        ph = np.asarray(phases, dtype=float)
        rot = np.exp(1j * ph[:, None] * self._h[None, :])                       # (P, H)
        if self.following:
            y = np.asarray(self.inner.law.commands_ahead(phases, freqs, None), dtype=float)
            y = y + np.einsum("ph,hr->pr", rot, self._probe_now).real
        else:
            y = np.einsum("ph,hr->pr", rot, self._Y + self._probe_now).real
        self._pending = (ph, y, np.asarray(freqs, dtype=float))
        return y

    def read_ahead(self, errors) -> None:
        """The errors of the last :meth:`commands_ahead`'s samples (a peek row more is left to :meth:`step`)."""
        ph, y, f = self._pending
        e = np.asarray(errors, dtype=float)[:len(ph)]
        if not math.isfinite(e.sum()):
            raise ControllerDiverged("error (input non-finite)", math.nan, math.inf)
        if self.following:
            self.inner.law_read_ahead(e)
        rot = np.exp(-1j * ph[:len(e), None] * self._h[None, :])                # (P, H)
        self._acc_e += rot.T @ e
        self._acc_y += rot.T @ y[:len(e)]
        self._power += np.sum(e * e, axis=0)
        self._count += len(e)
        if len(e):
            steps = np.diff(np.concatenate([[self._last], ph[:len(e)]]))
            self._step = float(steps[-1]) if steps[-1] else self._step
            self._last = float(ph[len(e) - 1])
        self._pending = None

    # ------------------------------------------------------------------ the period's update
    def _health(self, e_hat: np.ndarray) -> None:
        """Dead and noisy channels from this period's samples (module docstring)."""
        mean_power = self._power / self._count
        self.dead |= mean_power == 0.0
        tonal = 0.5 * np.sum(np.abs(e_hat) ** 2, axis=0)
        broadband = np.maximum(mean_power - tonal, 0.0)
        live = ~self.dead
        w = np.where(live, 1.0, 0.0)
        if live.sum() >= 2:
            ref = float(np.median(broadband[live]))
            noisy = live & (broadband > NOISY_RATIO * ref) & (ref > 0)
            w[noisy] = ref / broadband[noisy]
        self.weights_e = w

    def _update(self, frequency_hz: float, s_hats) -> None:
        e_hat = (2.0 / self._count) * self._acc_e
        y_hat = (2.0 / self._count) * self._acc_y
        if not np.all(np.isfinite(e_hat)):
            bad = int(np.flatnonzero(~np.all(np.isfinite(e_hat), axis=0))[0])
            raise ControllerDiverged(f"error[{bad}] (input non-finite)", math.nan, math.inf)
        self._health(e_hat)
        w = self.weights_e
        if self.identifiers is None:
            self.identifiers = [PathIdentifier(S, self.force_limit, **self._identifier_options) for S in s_hats]
            self._f_last = frequency_hz
        df = frequency_hz - self._f_last
        self._f_last = frequency_hz
        innovation = 0.0
        for i, ident in enumerate(self.identifiers):
            ident.predict(df * self.harmonics[i])
            innovation = max(innovation, ident.update(e_hat[i], y_hat[i]))
        error_power = float(np.sum(w * np.sum(np.abs(e_hat) ** 2, axis=0)))
        disturbance_power = float(sum(np.sum(w * np.abs(ident.disturbance) ** 2) for ident in self.identifiers))
        pinned = bool(np.any(np.abs(y_hat).sum(axis=0) >= PINNED * self.force_limit))
        if self.following:
            if self.supervisor.take_over(self.time, error_power, disturbance_power, pinned):
                self.following = False
                self._Y[...] = 0.0                 # the followed law's command is what went wrong: from rest
                for ident in self.identifiers:
                    ident.forget()
        elif self.supervisor.review(self.time, error_power, disturbance_power, pinned, innovation):
            for ident in self.identifiers:
                ident.forget()
        if self.supervisor.off:
            self._Y[...] = 0.0
        elif not self.following:
            g = self.supervisor.gain_now
            for i, ident in enumerate(self.identifiers):
                self._Y[i] += g * (self._target(ident, w) - self._Y[i])
            self._Y[...] = project_amplitude_sum(self._Y, self.force_limit * (1.0 - self.probe_limit))
        self._probe_now = np.zeros_like(self._Y) if self.supervisor.off else self._probe()
        self.period_log.append((frequency_hz, self.following, [ident.path for ident in self.identifiers],
                                self._probe_now.copy()))
        big = float(np.abs(self._Y).max(initial=0.0))
        if not big < self.max_force:
            raise ControllerDiverged("command |Y| (N)", big, self.max_force)
        self._acc_e[...] = 0.0
        self._acc_y[...] = 0.0
        self._power[...] = 0.0
        self._count = 0
        self.blocks += 1

    def _target(self, ident: PathIdentifier, w: np.ndarray) -> np.ndarray:
        """Y* of one harmonic: the cautious effort-weighted optimum for the identified (d̂, Ĝ)."""
        G, d = ident.path, ident.disturbance
        GhW = G.conj().T * w[None, :]
        A = GhW @ G + self.effort_weight(G, w) * np.eye(self.n_actuators)
        if self.caution:
            A = A + self.caution * float(np.sum(w * ident.c ** 2)) * ident.path_covariance.T
        return np.linalg.solve(A, GhW @ d)

    def _probe(self) -> np.ndarray:
        """(H, R) the probe of the next period along each harmonic's worst-known combination."""
        probe = np.zeros_like(self._Y)
        turn = 1j ** ((self.blocks // max(self.probe_hold, 1)) % 4)
        worst, amp_n = 0.0, 0.0
        for i, ident in enumerate(self.identifiers):
            spread, v = ident.excitation()
            worst = max(worst, spread)
            if self.probe_limit <= 0 or self.probe_target <= 0:
                continue
            a = self.probe_limit * min(1.0, max(spread / self.probe_target - 1.0, 0.0))
            amp_n = max(amp_n, a)
            probe[i] = a * self.force_limit * turn * v / max(np.abs(v).max(), 1e-300)
        self.excitation_log.append((float(self.time), worst, amp_n * self.force_limit))
        return probe
