"""Several harmonics of the reference on the same error signals, with a joint force limit (numpy only).

One :class:`~davi.control.laws.fxlms.lms.Fxlms` core per harmonic h of the reference,
``x_h = [cos h phi, sin h phi]``, each with its s_hat at h times the frequency, all on the same
error samples (the other harmonics' errors average out over a period, leaving a ripple of order
mu_eff).  The actuator limit is on the sum ``sum_h |Y_hr| <= force_limit``; it is enforced by the
projection in the metric of the steps (:func:`project_amplitude_sum` with weights 1/mu_eff,h), so a
fixed point of the projected update is a KKT point of the constrained averaged problem
(:func:`davi.control.harmonic_optimum.constrained_harmonic_control`).  One harmonic: the core's own
circle projection, which is the same.
"""
from __future__ import annotations

import numpy as np

from davi.control.laws.common.command import check_positive_int, project_amplitude_sum
from davi.control.laws.fxlms.lms import Fxlms

__all__ = ["HarmonicsFxlms"]


class HarmonicsFxlms:
    """One :class:`Fxlms` core per harmonic of the reference, with a joint force limit (module docstring).

    ``harmonics``: e.g. (1,) or (1, 2); the other arguments as :class:`Fxlms` (``force_limit`` on
    ``sum_h |Y_hr|``).  :meth:`step` takes the s_hat of each harmonic, in the order of ``harmonics``.
    """

    def __init__(self, harmonics, n_actuators, n_sensors, mu, leak=1.0, sensor_weights=None, *,
                 normalized=False, reg=1e-20, force_limit=None, max_amplitude=1e15):
        self.harmonics = tuple(check_positive_int("harmonic", h) for h in harmonics)
        if not self.harmonics or len(set(self.harmonics)) != len(self.harmonics):
            raise ValueError(f"harmonics must be distinct integers >= 1, got {harmonics!r}")
        self.cores = [Fxlms(n_actuators, n_sensors, mu, leak, sensor_weights, normalized=normalized, reg=reg,
                            max_amplitude=max_amplitude) for _ in self.harmonics]
        self.force_limit = force_limit
        self.n_actuators, self.n_sensors = self.cores[0].n_actuators, self.cores[0].n_sensors

    @property
    def force_limit(self):
        """Limit [N] on each actuator's sum of harmonic amplitudes, or None."""
        return self._force_limit

    @force_limit.setter
    def force_limit(self, value):
        probe = self.cores[0]
        probe.force_limit = value                    # Fxlms's validation
        self._force_limit = probe.force_limit
        if len(self.cores) > 1:                      # the joint projection replaces the cores' own
            probe.force_limit = None

    @property
    def mu(self) -> float:
        return self.cores[0].mu

    @mu.setter
    def mu(self, value):
        for core in self.cores:
            core.mu = value

    @property
    def amplitudes(self) -> np.ndarray:
        """(H, R) complex command amplitudes per harmonic [N]."""
        return np.array([c.amplitudes for c in self.cores])

    @property
    def weights(self) -> np.ndarray:
        """(H, R, 2) weights [N], a new array."""
        if len(self.cores) == 1:                     # logged at every sample: one copy, no list
            return self.cores[0].weights[None]
        return np.array([c.weights for c in self.cores])

    def effective_mus(self, s_hats) -> np.ndarray:
        return np.array([c.effective_mu(s) for c, s in zip(self.cores, s_hats)])

    def output(self, phase: float) -> np.ndarray:
        """Commands y (R,) [N]: the sum over harmonics at ``phase`` of the first harmonic."""
        y = self.cores[0].output(self.harmonics[0] * phase)
        for h, c in zip(self.harmonics[1:], self.cores[1:]):
            y += c.output(h * phase)
        return y

    def step(self, phase, s_hats, error) -> np.ndarray:
        """Update every core with the error sample at ``phase`` and return the commands at ``phase``."""
        if len(self.cores) == 1:                     # one harmonic: the core's own projection is the joint one
            return self.cores[0].step(self.harmonics[0] * phase, s_hats[0], error)
        y = sum(c.step(h * phase, s, error) for h, c, s in zip(self.harmonics, self.cores, s_hats))
        lim = self._force_limit
        if lim is not None and np.any(sum(c.step_amplitudes for c in self.cores) > lim):   # |Y_hr| from each step
            mus = self.effective_mus(s_hats)
            inv_mu = 1.0 / np.where(mus > 0, mus, 1.0)
            for c, proj in zip(self.cores, project_amplitude_sum(self.amplitudes, lim, inv_mu)):
                c.set_amplitudes(proj)
            y = self.output(phase)
        return y
