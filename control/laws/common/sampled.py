"""A sampled control law in the time loop: the base of every law's controller (model.step_logic.Controller).

The controller is a sampled system of its own: it runs at ``sample_rate_hz`` (period T_c, a whole
multiple m of the integration step h), holds its outputs between samples (zero-order hold) and
may add a computation delay of d samples. The plant calls :meth:`FxlmsController.update` at every
step with the TRUE rotor phase and bΩ; the reference source (control.reference) turns them into
the controller's own estimate, and only the samples at multiples of T_c are used.

Known delays are in the controller's model Ŝ (:func:`sampling_factor`), so the adaptation sees
the path as it really is. At a sample at hook time t_k the error read is that of t_k - h (the
hook reads the sensors of the previous step) and the command u_k = Re(Y e^{j h φ̂(t_k)}) is held
for the m steps ending at t_k .. t_k + (m - 1) h, after d samples. The plant then sees, at the
tone ω, the command multiplied by::

    K(ω) = e^{-jωh} · e^{-jω d T_c} · (1/m) Σ_{i=0}^{m-1} e^{-jω i h}

(read delay, computation delay, hold: the fundamental of the held staircase sampled at the step
ends, where the implicit integrator evaluates the load). Ŝ = 10^(g/20) e^{jφ_err} K S with the
path error of ``[fxlms] path_error_gain_db`` / ``path_error_phase_deg``.
"""
from __future__ import annotations

from collections import deque

import numpy as np

from davi.control.laws.common.reference import ExactReference
from davi.control.laws.common.secondary_path import SecondaryPath
from davi.model.params_base import ParameterError
from davi.model.step_logic import ControllerBase


def samples_per_step(sample_rate_hz: float, step_size: float) -> int:
    """m = T_c / h, a whole number >= 1; otherwise a ParameterError (bad input) naming both settings."""
    ratio = 1.0 / (sample_rate_hz * step_size)
    m = int(round(ratio))
    if m < 1 or abs(ratio - m) > 1e-6 * ratio:
        raise ParameterError(f"the controller period 1 / fxlms.sample_rate_hz = {1e3 / sample_rate_hz:g} ms is not a "
                         f"whole multiple of the integration step solver.step_size = {1e3 * step_size:g} ms "
                         f"(ratio {ratio:.6g}); choose sample_rate_hz = 1 / (n x step_size)")
    return m


def sampling_factor(freq_hz, step_size: float, steps_per_sample: int, delay_samples: int = 0) -> np.ndarray:
    """K(ω) of the module docstring at ``freq_hz`` (array): what the plant sees per unit command."""
    w = 2 * np.pi * np.asarray(freq_hz, dtype=float)
    m = steps_per_sample
    hold = np.mean([np.exp(-1j * w * i * step_size) for i in range(m)], axis=0)
    return np.exp(-1j * w * step_size * (1 + delay_samples * m)) * hold


def path_error_factor(gain_db: float = 0.0, phase_deg: float = 0.0) -> complex:
    """10^(g/20) e^{jφ}: the controller's Ŝ relative to the true path."""
    return 10.0 ** (gain_db / 20.0) * np.exp(1j * np.radians(phase_deg))


class SampledController(ControllerBase):
    """Sampling, reference, hold, delays and logs of a law's controller (module docstring).

    ``path``: the true-plant table (or another plant's, for a model error); the controller's Ŝ is
    ``path.scaled(K · path_error)``. A law's controller derives from it, sets ``self.law`` (its core:
    the commands' state, ``n_actuators``, ``weights``) and implements :meth:`control_step` and
    :meth:`effort_weights`; a law that commands samples without their error says how many in
    :meth:`free_samples` and takes their errors in :meth:`law_read_ahead`.
    """

    def __init__(self, path: SecondaryPath, step_size: float, switch_on_time: float = 0.0, *,
                 sample_rate_hz: float | None = None, computation_delay_samples: int = 0, reference=None,
                 harmonics=(1,), path_error: complex = 1.0):
        self.h = step_size
        self.m = 1 if sample_rate_hz is None else samples_per_step(sample_rate_hz, step_size)
        self.sample_rate_hz = 1.0 / (self.m * step_size)
        self.delay = int(computation_delay_samples)
        if self.delay < 0:
            raise ValueError(f"fxlms.computation_delay_samples must be >= 0, got {computation_delay_samples!r}")
        self.harmonics = tuple(harmonics)
        for k in self.harmonics:
            path(path.freq_hz[0], k)                    # a harmonic that is not tabulated fails here
        self.true_path = path
        self.path_factor = lambda f: path_error * sampling_factor(f, step_size, self.m, self.delay)   # Ŝ / S
        self.path = path.scaled(self.path_factor)
        self.channels = path.channels
        self.reference = ExactReference() if reference is None else reference
        self.switch_on_time = switch_on_time
        self.zero = np.zeros(path.table.shape[2])
        self._queue = deque([self.zero] * self.delay)
        self._held = self.zero
        self._pending = None                # (t, estimate) read by commands_ahead for a later update()
        self._on = False                    # whether the last sample was on (switched on, with an estimate)
        self._ahead = (False, [])           # the last commands_ahead: on, its times
        self.log_t, self.log_w = [], []

    def s_hats(self, frequency_hz: float) -> list[np.ndarray]:
        """The controller's Ŝ of each harmonic at bΩ = ``frequency_hz``."""
        return [self.path(frequency_hz, k) for k in self.harmonics]

    def effort_weights(self, frequency_hz: float) -> list[float]:
        """β_h of each harmonic at bΩ = ``frequency_hz``: the law's effort weight."""
        raise NotImplementedError(f"{type(self).__name__}.effort_weights")

    def control_step(self, phase_hat: float, f_hat: float, signals: np.ndarray) -> np.ndarray:
        """One controller sample with the estimated phase and bΩ: the commands (R,) [N]."""
        raise NotImplementedError(f"{type(self).__name__}.control_step")

    def free_samples(self) -> int:
        """How many samples from now the law commands without their error (0: it needs every one)."""
        return 0

    def law_read_ahead(self, signals: np.ndarray) -> None:
        """The errors of the samples :meth:`commands_ahead` commanded while on (a law with
        :meth:`free_samples` takes them)."""
        raise NotImplementedError(f"{type(self).__name__} commands no samples ahead")

    def update(self, t: float, phase: float, frequency_hz: float, signals: np.ndarray) -> np.ndarray:
        estimate = self._estimate(t, phase, frequency_hz)       # the sensor sees every step
        if self.m > 1 and int(round(t / self.h)) % self.m:
            return self._held                                    # zero-order hold between samples
        if not self._is_on(t, estimate):
            y = self.zero
        else:
            y = self.control_step(*estimate, signals)
            self.log_t.append(t)
            self.log_w.append(self.law.weights)
        if self.delay:
            y = self._delayed(y)
        self._held = y
        return y

    def _estimate(self, t: float, phase: float, frequency_hz: float):
        """The reference's (φ̂, f̂) at t (None: none yet); each step's once, also when
        :meth:`commands_ahead` read it first."""
        if self._pending is not None and self._pending[0] == t:
            estimate, self._pending = self._pending[1], None
            return estimate
        return self.reference(t, phase, frequency_hz)

    def _is_on(self, t: float, estimate) -> bool:
        self._on = not (t < self.switch_on_time or estimate is None)
        return self._on

    def plannable(self) -> bool:
        """Whether :meth:`commands_ahead` can give two or more steps now, without reading the reference:
        one integration step per sample, and off or between two updates of a law with :meth:`free_samples`."""
        if self.m != 1:
            return False
        return not self._on or self.free_samples() >= 2

    def commands_ahead(self, t: np.ndarray, phase: np.ndarray, frequency_hz: np.ndarray) -> np.ndarray | None:
        """(P, R) the outputs of the next P <= len(t) :meth:`update` calls, at the times ``t`` with the true
        ``phase`` and bΩ, when they do not depend on the signals those calls read: off (before the
        switch-on or the reference's first estimate) or between two updates of a law that says how many
        samples it commands without their error (``free_samples``, e.g. the hub-load estimator). The
        signals follow with :meth:`read_ahead`. None (nothing changed): call :meth:`update`."""
        if self.m != 1:
            return None
        ts = _floats(t)
        first = self._estimate(ts[0], float(phase[0]), float(frequency_hz[0]))
        on = self._is_on(ts[0], first)
        if not on:
            cap = len(ts)
        else:
            cap = min(len(ts), self.free_samples())
        if cap < 2:
            self._pending = (ts[0], first)
            return None
        estimates, peek = [first], None
        n = min(cap + 1, len(ts))                        # and the sample after them (the peek), when there is one
        # on and staying on (times past the switch-on): the reference's estimates at once, if it can
        fast = self.reference.ahead(ts[1:n], _floats(phase[1:n]), _floats(frequency_hz[1:n])) if on else None
        if fast is not None:                             # all on: the last one is the peek when the law stops there
            self._on = True
            if n == cap + 1:
                self._pending = (ts[cap], fast[-1])
                estimates, peek = [first] + fast[:-1], fast[-1]
            else:
                estimates += fast
        else:
            for j in range(1, n):
                estimate = self.reference(ts[j], float(phase[j]), float(frequency_hz[j]))
                on_j = self._is_on(ts[j], estimate)
                if j == cap or on_j != on:
                    self._pending = (ts[j], estimate)
                    peek = estimate if on and on_j else None
                    break
                estimates.append(estimate)
        P = len(estimates)
        if on:
            phases, freqs = zip(*estimates)
            y = self.law.commands_ahead(phases, freqs, peek)
        else:
            y = np.zeros((P, len(self.zero)))
        if self.delay:
            y = np.array([self._delayed(row) for row in y])
        self._held = y[-1]
        self._ahead = (on, ts[:P])
        return y

    def _delayed(self, y: np.ndarray) -> np.ndarray:
        self._queue.append(y)
        return self._queue.popleft()

    def read_ahead(self, signals: np.ndarray) -> None:
        """The signals (P', E) read by the first P' calls of the last :meth:`commands_ahead`, and
        by the call after them (P + 1 rows: the law may update on it and make that call's output)."""
        on, ts = self._ahead
        if on and len(signals):
            n = min(len(signals), len(ts))
            self.log_t.extend(ts[:n])
            self.log_w.extend([self.law.weights] * n)
            self.law_read_ahead(signals)

    def state_history(self) -> tuple[np.ndarray, np.ndarray]:
        """(times (K,), weights (K, 2 R H): harmonic 1's w_FR0, w_FR1, w_FL0, ..., then harmonic 2's)
        recorded at the controller samples while it was on."""
        n = 2 * self.law.n_actuators * len(self.harmonics)
        return np.asarray(self.log_t), np.asarray(self.log_w).reshape(-1, n)


def _floats(values) -> list:
    """A list of floats from a list (as the step logic's grid hands them) or an array."""
    return values if isinstance(values, list) else np.asarray(values, dtype=float).tolist()
