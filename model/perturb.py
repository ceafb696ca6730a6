"""Perturbed aircraft for robustness studies: the ranges (data/robustness.toml), the draws, and the
linearised plant of a draw without a new Exudyn build, equilibrium or reduction.

- Fuselage zones (payload and fuel as non-structural mass, zone stiffness): on the nominal
  Craig-Bampton basis (model/perturb_zones.py). In the FFRF coordinates q_f = [frame position,
  frame rotation, modal] about the equilibrium, a node moves by δp = A T̄ S δq_f with T̄ the body
  frame's basis, S = diag(Aᵀ, Aᵀ G, I) (A: the frame's rotation, G: its Rxyz rate map), so
  ΔM_q = Sᵀ ΔM̄ S and ΔK_q = Sᵀ ΔK̄ S (the consistent mass is isotropic per node). The modal
  damping (seed eqs. 4-6) is recomputed from the perturbed reduced matrices.
- SARIB units, one draw per unit: a bob mass change δm at the bob point adds δm J_bᵀ J_b to M
  (J_b: the bob's displacement rows); a spring scaled by (1 + r) adds r ΔK_s, r ΔD_s, where ΔK_s,
  ΔD_s are the spring's own contribution to the linearised K and D at the equilibrium: the
  linearisation with that spring's stiffness and damping doubled, minus the nominal one, K and D
  being linear in them at a fixed state. The doubled spring keeps its static force (its offset
  moves so that K (u - offset) is unchanged at the equilibrium): the preload is set by statics, so
  a stiffer spring carries the same load, and its geometric stiffness stays. Leaf spring, strut
  and fitting of each unit.
- Left out (second order): the shift of the static equilibrium with the changed masses and
  springs, and the change of gravity's and the thrust's stiffness with the mass.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .layout import UNIT_NAMES, ZONES
from .params_base import ParameterError, read_toml

SPRINGS = ("leaf", "strut", "fitting")
RANGE_KEYS = {"payload": ("zone", "delta_kg"), "fuel": ("zone", "delta_kg"), "zone_stiffness": ("zones", "relative"),
              "sarib": ("bob_mass", "leaf_stiffness"), "joints": ("strut_stiffness", "fitting_stiffness")}


@dataclass(frozen=True)
class Ranges:
    masses: tuple            # ((name, zone, (lo, hi) kg), ...): payload, fuel
    stiff_zones: tuple       # zones whose modulus scatters
    zone_relative: tuple     # (lo, hi)
    unit_relative: dict      # "bob_mass" | "leaf" | "strut" | "fitting" -> (lo, hi)


def _range(path, key: str, value, lo_allowed: float | None) -> tuple[float, float]:
    ok = isinstance(value, list) and len(value) == 2 and all(isinstance(v, (int, float)) for v in value)
    if not ok or value[0] > value[1]:
        raise ParameterError(f"{path}: {key} must be [low, high] with low <= high, got {value!r}")
    if lo_allowed is not None and value[0] <= lo_allowed:
        raise ParameterError(f"{path}: {key} = {list(value)} makes a mass or a stiffness <= 0: "
                             f"allowed low > {lo_allowed:g}")
    return float(value[0]), float(value[1])


def load_ranges(path: str | Path | None, fuselage) -> Ranges:
    """The ranges of ``path`` (default data/robustness.toml), checked against the nominal ``fuselage``
    parameters: no draw may make a mass or a stiffness <= 0 (errors name the file, key and range)."""
    from .paths import data_dir
    path = Path(path) if path is not None else data_dir() / "robustness.toml"
    t = read_toml(path)
    for table in sorted(set(t) - set(RANGE_KEYS)):
        raise ParameterError(f"{path}: unknown table [{table}] (allowed: {', '.join(RANGE_KEYS)})")
    for table, keys in RANGE_KEYS.items():
        entry = t.get(table)
        if not isinstance(entry, dict):
            raise ParameterError(f"{path}: table [{table}] is missing (keys {', '.join(keys)})")
        extra = sorted(set(entry) - set(keys)) + [f"(missing) {k}" for k in keys if k not in entry]
        if extra:
            raise ParameterError(f"{path}: [{table}] {extra[0]}: allowed keys {', '.join(keys)}")
    masses, low = [], {}
    for name in ("payload", "fuel"):
        zone = t[name]["zone"]
        if zone not in ZONES:
            raise ParameterError(f"{path}: {name}.zone = {zone!r}: one of {', '.join(ZONES)}")
        r = _range(path, f"{name}.delta_kg", t[name]["delta_kg"], None)
        masses.append((name, zone, r))
        low[zone] = low.get(zone, 0.0) + r[0]
    for zone, dm in low.items():
        nsm = fuselage.zone(zone).mass_nonstructural
        if nsm + dm < 0.0:
            raise ParameterError(f"{path}: payload.delta_kg + fuel.delta_kg reach {dm:g} kg in zone {zone}, whose "
                                 f"mass_nonstructural is {nsm:g} kg: a non-structural mass would be < 0 "
                                 f"(allowed: lows summing to >= -{nsm:g} kg)")
    zones = t["zone_stiffness"]["zones"]
    if not isinstance(zones, list) or set(zones) - set(ZONES):
        raise ParameterError(f"{path}: zone_stiffness.zones = {zones!r}: a list of {', '.join(ZONES)}")
    unit = {"bob_mass": _range(path, "sarib.bob_mass", t["sarib"]["bob_mass"], -1.0),
            "leaf": _range(path, "sarib.leaf_stiffness", t["sarib"]["leaf_stiffness"], -1.0),
            "strut": _range(path, "joints.strut_stiffness", t["joints"]["strut_stiffness"], -1.0),
            "fitting": _range(path, "joints.fitting_stiffness", t["joints"]["fitting_stiffness"], -1.0)}
    return Ranges(tuple(masses), tuple(zones), _range(path, "zone_stiffness.relative", t["zone_stiffness"]["relative"],
                                                       -1.0), unit)


def draw(ranges: Ranges, seed: int, sample: int) -> dict:
    """Sample ``sample`` of the draws of ``seed`` (the same whatever the worker or the order):
    {"zones": {zone: [Δm kg, stiffness factor]}, "units": {FR: {bob_mass, leaf, strut, fitting: factor}}}."""
    rng = np.random.default_rng([seed, sample])
    zones = {}
    for _, zone, (lo, hi) in ranges.masses:
        dm, f = zones.get(zone, (0.0, 1.0))
        zones[zone] = (dm + float(rng.uniform(lo, hi)), f)
    for zone in ranges.stiff_zones:
        dm, _ = zones.get(zone, (0.0, 1.0))
        zones[zone] = (dm, 1.0 + float(rng.uniform(*ranges.zone_relative)))
    units = {u: {k: 1.0 + float(rng.uniform(*r)) for k, r in ranges.unit_relative.items()} for u in UNIT_NAMES}
    return {"zones": {z: list(v) for z, v in zones.items()}, "units": units}


def nominal_draw() -> dict:
    """The draw of the unperturbed aircraft."""
    return {"zones": {}, "units": {u: {k: 1.0 for k in ("bob_mass", *SPRINGS)} for u in UNIT_NAMES}}


@dataclass(frozen=True)
class Sensitivities:
    """What a draw changes in the linearised plant (see the module docstring)."""
    fus_index: np.ndarray     # (6 + m,) indices in q of the fuselage frame and modal coordinates
    S: np.ndarray             # (6 + m, 6 + m) body-frame map of the FFRF coordinates at the equilibrium
    damping_ratio: float
    bob: dict                 # unit -> (n, n) J_bᵀ J_b [per kg]
    springs: dict             # (unit, spring) -> (ΔK_s, ΔD_s)
    bob_mass: float


def sensitivities(plant) -> Sensitivities:
    """The sensitivities of ``plant`` about its equilibrium (set first: after a run the plant's state is
    that run's last one)."""
    from .linear import rigid_point_rows
    from .static_solve import linearized_system
    mbs, exu = plant.mbs, plant.exu
    frame = fuselage_frame(plant)
    cur = exu.ConfigurationType.Current
    bob = {}
    for u in plant.units:
        j = rigid_point_rows(mbs, exu, u.node, u.geometry.bob)
        bob[u.name] = j.T @ j
    _, k0, d0 = linearized_system(mbs, exu)
    springs = {}
    out = exu.OutputVariableType
    for u in plant.units:
        for name in SPRINGS:
            saved = []
            for obj, mask in u.springs(name):      # a strut body: both rod ends' translations
                k6 = np.asarray(mbs.GetObjectParameter(obj, "stiffness"))
                d6 = np.asarray(mbs.GetObjectParameter(obj, "damping"))
                off = np.asarray(mbs.GetObjectParameter(obj, "offset"))
                saved.append((obj, k6, d6, off))
                force = np.r_[mbs.GetObjectOutput(obj, out.ForceLocal, configuration=cur),
                              mbs.GetObjectOutput(obj, out.TorqueLocal, configuration=cur)]
                strain = np.r_[mbs.GetObjectOutput(obj, out.DisplacementLocal, configuration=cur),
                               mbs.GetObjectOutput(obj, out.Rotation, configuration=cur)]
                k2, d2 = k6 + mask * k6, d6 + mask * d6
                mbs.SetObjectParameter(obj, "stiffness", k2)
                mbs.SetObjectParameter(obj, "damping", d2)
                mbs.SetObjectParameter(obj, "offset", strain - np.linalg.pinv(k2) @ force)   # same static force
            try:
                _, k1, d1 = linearized_system(mbs, exu)
            finally:
                for obj, k6, d6, off in saved:
                    mbs.SetObjectParameter(obj, "stiffness", k6)
                    mbs.SetObjectParameter(obj, "damping", d6)
                    mbs.SetObjectParameter(obj, "offset", off)
            springs[(u.name, name)] = (k1 - k0, d1 - d0)
    return dataclasses.replace(frame, bob=bob, springs=springs)


def fuselage_frame(plant) -> Sensitivities:
    """The fuselage's part of :func:`sensitivities` (what a zone change needs: ``fus_index``, ``S``,
    ``damping_ratio``; no unit's), about the plant's equilibrium (set here)."""
    from .equilibrium import at_rest
    from .linear import rotation_rate_map
    mbs, exu = plant.mbs, plant.exu
    if plant.equilibrium is not None:
        at_rest(mbs, exu, plant.equilibrium.q0)
    cur = exu.ConfigurationType.Current
    frame = mbs.GetNodeODE2Index(plant.fuselage.node_rigid)
    modal = mbs.GetNodeODE2Index(plant.fuselage.node_modal)
    m = plant.fuselage.n_modes
    idx = np.r_[frame:frame + 6, modal:modal + m]
    a = np.asarray(mbs.GetNodeOutput(plant.fuselage.node_rigid, exu.OutputVariableType.RotationMatrix,
                                     configuration=cur)).reshape(3, 3)
    g = rotation_rate_map(mbs, exu, plant.fuselage.node_rigid)
    s = np.eye(6 + m)
    s[:3, :3], s[3:6, 3:6] = a.T, a.T @ g
    return Sensitivities(idx, s, plant.scenario.fuselage.damping_ratio, {}, {}, plant.scenario.sarib.bob_mass)


def perturbed_plant(lp, sens: Sensitivities, zm: dict, sample: dict):
    """The linearised plant ``lp`` of the nominal aircraft changed by the draw ``sample``."""
    from .fuselage_body import modal_damping
    from .perturb_zones import projected
    M, K, D = lp.M.copy(), lp.K.copy(), lp.D.copy()
    changes = {z: tuple(v) for z, v in sample["zones"].items()}
    if changes:
        m_bar, k_bar = projected(zm, changes)
        ix = np.ix_(sens.fus_index, sens.fus_index)
        S = sens.S
        M[ix] += S.T @ (m_bar - zm["M0"]) @ S
        K[ix] += S.T @ (k_bar - zm["K0"]) @ S
        modal = sens.fus_index[6:]
        D[np.ix_(modal, modal)] += (modal_damping(m_bar, k_bar, sens.damping_ratio)
                                    - modal_damping(zm["M0"], zm["K0"], sens.damping_ratio))
    for unit, f in sample["units"].items():
        M += (f["bob_mass"] - 1.0) * sens.bob_mass * sens.bob[unit]
        for name in SPRINGS:
            dk, dd = sens.springs[(unit, name)]
            K += (f[name] - 1.0) * dk
            D += (f[name] - 1.0) * dd
    return dataclasses.replace(lp, M=M, K=K, D=D)
