"""The hub-load estimator's time-domain model of the plant and its optional band-pass (numpy only).

:class:`UnitResponseModel` is the linearised plant in modal form as the controller carries it
(control.laws.estimator.controller builds it); :class:`BandPass` filters the error and the model's channels
alike. Both are used by :class:`~davi.control.laws.estimator.load_estimator.LoadEstimator` (its docstring has the
equations).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["BandPass", "UnitResponseModel"]


@dataclass(frozen=True)
class UnitResponseModel:
    """The controller's time-domain model: z' = ez z + hub0 u_k + hub1 u_k+1 (hub load, first-order
    hold) + act f (actuator force held over the step, or interpolated with ``act0``); error channels y = Re(yz z) + yr x_r + yu_hub
    u + yu_act f. ``rigid``: (phi_r, hub_r0, hub_r1, act_r, yr) of the rigid-body block, or None when
    the channels do not see it. ``amplifier_gain``: a of the current loop f_k = f_k-1 + a (f*_k - f_k-1)
    per step (1: no lag)."""
    ez: np.ndarray          # (m,) complex, e^{λ h}
    hub0: np.ndarray        # (m, n) complex
    hub1: np.ndarray        # (m, n) complex
    act: np.ndarray         # (m, R) complex
    yz: np.ndarray          # (E, m) complex
    yu_hub: np.ndarray      # (E, n)
    yu_act: np.ndarray      # (E, R)
    step_size: float        # h [s] of the discretisation (the integration step)
    amplifier_gain: float = 1.0
    rigid: tuple | None = None
    residual: tuple | None = None   # (ez, hub0, hub1, act, yz, act0) of the modes left out, taken quasi-static
    act0: np.ndarray | None = None  # (m, R) complex: a force interpolated over the step (first-order hold,
    #                                 z' = ... + act0 f_k + act f_k+1; None: held at its end value)

    def residual_gains(self, frequency_hz: float, harmonic: int) -> tuple[np.ndarray, np.ndarray]:
        """(G_hub (E, n), G_act (E, R)) complex: the left-out modes' periodic steady state at h x bΩ, so
        that a unit load cos(h phi) adds Re(G e^{j h phi}) and sin(h phi) Im(G e^{j h phi}) to the channels,
        a force Re(U e^{j h phi}) held over each step Re(G_act U e^{j h phi}) (zero without a residual)."""
        E, n, R = self.yz.shape[0], self.hub0.shape[1], self.act.shape[1]
        if self.residual is None:
            return np.zeros((E, n), dtype=complex), np.zeros((E, R), dtype=complex)
        ez, hub0, hub1, act, yz, act0 = self.residual
        th = 2.0 * math.pi * harmonic * frequency_hz * self.step_size
        out = []
        for s in (1.0, -1.0):
            up = (hub0 + hub1 * np.exp(1j * s * th)) / (np.exp(1j * s * th) - ez)[:, None]
            ua = (act + act0 * np.exp(-1j * s * th)) / (1.0 - ez * np.exp(-1j * s * th))[:, None]
            out.append((yz @ up, yz @ ua))
        return 0.5 * (out[0][0] + out[1][0].conj()), 0.5 * (out[0][1] + out[1][1].conj())

    def steady_state(self, phase: float, frequency_hz: float, harmonics) -> tuple[np.ndarray, np.ndarray | None]:
        """(Z, X_r) of the unit-load columns (m, 2 n H) in the periodic steady state at bΩ =
        ``frequency_hz`` with the reference at ``phase`` now (columns cos, sin per harmonic, component)."""
        cols, rcols = [], []
        for h in harmonics:
            th = 2.0 * math.pi * h * frequency_hz * self.step_size
            psi = h * phase
            up = (self.hub0 + self.hub1 * np.exp(1j * th)) / (np.exp(1j * th) - self.ez)[:, None]
            dn = (self.hub0 + self.hub1 * np.exp(-1j * th)) / (np.exp(-1j * th) - self.ez)[:, None]
            for a in (1.0, -1j):                    # cos = Re(e^{jψ}), sin = Re(-j e^{jψ})
                cols.append(0.5 * (a * np.exp(1j * psi) * up + np.conj(a) * np.exp(-1j * psi) * dn))
            if self.rigid is not None:
                phi_r, r0, r1 = self.rigid[:3]
                eye = np.eye(len(phi_r))
                up_r = np.linalg.solve(np.exp(1j * th) * eye - phi_r, r0 + r1 * np.exp(1j * th))
                for a in (1.0, -1j):
                    rcols.append((a * np.exp(1j * psi) * up_r).real)
        Z = np.hstack(cols) if cols else np.zeros((len(self.ez), 0))
        return Z, (np.hstack(rcols) if self.rigid is not None else None)


class BandPass:
    """Cascaded second-order resonators at h x bΩ (each harmonic h), applied alike to the error and to
    every model channel: a linear filter commutes with the regression (filtered e = filtered H theta
    for a constant theta), and keeps out of the estimate what is not tonal -- e.g. the gearbox modes
    (7.5 and 10.5 Hz) ringing after the load's fade-in, which the model, started in the steady state,
    does not have. Per section y_k = g (x_k - x_k-2) - a1 y_k-1 - a2 y_k-2 with r = e^{-π B T},
    a1 = -2 r cos(2π h f T), a2 = r², g = (1 - r²) / 2 (unit gain at the centre)."""

    def __init__(self, harmonics, bandwidth_hz: float, sample_period: float, shape, sections: int = 2):
        if not (math.isfinite(bandwidth_hz) and bandwidth_hz > 0):
            raise ValueError(f"bandwidth_hz must be finite and > 0, got {bandwidth_hz!r}")
        self.harmonics, self.T, self.sections = tuple(harmonics), float(sample_period), int(sections)
        self.r = math.exp(-math.pi * bandwidth_hz * self.T)
        self.g = 0.5 * (1.0 - self.r * self.r)
        self._state = np.zeros((len(self.harmonics), self.sections, 4) + tuple(shape))  # x1, x2, y1, y2
        self._freq, self._a1 = None, None

    def __call__(self, x: np.ndarray, frequency_hz: float) -> np.ndarray:
        if frequency_hz != self._freq:
            self._freq = frequency_hz
            self._a1 = [-2.0 * self.r * math.cos(2.0 * math.pi * h * frequency_hz * self.T) for h in self.harmonics]
        a2, g, total = self.r * self.r, self.g, 0.0
        for i, a1 in enumerate(self._a1):
            u = x
            for st in self._state[i]:
                y = g * (u - st[1]) - a1 * st[2] - a2 * st[3]
                st[1] = st[0]
                st[0] = u
                st[3] = st[2]
                st[2] = y
                u = y
            total = total + u
        return total
