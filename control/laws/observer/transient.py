"""The envelope of the plant's transient response to a change of tonal command (for control.observer).

For the modal form of the linearised plant (:class:`davi.model.state_space.ModalSystem`: elastic
modes z' = λ z + b u, outputs y = Re(c z) + ...), a tonal command u = Re(U e^{jωt}) drives each
mode's positive-frequency envelope z₊ (z = z₊ e^{jωt} + z₋ e^{-jωt})::

    z₊' = (λ - jω) z₊ + ½ b U,      steady state z₊ = ½ b U / (jω - λ)

so the sensor phasor is the quasi-static G(ω) U plus Σ c δ with the deviation δ = z₊ - steady
state. At a step ΔU of the command δ jumps by ½ b ΔU / (λ - jω) and then decays as e^{(λ - jω) t}:
the ringing of the lightly damped modes near bΩ. The negative-frequency part ζ = conj(z₋) obeys
the same equation with the conjugate mode (conj λ, conj b, conj c): each mode enters twice. Left
out: rigid-body modes (a drift, not at the tone) and overdamped joint modes (time constants of
microseconds: quasi-static).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from davi.control.laws.common.secondary_path import channel_rows
from davi.model.linear import LinearPlant


@dataclass(frozen=True)
class TransientModel:
    """Mode data of the error channels: ``lam`` (m,) eigenvalues [1/s], ``b`` (m, R) modal inputs
    of the actuators (z' = λ z + b u), ``c`` (E, m) outputs (y = Re(c z) + ...)."""
    lam: np.ndarray
    b: np.ndarray
    c: np.ndarray


def transient_model(lp: LinearPlant, channels, max_hz: float = 200.0) -> TransientModel:
    """The :class:`TransientModel` of ``channels`` (as the secondary path's) for the actuator inputs,
    elastic modes up to ``max_hz``."""
    from davi.model.state_space import ModalSystem, phi_functions
    modal = ModalSystem(lp.M, lp.K, lp.D, 1e-3)
    rows, kinds = channel_rows(lp, channels)
    acc = np.array([k == "acc" for k in kinds])[:, None]
    strut = ~acc
    cq = np.where(strut, lp.strut_stiffness * rows, 0.0)
    cv = np.where(strut, lp.strut_damping * rows, 0.0)
    ca = np.where(acc, rows, 0.0)
    out = modal.outputs(Cq=cq, Cv=cv, Ca=ca)
    b = modal.inputs(lp.B_act, "zoh").Gz1 / (modal.h * phi_functions(modal.lam * modal.h)[0])[:, None]
    keep = (np.abs(modal.lam.imag) / (2 * np.pi) <= max_hz) & (modal.lam.imag > 0)
    lam, b, c = modal.lam[keep], b[keep], out.Yz[:, keep]
    return TransientModel(np.concatenate([lam, lam.conj()]), np.vstack([b, b.conj()]), np.hstack([c, c.conj()]))

