"""Voice-coil inverse dynamics, the seed's eq. (11): F = K_f I,  U = L_a dI/dt + R I + K_s ẋ_act.

Given the commanded force history and the actuator's relative velocity (bob minus MGB
bracket, along the coil axis), this gives current, voltage and electrical power for every step.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .jit import kernel
from .params import ActuatorParams


@dataclass(frozen=True)
class CoilSignals:
    current: np.ndarray   # (T, R) [A]
    voltage: np.ndarray   # (T, R) [V]
    power: np.ndarray     # (T, R) [W] instantaneous electrical input U I


def coil_signals(p: ActuatorParams, time: np.ndarray, force: np.ndarray, rel_velocity: np.ndarray) -> CoilSignals:
    """time: (T,) [s]; force: (T, R) [N]; rel_velocity: (T, R) [m/s] -> :class:`CoilSignals`.

    dI/dt by second-order finite differences on the (possibly non-uniform) time grid.
    """
    force = np.asarray(force, dtype=float)
    current = force / p.force_constant
    if len(time) > 2:
        di_dt = np.gradient(current, time, axis=0, edge_order=2)
    else:
        di_dt = np.zeros_like(current)
    voltage = p.inductance * di_dt + p.resistance * current + p.back_emf_constant * np.asarray(rel_velocity)
    return CoilSignals(current, voltage, voltage * current)


def coil_summary(p: ActuatorParams, s: CoilSignals) -> dict[str, np.ndarray]:
    """Per-actuator figures as in the seed's Tables 5-6 (each (R,)).

    ``power_w`` is the peak Joule power R I_max² (the seed's Table 5 matches R I_max² with
    R = 1.4 Ω); ``mean_power_w`` the mean electrical input power; ``voltage_v``/``current_a`` peaks.
    """
    return coil_figures(p, np.max(np.abs(s.current), axis=0), np.max(np.abs(s.voltage), axis=0),
                        np.mean(s.power, axis=0))


def coil_figures(p: ActuatorParams, current_peak: np.ndarray, voltage_peak: np.ndarray,
                 mean_power: np.ndarray) -> dict[str, np.ndarray]:
    """:func:`coil_summary` from the peaks of |I| [A], |U| [V] and the mean power [W] per actuator."""
    i_max = np.asarray(current_peak, dtype=float)
    return {"current_a": i_max, "voltage_v": np.asarray(voltage_peak, dtype=float),
            "power_w": p.resistance * i_max ** 2, "mean_power_w": np.asarray(mean_power, dtype=float)}


SATURATION_TOLERANCE = 0.01   # a step saturates when the limits cut the loop's current by > 1 %


class CurrentAmplifier:
    """Current-mode amplifier of the four coils, stepped with the engines' step size h.

    The current loop is first order: without limits, over one step I_k = I_{k-1} + a (I*_k - I_{k-1}) with
    a = 1 - exp(-2π f_c h) and I* = F*/K_f (exact for a command held over the step). The voltage that change
    needs over the step, U = R (I_{k-1} + I_k)/2 + L (I_k - I_{k-1})/h + K_s v, is limited to the supply
    ±V_s: where it would exceed it, I_k is what ±V_s gives, I_k = (h (±V_s - K_s v) + (L - R h/2) I_{k-1})
    / (L + R h/2). Then |I_k| ≤ current_limit_a. The force is K_f I_k. ``v`` is the coil's relative
    velocity (bob minus MGB bracket) read with the controller's channels.

    A step saturates (``saturated`` counts them per coil) when the limits leave the current more than 1 %
    short of what the unlimited loop delivers from the same state: the loop's own lag is no saturation
    (the controller's secondary path includes it, :meth:`lag`).
    """

    def __init__(self, p: ActuatorParams, step_size: float, n: int = 4):
        self.p, self.h = p, step_size
        self.a = 1.0 - np.exp(-2.0 * np.pi * p.current_loop_bandwidth_hz * step_size)
        self.current = np.zeros(n)
        self._no_velocity = np.zeros(n)
        self.voltage = np.zeros(n)            # the coil voltage over the last step [V]
        self.steps = 0
        self.saturated = np.zeros(n, dtype=int)
        self._ahead = (np.zeros((0, 0)), np.zeros(0))     # the tables of :meth:`unlimited`

    def lag(self, freq_hz) -> np.ndarray:
        """Delivered over commanded force of the unlimited loop at ``freq_hz`` (its z-transform at e^{jωh})."""
        z1 = np.exp(-2j * np.pi * np.asarray(freq_hz, dtype=float) * self.h)
        return self.a / (1.0 - (1.0 - self.a) * z1)

    def step(self, command: np.ndarray, velocity: np.ndarray | None) -> np.ndarray:
        """(n,) delivered forces [N] for the step from the commanded forces (n,) and coil velocities (n,) [m/s]
        (:func:`amplifier_step`: the array form of the class docstring, coil by coil)."""
        p, n = self.p, len(self.current)
        current, voltage, force = np.empty(n), np.empty(n), np.empty(n)
        limits = (p.supply_voltage_v, p.current_limit_a) if p.amplifier_limits else (math.inf, math.inf)
        amplifier_step(np.ascontiguousarray(command, dtype=float),
                       self._no_velocity if velocity is None else np.ascontiguousarray(velocity, dtype=float),
                       self.current, self.a, p.force_constant, p.resistance, p.inductance, p.back_emf_constant,
                       self.h, *limits, current, voltage, force, self.saturated)
        self.current, self.voltage = current, voltage
        self.steps += 1
        return force

    def unlimited(self, commands: np.ndarray) -> np.ndarray:
        """(P, n) currents [A] of the next P steps under the commanded forces (P, n) if no limit acts,
        the state unchanged (:meth:`commit` takes them): the recursion of :meth:`step` summed in closed form."""
        commands = np.ascontiguousarray(commands, dtype=float)
        currents = np.empty_like(commands)
        unlimited_currents(*self.block_tables(len(commands)), commands, self.p.force_constant,
                           np.ascontiguousarray(self.current, dtype=float), currents)
        return currents

    def block_tables(self, P: int) -> tuple[np.ndarray, np.ndarray]:
        """(gain (>= P, >= P), decay (>= P,)) of :func:`unlimited_currents` for blocks of up to P steps."""
        if P > len(self._ahead[0]):           # I_j = (1 - a)^j I_0 + sum_l a (1 - a)^(j - l) I*_l, j, l = 1 .. P
            d = np.arange(2 * P)
            lag = d[:, None] - d[None, :]
            self._ahead = (np.where(lag >= 0, self.a * (1.0 - self.a) ** np.maximum(lag, 0), 0.0), (1.0 - self.a) ** (d + 1))
        return self._ahead

    def commit(self, currents: np.ndarray, velocity: np.ndarray) -> np.ndarray | None:
        """Take the P steps of :meth:`unlimited`'s ``currents`` with the coils' velocities (P, n) read before
        each: their coil voltages (P, n) [V], or None, the state unchanged, when a limit would act in one
        of them (step them one by one then)."""
        p = self.p
        voltage = np.empty_like(currents)
        limits = (p.supply_voltage_v, p.current_limit_a) if p.amplifier_limits else (math.inf, math.inf)
        if not coil_voltages(currents, np.ascontiguousarray(self.current, dtype=float), velocity, p.resistance,
                             p.inductance, self.h, p.back_emf_constant, *limits, voltage):
            return None
        self.current, self.voltage = currents[-1].copy(), voltage[-1].copy()
        self.steps += len(currents)
        return voltage

    def advance(self, current: np.ndarray, voltage: np.ndarray, steps: int) -> None:
        """``steps`` steps taken elsewhere without a limit acting (a compiled loop's, as :meth:`commit`
        takes them): the ``current`` and ``voltage`` (n,) after the last."""
        self.current, self.voltage = np.array(current, dtype=float), np.array(voltage, dtype=float)
        self.steps += steps

    def saturation_fraction(self) -> np.ndarray:
        """(n,) fraction of the controller's steps in which each coil saturated."""
        return self.saturated / max(self.steps, 1)


@kernel("void(f8[:, ::1], f8[::1], f8[:, ::1], f8, f8[::1], f8[:, ::1])")
def unlimited_currents(gain, decay, commands, kf, current0, currents):
    """Into ``currents`` (P, n) the unlimited loop's currents under the commanded forces (P, n) from
    ``current0`` (:meth:`CurrentAmplifier.unlimited`, with its :meth:`~CurrentAmplifier.block_tables`)."""
    for j in range(commands.shape[0]):
        for r in range(commands.shape[1]):
            acc = 0.0
            for i in range(j + 1):
                acc += gain[j, i] * (commands[i, r] / kf)
            currents[j, r] = acc + decay[j] * current0[r]


@kernel("b1(f8[:, ::1], f8[::1], f8[:, :], f8, f8, f8, f8, f8, f8, f8[:, ::1])")
def coil_voltages(currents, current0, velocity, resistance, inductance, h, back_emf, v_supply, i_limit, voltage):
    """Into ``voltage`` (P, n) the coils' voltages over P steps, U = R (I_j-1 + I_j) / 2 + L (I_j - I_j-1)
    / h + K_s v_j, from ``current0`` before them; False when |U| > ``v_supply`` or |I| > ``i_limit``."""
    ok = True
    for j in range(currents.shape[0]):
        for r in range(currents.shape[1]):
            i0 = current0[r] if j == 0 else currents[j - 1, r]
            i1 = currents[j, r]
            u = 0.5 * resistance * (i0 + i1) + inductance * (i1 - i0) / h + back_emf * velocity[j, r]
            voltage[j, r] = u
            ok = ok and abs(u) <= v_supply and abs(i1) <= i_limit
    return ok


@kernel("void(f8[::1], f8[::1], f8[::1], f8, f8, f8, f8, f8, f8, f8, f8, f8[::1], f8[::1], f8[::1], i8[::1])")
def amplifier_step(command, velocity, current0, a, kf, resistance, inductance, back_emf, h, v_supply, i_limit,
                   current, voltage, force, saturated):
    """One step of :class:`CurrentAmplifier` (its docstring) coil by coil: into ``current``,
    ``voltage``, ``force`` the step's end current, its voltage and the delivered force, +1 in
    ``saturated`` for each coil whose limits cut the loop's current by more than SATURATION_TOLERANCE."""
    r_half = 0.5 * resistance
    for r in range(command.shape[0]):
        i0, b = current0[r], back_emf * velocity[r]
        ideal = i1 = i0 + a * (command[r] / kf - i0)
        u = r_half * (i0 + i1) + inductance * (i1 - i0) / h + b
        if abs(u) > v_supply or abs(i1) > i_limit:        # a limit acts: the current the supply allows
            if abs(u) > v_supply:
                keep, gain = inductance - r_half * h, inductance + r_half * h
                i1 = (h * (math.copysign(v_supply, u) - b) + keep * i0) / gain
            i1 = min(max(i1, -i_limit), i_limit)
            u = r_half * (i0 + i1) + inductance * (i1 - i0) / h + b        # over the step
            if abs(i1 - ideal) > SATURATION_TOLERANCE * abs(ideal):
                saturated[r] += 1
        current[r], voltage[r], force[r] = i1, u, kf * i1
