"""Multichannel tonal FXLMS controller (seed section 4, eqs. 13-31), numpy only.

Signals and conventions (the seed's, eq. 20): ``e = d - S * y``.

* Reference (eq. 13, L = 2): ``x(phi) = [cos phi, sin phi]``, phi the rotor
  reference phase [rad] at the tonal frequency (blade-passing, b*Omega).
* Weights (eqs. 14-15): ``w`` (R, 2); command (eqs. 17-18)
  ``y_r = w[r,0] cos phi + w[r,1] sin phi = Re(Y_r e^{j phi})`` with the
  complex command amplitude ``Y_r = w[r,0] - j w[r,1]`` [N].
* Filtered reference (eqs. 25-28) for a secondary-path estimate ``s_hat``
  (E, R) at the current frequency: ``x'_er = [Re(s_er e^{j phi}),
  Re(-j s_er e^{j phi})]``, i.e. the response of sensor e to unit cosine and
  sine commands of actuator r.
* Update (eqs. 29-31), one call per sample:
  ``w_r <- alpha w_r + mu_eff sum_e Q_e x'_er e_e``.  In complex form this is
  ``W <- alpha W + mu_eff e^{j phi} (s_hat^T (Q e))`` with ``W = w0 + j w1 =
  conj(Y)``, which is how it is computed (one (E,)x(E,R) product per step).

Averaged behaviour (small mu_eff, N = 2 pi / (omega h) samples per period,
the 2-phi ripple averaged out; D, Y phasors, S the true path)::

    Y_{k+1} = alpha Y_k + (mu_eff / 2) s_hat^H Q (D - S Y_k)

* Converged point: ``Y = (s_hat^H Q S + beta I)^-1 s_hat^H Q D`` with
  ``beta = 2 (1 - alpha) / mu_eff`` -- for ``s_hat = S`` the effort-weighted
  optimum of :func:`davi.control.harmonic_optimum.optimal_harmonic_control` with
  ``G = -S`` (see :func:`leak_effort_weight`).
* Mode lambda of ``s_hat^H Q S`` (alpha = 1): factor ``1 - mu_eff lambda / 2``
  per sample, stable for ``0 < mu_eff < 4 Re(lambda) / |lambda|^2`` (the
  textbook bound ``2 Re/|.|^2`` (Elliott) is for the per-period phasor iteration, whose
  step is ``mu_eff N / 2``); hence tolerance of +-90 deg phase error in s_hat.
  Time constant ``tau = 2 / (mu_eff Re(lambda) N)`` periods.
* Beyond averaging: the update also carries ``conj(E) e^{-2j phi}``, so when
  the optimum leaves a residual (E > R, leak, force limit) the weights ripple
  at 2 phi and the ripple feeds back into the mean: a bias of relative order
  ``1 / (4 pi tau)`` (measured 0.6 % at tau = 10 periods, 8x4 random plant),
  predicted to ~1e-5 by :func:`davi.control.harmonic_optimum.fxlms_steady_state`.
  The same coupling shrinks the +-90 deg phase margin (asymmetrically in the
  sign of the error) for modes faster than about one period; keep every
  mode's tau >~ 2 periods.

Normalised variant (``normalized=True``): ``mu_eff = mu / (p + reg)`` with
``p = sum_e Q_e sum_r |s_hat_er|^2 = sum_e Q_e |x'_e|^2`` -- the weighted
filtered-reference power, which for a tonal reference is exactly constant
over the period (``|[Re z, Im z]| = |z|``).  For a SISO plant with a correct
estimate the time constant is then ``2 / (mu N)`` periods, independent of the
plant gain; the remaining frequency dependence is the number of samples per
period N, removed by choosing ``mu = mu_for_time_constant(tau, N)`` (the
``mu`` property may be reset when the rotor speed changes).  MIMO: mode
lambda converges with ``tau = 2 p / (mu Re(lambda) N)``, and since
``sum lambda = p`` the per-sample update is stable for ``0 < mu < 2`` (s_hat = S).
Without normalisation ``mu_eff = mu``.

Several harmonics: :class:`davi.control.laws.fxlms.harmonics.HarmonicsFxlms`.
"""
from __future__ import annotations

import math

import numpy as np

from davi.control.laws.common.command import ControllerDiverged, check_positive_int

__all__ = [
    "ControllerDiverged",
    "Fxlms",
    "amplitudes_to_weights",
    "leak_effort_weight",
    "mu_for_time_constant",
    "weights_to_amplitudes",
]


def weights_to_amplitudes(weights) -> np.ndarray:
    """FXLMS weights (R, 2) -> complex command amplitudes Y (R,) [N].

    ``y_r(t) = w_r0 cos phi + w_r1 sin phi = Re(Y_r e^{j phi})``, ``Y_r = w_r0 -
    j w_r1``.  In the seed's convention ``e = d - S y`` this Y is the ``u`` of
    :func:`~davi.control.harmonic_optimum.optimal_harmonic_control` with ``G = -S``.
    """
    w = np.asarray(weights, dtype=float)
    if w.ndim != 2 or w.shape[1] != 2:
        raise ValueError(f"weights must have shape (R, 2), got {w.shape}")
    return w[:, 0] - 1j * w[:, 1]


def amplitudes_to_weights(amplitudes) -> np.ndarray:
    """Complex command amplitudes Y (R,) [N] -> FXLMS weights (R, 2)."""
    y = np.asarray(amplitudes, dtype=complex)
    if y.ndim != 1:
        raise ValueError(f"amplitudes must have shape (R,), got {y.shape}")
    return np.stack([y.real, -y.imag], axis=1)


def leak_effort_weight(mu_eff: float, leak: float) -> float:
    """Effort weight beta equivalent to the leak: ``beta = 2 (1 - alpha) / mu_eff``.

    ``mu_eff`` is the per-sample step (``mu``, or ``mu / (p + reg)`` when
    normalised).  The factor 2 comes from averaging ``x' x'^T`` over a period.
    """
    if not mu_eff > 0:
        raise ValueError(f"mu_eff must be > 0, got {mu_eff!r}")
    return 2.0 * (1.0 - leak) / mu_eff


def mu_for_time_constant(tau_periods: float, samples_per_period: float) -> float:
    """Normalised step ``mu = 2 / (tau N)`` for a time constant of tau periods.

    Exact (averaged) for a SISO plant with a correct estimate; for MIMO the
    mode lambda of ``s_hat^H Q S`` has time constant ``tau p / Re(lambda)``.
    ``samples_per_period`` N = 2 pi / (omega h).
    """
    if not (tau_periods > 0 and samples_per_period > 0):
        raise ValueError(
            f"tau_periods and samples_per_period must be > 0, got "
            f"{tau_periods!r}, {samples_per_period!r}")
    return 2.0 / (tau_periods * samples_per_period)


class Fxlms:
    """Tonal multichannel FXLMS controller with explicit state (eq. 31).

    Parameters
    ----------
    n_actuators, n_sensors : R, E.
    mu : step size >= 0 (0 freezes the weights, so y stays at its value).
        Without normalisation its unit is (N / sensor unit)^2, so that
        ``mu |s|^2`` is dimensionless; with ``normalized=True`` mu is
        dimensionless (see module docstring).
    leak : alpha in (0, 1]; 1 means no leak.
    sensor_weights : (E,) Q_e >= 0, not all zero (eq. 30); default ones.
    normalized : divide mu by the weighted filtered-reference power p + reg.
    reg : regulariser added to p [(sensor unit / N)^2], >= 0; keeps the
        step finite when s_hat is (nearly) zero.
    force_limit : amplitude limit [N] on each actuator, positive finite, or
        None.  Applied as a projection of the weights: after each update a
        weight pair with ``hypot(w_r0, w_r1) > limit`` is scaled back onto the
        circle.  So ``|y_r(t)| <= limit`` at every sample, the state never
        winds up beyond what is commanded (projected gradient: converges to
        the constrained optimum of the averaged problem, and restarts from a
        bounded point when the limit is raised or removed).  Settable.
    max_amplitude : divergence guard [N], > 0: if a weight amplitude reaches
        it (or any weight is non-finite) :class:`ControllerDiverged` is
        raised.  The default stops a runaway long before float overflow.
    """

    def __init__(self, n_actuators, n_sensors, mu, leak=1.0, sensor_weights=None,
                 *, normalized=False, reg=1e-20, force_limit=None,
                 max_amplitude=1e15):
        self.n_actuators = check_positive_int("n_actuators", n_actuators)
        self.n_sensors = check_positive_int("n_sensors", n_sensors)
        self.mu = mu
        self.leak = leak
        self.normalized = bool(normalized)
        self.reg = reg
        self.force_limit = force_limit
        self.max_amplitude = max_amplitude
        E, R = self.n_sensors, self.n_actuators
        if sensor_weights is None:
            self._q = None
        else:
            q = np.array(sensor_weights, dtype=float)
            if q.shape != (E,):
                raise ValueError(
                    f"sensor_weights must have shape ({E},) (n_sensors), got {q.shape}")
            if not (np.all(np.isfinite(q)) and np.all(q >= 0) and np.any(q > 0)):
                raise ValueError(
                    f"sensor_weights must be finite, >= 0 and not all zero, got {q}")
            self._q = q
            self._q_col = q[:, None].astype(complex)
        self._shape_s = (E, R)
        self._shape_e = (E,)
        self._v = np.empty(E, dtype=complex)          # Q e, cast to complex
        self._qs = np.empty((E, R), dtype=complex)    # Q s_hat (normalised, weighted)
        self._amp = np.empty(R)
        self._w = np.zeros((R, 2))
        self._W = self._w.view(np.complex128)[:, 0]   # w0 + j w1 = conj(Y), a view

    # -- validated settable parameters -------------------------------------
    @property
    def mu(self) -> float:
        """Step size (>= 0); may be changed between steps."""
        return self._mu

    @mu.setter
    def mu(self, value):
        v = float(value)
        if not (math.isfinite(v) and v >= 0):
            raise ValueError(f"mu must be finite and >= 0, got {value!r}")
        self._mu = v

    @property
    def leak(self) -> float:
        """Leak alpha in (0, 1] (eq. 31)."""
        return self._leak

    @leak.setter
    def leak(self, value):
        v = float(value)
        if not 0.0 < v <= 1.0:
            raise ValueError(f"leak must be in (0, 1], got {value!r}")
        self._leak = v

    @property
    def reg(self) -> float:
        """Regulariser of the normalisation [(sensor unit / N)^2], >= 0."""
        return self._reg

    @reg.setter
    def reg(self, value):
        v = float(value)
        if not (math.isfinite(v) and v >= 0):
            raise ValueError(f"reg must be finite and >= 0, got {value!r}")
        self._reg = v

    @property
    def force_limit(self):
        """Actuator amplitude limit [N] or None; may be changed between steps."""
        return self._force_limit

    @force_limit.setter
    def force_limit(self, value):
        if value is not None:
            v = float(value)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"force_limit must be positive and finite (N) or None, got {value!r}")
            value = v
        self._force_limit = value

    @property
    def max_amplitude(self) -> float:
        """Divergence bound on each weight amplitude [N]."""
        return self._max_amp

    @max_amplitude.setter
    def max_amplitude(self, value):
        v = float(value)
        if not v > 0:  # inf allowed: then only non-finite weights raise
            raise ValueError(f"max_amplitude must be > 0, got {value!r}")
        self._max_amp = v

    @property
    def sensor_weights(self) -> np.ndarray:
        """Q diagonal (E,), a copy."""
        return np.ones(self.n_sensors) if self._q is None else self._q.copy()

    # -- state ---------------------------------------------------------------
    @property
    def weights(self) -> np.ndarray:
        """Weights w (R, 2) [N], a copy: ``y_r = w_r0 cos phi + w_r1 sin phi``."""
        return self._w.copy()

    @property
    def amplitudes(self) -> np.ndarray:
        """Complex command amplitudes Y (R,) [N], ``Y_r = w_r0 - j w_r1``."""
        return self._W.conj()

    @property
    def step_amplitudes(self) -> np.ndarray:
        """|Y_r| (R,) [N] after the last :meth:`step`'s update, before its limit (the array it keeps)."""
        return self._amp

    def set_amplitudes(self, amplitudes) -> None:
        """The commands' complex amplitudes Y (R,) [N] from now on (e.g. after a joint limit's projection)."""
        self._W[...] = np.conj(amplitudes)

    def reset(self, weights=None) -> None:
        """Set the weights to zero, or to ``weights`` (R, 2) [N]."""
        if weights is None:
            self._w[...] = 0.0
            return
        w = np.asarray(weights, dtype=float)
        if w.shape != self._w.shape:
            raise ValueError(f"weights must have shape {self._w.shape}, got {w.shape}")
        if not np.all(np.isfinite(w)):
            raise ValueError("weights must be finite")
        self._w[...] = w

    def output(self, phase: float) -> np.ndarray:
        """Commands y (R,) [N] at ``phase`` [rad] with the current weights."""
        return (self._W * complex(math.cos(phase), -math.sin(phase))).real

    def effective_mu(self, s_hat) -> float:
        """Per-sample step mu_eff for this s_hat (E, R) (module docstring)."""
        if not self.normalized:
            return self._mu
        s_hat = self._check_array("s_hat", s_hat, self._shape_s, complex)
        return self._mu / (self._power(s_hat) + self._reg)

    def _power(self, s_hat) -> float:
        if self._q is None:
            return np.vdot(s_hat, s_hat).real
        np.multiply(self._q_col, s_hat, out=self._qs)
        return np.vdot(s_hat, self._qs).real

    # -- the time step -----------------------------------------------------
    def step(self, phase, s_hat, error, phase_out=None) -> np.ndarray:
        """Update the weights with one error sample and return the commands.

        phase : reference phase [rad] of the error sample (finite float).
        s_hat : (E, R) complex secondary-path estimate at the current
            frequency [sensor unit / N].  Sign convention e = d - S y.
        error : (E,) measured error signals [sensor unit] at ``phase``.
        phase_out : phase [rad] at which the returned command is evaluated
            (e.g. that of the coming step); default ``phase``.  A constant
            offset between the two is a delay that belongs in s_hat.
        Returns y (R,) [N], a new array.  Raises ControllerDiverged.
        """
        if s_hat.__class__ is not np.ndarray or s_hat.shape != self._shape_s:
            s_hat = self._check_array("s_hat", s_hat, self._shape_s, complex)
        if error.__class__ is not np.ndarray or error.shape != self._shape_e:
            error = self._check_array("error", error, self._shape_e, float)
        if not math.isfinite(phase):
            raise ValueError(f"phase must be a finite float [rad], got {phase!r}")
        c, s = math.cos(phase), math.sin(phase)
        mu = self._mu
        if self.normalized:
            mu = mu / (self._power(s_hat) + self._reg)
        v = self._v
        if self._q is None:
            v[:] = error
        else:
            np.multiply(error, self._q, out=v)
        g = v @ s_hat                       # sum_e Q_e e_e s_hat_er, (R,)
        W = self._W
        if self._leak != 1.0:
            W *= self._leak
        g *= complex(mu * c, mu * s)
        W += g
        amp = self._amp
        np.abs(W, out=amp)
        m = amp.max()
        lim = self._force_limit
        if lim is not None and m > lim:
            self._project(lim)
            m = lim
        if not m < self._max_amp:
            self._diverged(error)
        if phase_out is not None:
            c, s = math.cos(phase_out), math.sin(phase_out)
        return (W * complex(c, -s)).real

    def _project(self, lim):
        amp = self._amp
        over = amp > lim
        self._W[over] *= lim / amp[over]

    def _diverged(self, error):
        bad = np.flatnonzero(~np.isfinite(error))
        if bad.size:
            raise ControllerDiverged(f"error[{bad[0]}] (input non-finite)",
                                     float(error[bad[0]]), math.inf)
        r = int(np.argmax(np.where(np.isfinite(self._amp), self._amp, np.inf)))
        raise ControllerDiverged(f"amplitude of weights[{r}] (hypot(w_r0, w_r1), N)",
                                 float(self._amp[r]), self._max_amp)

    @staticmethod
    def _check_array(name, value, shape, dtype):
        try:
            a = np.asarray(value, dtype=dtype)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name} must be a numeric array of shape {shape}: {exc}") from None
        if a.shape != shape:
            raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
        return a

