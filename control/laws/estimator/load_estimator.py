"""Tonal control by hub-load estimation on the plant model's own time responses (numpy, and the
compiled kernels of control/laws/estimator/kernel.py: the normal equations and their Cholesky solve).

Convention of the seed's FXLMS (:mod:`davi.control.laws.fxlms.lms`): commands ``y = Re(Y_h e^{j h phi})`` per
harmonic h of the reference phase phi, ``e = d - Ŝ Y`` in phasors. The disturbance is the response of
the hub load ``f(t) = Re(F_h e^{j h phi(t)})`` (n = 6 components; F_h, relative to the reference phase,
is constant while the rotor speed sweeps: the load turns with the rotor).

The quasi-static observer (:mod:`davi.control.laws.observer.phasor`) reads the error as ``P(f) F`` at each period.
In a sweep that is not true: the lightly damped modes near bΩ ring for ~0.5 s and the 5-10 Hz
gearbox modes for 2-4 s, so the sensors carry the plant's transient response to the chirp, to the
load's onset and to the controller's own command changes, and an estimate of F wanders with them.
Here the controller carries a time-domain copy of the model (:class:`UnitResponseModel`: the
linearised plant in modal form, stepped exactly like the linear engine, with the amplifier's current
loop, the hold and the read delay; the modes above ~100 Hz in their quasi-static periodic steady
state) and runs it on what it knows:

- the unit-load responses ``c_hi(t), s_hi(t)`` (E,) at the error sensors: the model driven by
  ``cos(h phî(t))`` or ``sin(h phî(t))`` on component i alone, started in the periodic steady state;
  the disturbance of a constant F is then exactly ``sum_hi Re(F_hi) c_hi - Im(F_hi) s_hi`` -- chirp,
  ringing and all;
- the free decay ``Re(a_m w_m(t))``, ``w_m = yz_m e^{λ_m t}``, of each elastic mode m between 1 Hz and
  twice the band's top (unknown coefficients a_m: whatever state the structure is in at the start,
  e.g. ringing from the load's onset, which the steady-state start does not have);
- the command's response ``ŷ_u(t)``: the model driven by the command as the controller believes the
  plant receives it, ``Re(c Y_h e^{j h phî})`` with the path error c of its Ŝ (1 without one).

With ``H_k`` the rows of those regressors and ``theta`` = (Re F, Im F, Re a, Im a) (the load's
columns scaled to unit primary-path norm), the estimate is exponentially weighted least squares::

    eps_k  = e_k - ŷ_u,k                              the error less the command's modelled response
    Λ_b    = λ Λ_b-1 + sum_k H_kᵀ H_k,   β_b = λ β_b-1 + sum_k H_kᵀ eps_k     over a block of N samples
    theta*_b = (Λ_b + rho I)^-1 (β_b + rho theta_b-1),   rho = source_reg tr(Λ_b) / dim(theta)
    theta_b = theta_b-1 + g_b (theta*_b - theta_b-1),   g_b = 1 - (1 - g)^(periods of the block)
    Y_h    = L_h F̂_h,   L = (Ŝᴴ Ŝ + beta I)^-1 Ŝᴴ P                  effort-weighted optimum for D = P F

``λ = exp(-(periods of the block) / memory_periods)``; rho keeps the directions the sensors do not
see at this frequency where they were; P and Ŝ are the phasor tables at the estimated bΩ (P with the
read delay, Ŝ with every known delay and the path error); Y is projected on the force limit
``sum_h |Y_hr| <= force_limit``. The relaxation g per period is ``start_gain`` g_0 at the start of a
controller started with the run (plant at rest, load fading in) and relaxes to ``gain`` as
``g + (g_0 - g) e^(-n / start_periods)``; a controller switched on onto a steady tone uses ``gain``.
The first fit waits for one period of data (fewer equations than parameters before). Every row
(error and regressors alike: a linear filter commutes with the regression) is the mean of two
samples, which keeps Nyquist content out of the fit (the ρ = 1 trapezoidal rule's start-up
oscillation of the accelerations in the Exudyn engine); an optional band-pass at h x bΩ
(:class:`BandPass`, ``band_hz``) keeps out everything non-tonal.

Why it converges: with the true path (c = 1) the regression does not depend on the command at all:
the loop is open, a constant F is recovered as soon as the data span it, then held whatever the
frequency does -- no lag in the sweep, no feedback of the ringing (the synthetic-plant test finds
the load to 1e-3). With a path error Ŝ = c S the residual of the command's response, ``(1/c - 1) Ŝ Y``
in steady state, enters the estimate. Quasi-statically, with full control (Ŝ L = 1 on the range)
and a fit that follows the data within a period, the observed disturbance x = P F̂ follows
``x_b+1 = x_b + g (P F - x_b / c)`` per period: stable for ``g / |c| < 2 cos(arg c)``, with the fixed
point ``S Y = P F`` (the path error does not bias the converged command). g = 0.15 keeps the margin
to ±80° at -3 dB; no gain survives beyond ±90° (the synthetic-plant test shows both sides). The
fit's memory lags the loop, so the bound is indicative: measured on the default plant (17 Hz
switch-on, benchmarks/bench_limit.py) g = 1 does not converge at -3 dB and ±40°, g = 0.15 does at
±40° and ±3 dB. Where it stops: beyond that margin, a model that is not the plant (the fit absorbs the
mismatch as a load: the Exudyn plant agrees with the linear one to 0.5 %), loads that are not tonal.
"""
from __future__ import annotations

import math
from collections import deque

import numpy as np

from davi.control.laws.common.command import ControllerDiverged, TonalCommand, check_positive_int, project_amplitude_sum
from davi.control.laws.estimator.kernel import normal_equations, relaxed_command
from davi.control.laws.estimator.model import BandPass, UnitResponseModel

__all__ = ["UnitResponseModel", "LoadEstimator"]

WARM_UP_PERIODS = 1.0   # periods of bΩ of data before the first fit (fewer equations than parameters before)


class LoadEstimator(TonalCommand):
    """Hub-load estimation on the model's unit-load responses and the effort-weighted command (module
    docstring). :meth:`step` takes each controller sample: phase, bΩ estimate, the error read, and the
    paths at bΩ (called at the block updates only)."""

    def __init__(self, model: UnitResponseModel, harmonics, n_sensors, memory_periods=8.0, update_samples=8,
                 source_reg=1e-4, effort_reg=0.05, force_limit=None, max_source=1e12, path_error=1.0,
                 steps_per_sample=1, delay_samples=0, column_scale=None, steady_start=True, band_hz=0.0,
                 free_modes=(), gain=0.15, start_gain=None, start_periods=15.0):
        self.model = model
        self.harmonics = tuple(check_positive_int("harmonic", h) for h in harmonics)
        if not self.harmonics or len(set(self.harmonics)) != len(self.harmonics):
            raise ValueError(f"harmonics must be distinct integers >= 1, got {harmonics!r}")
        self.n_sensors = check_positive_int("n_sensors", n_sensors)
        if model.yz.shape[0] != self.n_sensors:
            raise ValueError(f"the model has {model.yz.shape[0]} error channels, the controller {n_sensors}")
        if not (math.isfinite(memory_periods) and memory_periods > 0):
            raise ValueError(f"memory_periods must be finite and > 0, got {memory_periods!r}")
        self.memory = float(memory_periods)
        self.update_samples = check_positive_int("update_samples", update_samples)
        for name, v in (("source_reg", source_reg), ("effort_reg", effort_reg)):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
        if force_limit is not None and not (math.isfinite(force_limit) and force_limit > 0):
            raise ValueError(f"force_limit must be positive and finite (N) or None, got {force_limit!r}")
        self.source_reg, self.effort_reg, self.force_limit = float(source_reg), float(effort_reg), force_limit
        self.max_source, self.path_error = float(max_source), complex(path_error)
        self.steps = check_positive_int("steps_per_sample", steps_per_sample)
        self.sample_period = self.steps * model.step_size
        self.steady_start = bool(steady_start)
        H, n, R = len(self.harmonics), model.hub0.shape[1], model.act.shape[1]
        self.n_sources, self.n_actuators = n, R
        self.n_load = 2 * n * H
        self._free = np.asarray(free_modes, dtype=int)
        self.n_theta = self.n_load + 2 * len(self._free)
        scale = np.ones(n) if column_scale is None else np.asarray(column_scale, dtype=float)
        if scale.shape != (n,) or not np.all(scale > 0):
            raise ValueError(f"column_scale must be {n} positive numbers, got {column_scale!r}")
        self._scale = np.tile(scale, 2 * H)                               # theta = scale x theta~
        # unit-load columns: for each harmonic, cos then sin, each over the n components
        self._hub0 = np.tile(model.hub0, 2 * H) * self._scale
        self._hub1 = np.tile(model.hub1, 2 * H) * self._scale
        self._yu_hub = np.tile(model.yu_hub, 2 * H) * self._scale
        self._sign = np.tile(np.repeat([1.0, -1.0], n), H)                # d = Re(F) c - Im(F) s
        m = len(model.ez)
        self._Z = np.zeros((m, self.n_load + 1), dtype=complex)        # last column: the command's response
        self._ez = model.ez[:, None]
        if model.rigid is not None:
            phi_r, r0, r1, ract, yr = model.rigid
            self._rigid = (phi_r, np.tile(r0, 2 * H) * self._scale, np.tile(r1, 2 * H) * self._scale, ract, yr)
            self._X = np.zeros((len(phi_r), self.n_load + 1))
        else:
            self._rigid, self._X = None, None
        self._h = np.array(self.harmonics, dtype=float)
        self._Y = np.zeros((H, R), dtype=complex)
        self._theta = np.zeros(self.n_theta)
        self._lam = np.zeros((self.n_theta, self.n_theta))
        self._eye = np.eye(self.n_theta)
        self._beta = np.zeros(self.n_theta)
        self._cholesky = (np.zeros((self.n_theta, self.n_theta)), np.zeros(self.n_theta))   # the update's factor, solution
        self._free_ez = model.ez[self._free] ** self.steps
        self._free_yz = np.ascontiguousarray(model.yz[:, self._free])
        self._free_z = np.zeros(len(self._free), dtype=complex)   # free decay of each mode since the start
        self._count = 0
        self._filter = (BandPass(self.harmonics, band_hz, self.sample_period, (self.n_sensors, self.n_theta + 2))
                        if band_hz else None)
        self._x = np.zeros((self.n_sensors, self.n_theta + 2))
        self._x_prev = np.zeros_like(self._x)
        self._force = np.zeros(R)                  # the amplifier replica's delivered force (model's belief)
        self._believed = np.zeros(R)               # the model's command now in effect
        self._queue = deque([np.zeros(R)] * int(delay_samples))
        self._phase = self._v = None               # the model's last phase and unit-input values
        self.blocks = 0
        if not (math.isfinite(gain) and 0 < gain <= 1):
            raise ValueError(f"gain must be in (0, 1], got {gain!r}")
        if start_gain is not None and not (math.isfinite(start_gain) and gain <= start_gain <= 1):
            raise ValueError(f"start_gain must be in [gain, 1] or None, got {start_gain!r}")
        if not (math.isfinite(start_periods) and start_periods > 0):
            raise ValueError(f"start_periods must be finite and > 0, got {start_periods!r}")
        self.gain, self.start_gain, self.start_periods = float(gain), start_gain, float(start_periods)
        self._elapsed = 0.0                                 # periods of bΩ since the first sample
        self._rows = np.zeros((self.update_samples, self.n_sensors, self.n_theta + 2))
        # unit-load inputs: v = basis @ [cos h phi, sin h phi]_h
        self._basis = np.zeros((self.n_load, 2 * H))
        for i in range(H):
            self._basis[2 * n * i:2 * n * i + n, 2 * i] = 1.0
            self._basis[2 * n * i + n:2 * n * (i + 1), 2 * i + 1] = 1.0
        self._YY = np.zeros((2, H, R), dtype=complex)      # the command, then the model's belief of it
        self._res_hub = np.zeros((H, self.n_sensors, n), dtype=complex)   # the left-out modes, scaled columns
        self._res_u = np.zeros((H, self.n_sensors), dtype=complex)        # ... their response to the command
        self._res_freq = self._res_lag_freq = self._res_gains = self._res_act = None
        self._maps = (None, [])                           # (bΩ, the command map L of each harmonic there)
        self._weights = np.zeros((H, R, 2))
        self._block = None                                # the block kernels (control.laws.estimator.block), when used
        self._ahead = (0, None)                           # the last commands_ahead: samples read before, peek
        self._due = None                                  # the command of a sample read with the last block

    # ------------------------------------------------------------------ results
    @property
    def source_estimate(self) -> np.ndarray:
        """(H, n) complex hub-load phasors F̂ [N, N m]."""
        th = (self._theta[:self.n_load] * self._scale).reshape(len(self.harmonics), 2, self.n_sources)
        return th[:, 0] + 1j * th[:, 1]

    # ------------------------------------------------------------------ the model
    def _inputs(self, phase: float) -> np.ndarray:
        """(2 n H,) values of the unit-load inputs cos(h phi), sin(h phi) at ``phase``."""
        cs = []
        for h in self.harmonics:
            cs += (math.cos(h * phase), math.sin(h * phase))
        return self._basis @ cs

    def _start(self, read_phase: float, frequency_hz: float) -> None:
        """The model at the first error read: the unit loads in their periodic steady state
        (``steady_start``, the default: whatever the structure does besides is the free-decay
        columns' part) or at rest; the command's column at rest."""
        self._phase, self._v = read_phase, self._inputs(read_phase)
        self._residual(frequency_hz)
        if self.steady_start:
            Z, X = self.model.steady_state(read_phase, frequency_hz, self.harmonics)
            self._Z[:, :-1] = Z * self._scale
            if self._X is not None:
                self._X[:, :-1] = X * self._scale
        if len(self._free):         # the free-decay columns: unit initial states, scaled like the load's columns
            load = np.linalg.norm(self._model_output()[:, :-1], axis=0)
            typical = float(np.mean(load)) if load.size and np.mean(load) > 0 else 1.0
            self._free_z[...] = typical / np.maximum(np.linalg.norm(self._free_yz, axis=0), 1e-300)

    def _advance(self, read_phase: float) -> None:
        """Step the model over the ``steps`` integration steps from the last error read to this one
        (phase interpolated linearly between them), the amplifier replica with the command in effect."""
        m, p0, v0, f = self.model, self._phase, self._v, self._force
        for i in range(1, self.steps + 1):
            v1 = self._inputs(read_phase if i == self.steps else p0 + (read_phase - p0) * i / self.steps)
            f0, f = f, f + m.amplifier_gain * (self._believed - f)
            Z = self._Z
            Z *= self._ez
            Z[:, :-1] += self._hub0 * v0 + self._hub1 * v1
            Z[:, -1] += m.act @ f if m.act0 is None else m.act @ f + m.act0 @ f0
            if self._X is not None:
                phi_r, r0, r1, ract, _ = self._rigid
                self._X = phi_r @ self._X
                self._X[:, :-1] += r0 * v0 + r1 * v1
                self._X[:, -1] += ract @ f
            v0 = v1
        self._force, self._phase, self._v = f, read_phase, v0

    def _model_output(self) -> np.ndarray:
        """The model's channels (E, 2 n H + 1) at the last error read: unit-load columns, then the command's."""
        m = self.model
        out = (m.yz @ self._Z).real
        out[:, :-1] += self._yu_hub * self._v
        out[:, -1] += m.yu_act @ self._force
        if self._X is not None:
            out += self._rigid[4] @ self._X
        if m.residual is not None:
            n = self.n_sources
            for i, h in enumerate(self.harmonics):
                rot = complex(math.cos(h * self._phase), math.sin(h * self._phase))
                r = self._res_hub[i] * rot
                out[:, 2 * n * i:2 * n * i + n] += r.real
                out[:, 2 * n * i + n:2 * n * (i + 1)] += r.imag
                out[:, -1] += (self._res_u[i] * rot).real
        return out

    def _residual(self, frequency_hz: float) -> None:
        """The left-out modes' gains at bΩ (:meth:`residual_gains`), and their response to the command
        the model believes in, through the amplifier's loop."""
        if self.model.residual is None:
            return
        self.residual_gains(frequency_hz)
        for i, g in enumerate(self._res_act):
            self._res_u[i] = g @ self._YY[1, i]

    def residual_gains(self, frequency_hz: float) -> None:
        """The left-out modes' gains at bΩ to the hub load (recomputed when the estimate of bΩ moves by
        > 1e-4 Hz) and to the command, through the loop's lag (at each new bΩ)."""
        if self.model.residual is None:
            return
        if self._res_freq is None or abs(frequency_hz - self._res_freq) > 1e-4:
            self._res_freq = frequency_hz
            self._res_gains = [self.model.residual_gains(frequency_hz, h) for h in self.harmonics]
            for i, (g_hub, _) in enumerate(self._res_gains):
                self._res_hub[i] = g_hub * self._scale[:self.n_sources]
        if self._res_lag_freq != frequency_hz:     # the left-out modes' gain to the command, through the loop's lag
            a, self._res_lag_freq = self.model.amplifier_gain, frequency_hz
            self._res_act = []
            for h, (_, g_act) in zip(self.harmonics, self._res_gains):
                z1 = np.exp(-2j * math.pi * h * frequency_hz * self.model.step_size)
                self._res_act.append(g_act * (a / (1.0 - (1.0 - a) * z1)))

    def residual_state(self) -> tuple:
        """What :meth:`residual_gains` changes, for :meth:`restore_residual` (the last item: the hub gains)."""
        return self._res_freq, self._res_gains, self._res_lag_freq, self._res_act, self._res_hub.copy()

    def restore_residual(self, state: tuple) -> None:
        """The left-out modes' gains as :meth:`residual_state` saw them."""
        self._res_freq, self._res_gains, self._res_lag_freq, self._res_act, hub = state
        self._res_hub[...] = hub

    # ------------------------------------------------------------------ the loop
    def step(self, phase: float, frequency_hz: float, error, paths) -> np.ndarray:
        """One controller sample: the error (E,) read one integration step before this sample at
        ``phase`` [rad] and bΩ estimate ``frequency_hz``; ``paths()`` -> (Ŝ (E, R) of each harmonic,
        P (E, n) of each harmonic) at that bΩ, called at the block updates. Returns the commands (R,)."""
        if self._due is not None:          # this sample was read with the last block (read_ahead), its command made
            command, self._due = self._due, None
            return command
        if not math.isfinite(phase):
            raise ValueError(f"phase must be a finite float [rad], got {phase!r}")
        read_phase = phase - 2.0 * math.pi * frequency_hz * self.model.step_size   # the read: one step before
        if self._phase is None:
            self._start(read_phase, frequency_hz)
        else:
            self._advance(read_phase)
        out = self._model_output()
        e = np.asarray(error, dtype=float)
        if not math.isfinite(e @ e):
            bad = int(np.flatnonzero(~np.isfinite(e))[0])
            raise ControllerDiverged(f"error[{bad}] (input non-finite)", math.nan, math.inf)
        x = self._x
        x[:, :self.n_load] = out[:, :-1] * self._sign
        if len(self._free):         # Re(w a) = a Re(w) - b Im(w) for a = a + j b: the interleaved conj(w)
            x[:, self.n_load:self.n_theta] = np.conj(self._free_yz * self._free_z).view(float)
            self._free_z *= self._free_ez
        x[:, -2] = out[:, -1]
        x[:, -1] = e
        pair = 0.5 * (x + self._x_prev)          # the mean of two samples: no Nyquist content (the ρ = 1 trapezoidal
        self._x_prev[...] = x                      # rule's start-up oscillation of the accelerations) in the fit
        self._rows[self._count] = pair if self._filter is None else self._filter(pair, frequency_hz)
        self._count += 1
        if self._count >= self.update_samples:
            self._update(frequency_hz, paths)
        return self._command(phase)

    def _command(self, phase: float) -> np.ndarray:
        """The command (R,) at ``phase`` and the model's belief of it (after the delay)."""
        if len(self.harmonics) == 1:
            rot = complex(math.cos(self.harmonics[0] * phase), math.sin(self.harmonics[0] * phase))
        else:
            rot = np.exp(1j * self._h * phase)[:, None]
        both = (self._YY * rot).real.sum(axis=1)
        believed = both[1]
        if self._queue:
            self._queue.append(believed)
            believed = self._queue.popleft()
        self._believed = believed
        return both[0]

    # ------------------------------------------------------------------ blocks (control.laws.estimator.block)
    def free_samples(self) -> int:
        """How many of the next samples command without their error: up to the next update (its
        command made already when the last block read it), none before the first sample, with the
        band-pass or with several integration steps per sample."""
        if self._phase is None or self._filter is not None or self.steps != 1:
            return 0
        return self.update_samples - self._count - 1 + (self._due is not None)

    def commands_ahead(self, phases, freqs, peek=None) -> np.ndarray:
        """(P, R) the commands of the next P <= :meth:`free_samples` samples at the estimated ``phases``
        [rad] and bΩ ``freqs`` [Hz]; their errors follow with :meth:`read_ahead`. ``peek``: (phase, bΩ)
        of the sample after them, when known: if it is the next update's, :meth:`read_ahead` may
        take its error too, update and make its command."""
        if len(phases) > self.free_samples():
            raise ValueError(f"{len(phases)} samples ahead, only {self.free_samples()} before the next update")
        if self._block is None:
            from davi.control.laws.estimator.block import EstimatorBlock
            self._block = EstimatorBlock(self, self.update_samples)
        due, self._due = self._due, None
        skip = 0 if due is None else 1
        commands = self._block.commands(self, phases[skip:], freqs[skip:]) if len(phases) > skip else np.zeros((0, self.n_actuators))
        last = self._count + len(phases) - skip == self.update_samples - 1
        self._ahead = (skip, peek if last else None)
        if due is None:
            return commands
        out = np.empty((len(commands) + 1, self.n_actuators))
        out[0], out[1:] = due, commands
        return out

    def read_ahead(self, errors, paths=None) -> None:
        """The errors read at the samples of the last :meth:`commands_ahead` (P rows), and at its peek
        (one row more): then the update, and the peek's command for :meth:`step` (``paths``: bΩ ->
        what ``step`` calls ``paths()``)."""
        e = np.asarray(errors, dtype=float)
        if not math.isfinite(e.sum()):             # a NaN or an infinity anywhere (bounded signals cannot overflow)
            raise ControllerDiverged("error (input non-finite)", math.nan, math.inf)
        skip, peek = self._ahead
        e = e[skip:]
        n = self._block.pending
        if peek is not None and len(e) > n and paths is not None:
            self._block.extend(self, *peek)
            self._block.read(self, e[:n + 1])
            self._update(peek[1], lambda: paths(peek[1]))
            self._due = self._command(peek[0])
        elif n:
            self._block.read(self, e[:n])

    def _update(self, frequency_hz: float, paths) -> None:
        rows = self._rows[:self._count].reshape(-1, self.n_theta + 2)
        periods = self._count * frequency_hz * self.sample_period
        work, target = self._cholesky
        rho, solved = normal_equations(rows, self._lam, self._beta, self._theta, math.exp(-periods / self.memory),
                                       self.source_reg, work, target)     # and their Cholesky solve
        self._elapsed += periods
        self._count = 0
        if self._elapsed < WARM_UP_PERIODS:      # the first fit waits for a full period of data
            return
        self.finish_update(frequency_hz, paths, periods, rho, solved)

    def finish_update(self, frequency_hz: float, paths, periods: float, rho: float, solved: bool) -> None:
        """The update after its normal equations (the estimate's relaxation, the command, its limit):
        ``periods`` of bΩ in the block, ``rho`` and ``solved`` as ``normal_equations`` returned them."""
        target = self._cholesky[1]
        if not solved:                             # not positive definite to round-off: LU
            target = np.linalg.solve(self._lam + rho * self._eye, self._beta + rho * self._theta)
        if self._maps[0] != frequency_hz:          # the command maps at this bΩ (the estimate holds between pulses)
            self._maps = (frequency_hz, self.command_maps(paths))
        big, top = relaxed_command(self._theta, target, 1.0 - (1.0 - self.gain_now) ** periods, self._scale,
                                   self.n_sources, self._maps[1], self._Y)
        if not big < self.max_source:
            raise self.source_diverged(big)
        if self.force_limit is not None and (len(self.harmonics) > 1 or top > self.force_limit):
            self._Y[...] = project_amplitude_sum(self._Y, self.force_limit)
        self._YY[0] = self._Y
        self._YY[1] = self.path_error * self._Y
        self._residual(frequency_hz)
        self._weights = None
        self.blocks += 1

    def command_maps(self, paths) -> np.ndarray:
        """(H, R, n) the command map L_h = (Ŝᴴ Ŝ + beta I)^-1 Ŝᴴ P of each harmonic for ``paths()`` (Ŝ and P
        of each harmonic at one bΩ)."""
        return np.array([np.linalg.solve(S.conj().T @ S + self.effort_weight(S) * np.eye(self.n_actuators),
                                         S.conj().T @ P) for S, P in zip(*paths())])

    @property
    def weights(self) -> np.ndarray:
        """(H, R, 2) the commands as FXLMS weights [N], as of the last update (a new array at each)."""
        if self._weights is None:
            self._weights = TonalCommand.weights.fget(self)
        return self._weights

    @property
    def gain_now(self) -> float:
        """The estimate's relaxation gain per period now: g, or from rest g + (g_0 - g) e^(-n / n_0)
        (``start_gain`` g_0, ``start_periods`` n_0, n the periods since the first sample)."""
        if self.start_gain is None:
            return self.gain
        return self.gain + (self.start_gain - self.gain) * math.exp(-self._elapsed / self.start_periods)
