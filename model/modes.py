"""Eigen-analysis of the linearised plant and one-line descriptions of the modes."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .build import Plant
from .layout import point_zone as sensor_zone  # noqa: F401 (used here and by checks, scene)
from .linear import LinearPlant

RIGID_HZ = 0.5      # modes below this are rigid-body modes of the free-flying aircraft


@dataclass(frozen=True)
class Modes:
    frequencies_hz: np.ndarray   # (n,) ascending, rigid-body modes included
    shapes: np.ndarray           # (n, n) mass-normalised eigenvectors (columns)
    asymmetry_m: float           # max |M - Mᵀ| / max |M|
    asymmetry_k: float
    symmetrisation_rel_error: float = 0.0  # max |f(general K) / f(symmetrised K) - 1| over the elastic modes
    growth_rate_per_s: float = 0.0  # largest Re λ of the first-order system (M, K, D) as the linear engine steps it


def eigen(lp: LinearPlant) -> Modes:
    """Undamped modes of (K, M).

    The loaded stiffness is unsymmetric (the follower thrust's load stiffness, preloaded joints), so
    the frequencies come from the general eigenproblem K φ = ω² M φ; the mass-normalised shapes used
    for descriptions and the viewer come from the symmetrised pair, and the largest frequency
    relative difference between the two over the elastic modes is reported (it shows the
    symmetrisation is harmless for the elastic shapes; the rigid-body modes need the general problem:
    symmetrised, the follower thrust's stiffness gives them ±0.3 Hz).
    """
    asym_m = float(np.abs(lp.M - lp.M.T).max() / np.abs(lp.M).max())
    asym_k = float(np.abs(lp.K - lp.K.T).max() / np.abs(lp.K).max())
    w2, phi = sla.eigh(0.5 * (lp.K + lp.K.T), 0.5 * (lp.M + lp.M.T))
    f_sym = np.sign(w2) * np.sqrt(np.abs(w2)) / (2 * np.pi)
    if asym_k == 0.0:
        return Modes(f_sym, phi, asym_m, asym_k)
    lam = sla.eigvals(lp.K, lp.M)
    f = np.sort(np.sign(lam.real) * np.sqrt(np.abs(lam)) / (2 * np.pi))   # negative: a divergent (unstable) mode
    elastic = np.abs(f_sym) >= RIGID_HZ
    err = float(np.abs(f[elastic] / f_sym[elastic] - 1).max()) if elastic.any() else 0.0
    return Modes(f, phi, asym_m, asym_k, err, growth_rate(lp))


def growth_rate(lp: LinearPlant) -> float:
    """Largest Re λ [1/s] of the first-order system of ``lp``, split as the linear engine steps it
    (model/state_space.py: the rigid block on the exact rigid motions, the elastic modes' eigenvalues):
    > 0 is a mode that grows. A plain eigenvalue solve of the whole system would show ±0.02 s⁻¹ of
    round-off on the rigid motions' Jordan chain (x'' = g θ)."""
    from .state_space import ModalSystem
    s = ModalSystem(lp.M, lp.K, lp.D, 1e-3, lp.rigid)
    rigid = np.linalg.eigvals(s.A_r).real if s.r else np.zeros(0)
    return float(max(s.lam.real.max(initial=-np.inf), rigid.max(initial=-np.inf)))


def part_slices(plant: Plant) -> dict[str, slice]:
    """ODE2 coordinate ranges of each body (the fuselage frame and modes together)."""
    mbs = plant.mbs
    fus = mbs.GetNodeODE2Index(plant.fuselage.node_rigid)
    parts = {"fuselage": slice(fus, fus + 6 + plant.fuselage.n_modes), "gearbox": _six(mbs, plant.gearbox_node)}
    if plant.hub_node != plant.gearbox_node:
        parts["hub"] = _six(mbs, plant.hub_node)
    parts.update({f"unit {u.name}": _six(mbs, u.node) for u in plant.units})
    parts.update({f"strut {u.name}": _six(mbs, u.strut_node) for u in plant.units if u.strut_node is not None})
    parts.update({f"engine {side}": _six(mbs, e[1]) for side, e in plant.engines.items()})
    return parts


def _six(mbs, node) -> slice:
    start = mbs.GetNodeODE2Index(node)
    return slice(start, start + 6)


def describe(plant: Plant, lp: LinearPlant, modes: Modes, index: int) -> str:
    """'kinetic energy fuselage 80 %, gearbox 15 % - fuselage motion largest in tail, nose (tail_rotor z)':
    the bodies' shares of the mode's kinetic energy (v_part^T M_part v_part), then where the accelerometers move most."""
    f = modes.frequencies_hz[index]
    if abs(f) < RIGID_HZ:
        return "rigid-body mode of the free-flying aircraft"
    v = modes.shapes[:, index]
    energy = {k: float(v[s] @ lp.M[s, s] @ v[s]) for k, s in part_slices(plant).items()}
    total = sum(energy.values()) or 1.0
    top = sorted(energy.items(), key=lambda kv: -kv[1])[:3]
    share = "kinetic energy " + ", ".join(f"{k} {100 * e / total:.0f} %" for k, e in top if e / total > 0.05)
    disp = (lp.C_acc @ v).reshape(-1, 3)
    amp = np.linalg.norm(disp, axis=1)
    k = int(np.argmax(amp))
    axis = "xyz"[int(np.argmax(np.abs(disp[k])))]
    zones = {}
    for name, a in zip(lp.sensor_names, amp):
        zones[sensor_zone(name)] = max(zones.get(sensor_zone(name), 0.0), a)
    zone_txt = ", ".join(z for z, a in sorted(zones.items(), key=lambda za: -za[1])[:2])
    return f"{share} - fuselage motion largest in {zone_txt} ({lp.sensor_names[k]} {axis})"


def zone_participation(lp: LinearPlant, modes: Modes, index: int, zone: str) -> float:
    """Largest displacement in ``zone`` over the largest at any other accelerometer, for mode ``index``."""
    amp = np.linalg.norm((lp.C_acc @ modes.shapes[:, index]).reshape(-1, 3), axis=1)
    inside = [a for n, a in zip(lp.sensor_names, amp) if sensor_zone(n) == zone]
    outside = [a for n, a in zip(lp.sensor_names, amp) if sensor_zone(n) != zone]
    return float(max(inside) / max(max(outside), 1e-300))
