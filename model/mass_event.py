"""A mass event on the linearised plant: a zone's non-structural mass changes by Δm at t_e (cargo
released, troops out), as the linear engine steps it (model/engine_linear_run.py).

- The plant after it: M and K of model/perturb.py's :func:`~davi.model.perturb.perturbed_plant` for the
  zone change (its mass and inertia on the nominal Craig-Bampton basis, model/perturb_zones.py, and the
  modal damping of the changed fuselage), and the gravity stiffness of the changed mass on the rigid
  motions R (model/linear.py ``rigid_body_exact``: K R_θ = M R_t [a]ₓ with a = n g d the thrust per unit
  mass; with the new M: K' = K + ΔM R_t [a]ₓ L_θ, L = (Rᵀ M' R)⁻¹ Rᵀ M'): the rigid block stays the exact
  x'' = g θ chain of the new aircraft.
- The loads from t_e on: the weight change Q_w = -ΔM R_t a (n g Δm on the zone), and the trim, the
  hub force and moment ΔF_T that carry it at the new equilibrium: Rᵀ (Q_w + B_hub ΔF_T) = 0 (the rigid
  load of both vanishes: thrust through the new centre of mass), applied as ``trim(τ)`` ΔF_T, τ = t - t_e.
- The trim's course over ``TRIM_S`` = 1 s, as a flight control brings the aircraft back to rest:
  1 - trim(τ) = p(τ/T) with p the quintic of p(0) = 1, p(1) = 0 and ∫₀¹ p(s) sᵏ ds = 0 for k = 0..3, so
  that the rigid state's response to the residual (1 - trim) Rᵀ Q_w vanishes after T along the whole
  chain (velocity, position; the rotation's, and through x'' = g θ its translation's): the event leaves
  vibration, not a drift. p = 1 - 25 s + 150 s² - 350 s³ + 350 s⁴ - 126 s⁵ (down to -0.32: the thrust
  overshoots its new value by a third of the weight change).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

TRIM_S = 1.0                                             # s: the trim reaches the new equilibrium
TRIM_RESIDUAL = (1.0, -25.0, 150.0, -350.0, 350.0, -126.0)   # p(s) = sum c_i s^i (module docstring)


def trim(tau: np.ndarray) -> np.ndarray:
    """trim(τ): 0 before the event, 1 - p(τ / TRIM_S) during the trim, 1 after it."""
    s = np.clip(np.asarray(tau, dtype=float) / TRIM_S, 0.0, 1.0)
    p = np.polynomial.polynomial.polyval(s, TRIM_RESIDUAL)
    return np.where(np.asarray(tau) < 0.0, 0.0, 1.0 - p)


def _skew(r: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def thrust_per_mass(lp) -> np.ndarray:
    """a (3,) [m/s²]: the thrust per unit mass of the linearised plant, read from its rigid block
    (K R = M R S, S's translation rows and rotation columns are [a]ₓ)."""
    r = lp.rigid
    s = np.linalg.solve(r.T @ lp.M @ r, r.T @ lp.K @ r)[:3, 3:]
    return np.array([s[2, 1], s[0, 2], s[1, 0]])


@dataclass(frozen=True)
class ChangedPlant:
    """The plant from an event on (:class:`~davi.model.engine_interface.PlantChange`'s ``plant``): ``lp``
    with B_hub's six hub columns followed by two per event so far (weight, trim), whose values are
    :meth:`loads`."""
    lp: object
    times: tuple            # t_e of each event so far

    def loads(self, t: np.ndarray) -> np.ndarray:
        """(T, 2 e): per event its weight (1 from t_e on) and its trim (:func:`trim`)."""
        t = np.asarray(t, dtype=float)
        cols = []
        for te in self.times:
            cols += [(t >= te - 1e-12).astype(float), trim(t - te)]
        return np.stack(cols, axis=1)


def changed_plant(base, previous, frame, zm: dict, zones: dict):
    """(M', K', D', Q_w, B_hub ΔF_T) of the nominal ``base`` plant with the zone changes ``zones`` {zone:
    Δm [kg]} in all, the weight and trim of what they add to ``previous`` (the plant before the event;
    module docstring); ``frame``: :func:`~davi.model.perturb.fuselage_frame` of the plant, ``zm``: its
    zone matrices."""
    from .perturb import perturbed_plant
    new = perturbed_plant(base, frame, zm, {"zones": {z: [dm, 1.0] for z, dm in zones.items()}, "units": {}})
    r = base.rigid
    if r is None:
        raise ValueError("a mass event needs the linearised plant's rigid motions (LinearPlant.rigid)")
    a = thrust_per_mass(base)
    left = np.linalg.solve(r.T @ new.M @ r, r.T @ new.M)
    k = base.K + (new.M - base.M) @ r[:, :3] @ _skew(a) @ left[3:]
    weight = -(new.M - previous.M) @ r[:, :3] @ a
    hub = base.B_hub[:, :6]
    trim_load = hub @ -np.linalg.solve(r.T @ hub, r.T @ weight)
    return new.M, k, new.D, weight, trim_load


def event_plants(lp, frame, zm: dict, events) -> list:
    """[(t_e, :class:`ChangedPlant`)] after each of ``events`` (model.faults.MassEvent, in time order):
    the changes add up."""
    out, current, columns, times, zones = [], lp, [], [], {}
    for ev in sorted(events, key=lambda e: e.at_s):
        zones[ev.zone] = zones.get(ev.zone, 0.0) + ev.delta_kg
        m, k, d, weight, trim_load = changed_plant(lp, current, frame, zm, zones)
        columns += [weight[:, None], trim_load[:, None]]
        times.append(ev.at_s)
        current = dataclasses.replace(lp, M=m, K=k, D=d, B_hub=np.hstack([lp.B_hub[:, :6], *columns]))
        out.append((ev.at_s, ChangedPlant(current, tuple(times))))
    return out
