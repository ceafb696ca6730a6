"""The coil's travel: the arm stops installed about the 1 g position, the checks of stroke and clearance,
and the per-run statistics (peak stroke, stop contacts, amplifier saturation).

The travel of a unit is the bob's displacement relative to the MGB bracket along the coil axis (the stop
connector's coordinate, :mod:`unit_parts`). ``[actuator] stroke_m`` and ``[sarib] stop_clearance_m`` are
both measured from the *installed* position, the travel at the 1 g equilibrium (level flight): the stops
sit at installed ± clearance. At another load factor n the static travel moves by ``static_offset_m``
(about 22 mm per g), which uses part of the stroke and of the clearance.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .params_base import ParameterError


@dataclass(frozen=True)
class InstalledTravel:
    installed_m: np.ndarray        # (4,) travel coordinate at the 1 g equilibrium (the stops' centre)
    unloaded_offset_m: np.ndarray  # (4,) travel at n = 0 minus installed: the 1 g static offset, negated
    static_offset_m: np.ndarray    # (4,) travel at the plant's equilibrium minus installed
    clearance_m: float
    stroke_m: float

    def as_dict(self, names) -> dict:
        return {"installed_travel_m": dict(zip(names, self.installed_m.tolist())),
                "static_offset_m": dict(zip(names, self.static_offset_m.tolist())),
                "stroke_used_static": float(np.abs(self.static_offset_m).max() / self.stroke_m),
                "clearance_used_static": float(np.abs(self.static_offset_m).max() / self.clearance_m)}


def travel_facts(info: InstalledTravel | None) -> dict | None:
    """``info`` as plain JSON numbers (a cached linear model keeps it with the plant facts)."""
    if info is None:
        return None
    return {k: (v.tolist() if isinstance(v, np.ndarray) else float(v)) for k, v in dataclasses.asdict(info).items()}


def installed_travel(facts: dict | None) -> InstalledTravel | None:
    """The :class:`InstalledTravel` of :func:`travel_facts`."""
    if facts is None:
        return None
    return InstalledTravel(**{k: (np.asarray(v, dtype=float) if isinstance(v, list) else v) for k, v in facts.items()})


def travel_at(plant, q: np.ndarray) -> np.ndarray:
    """(4,) travel coordinate of each unit at the coordinates ``q`` (Current restored after)."""
    mbs, exu = plant.mbs, plant.exu
    sd, cur = mbs.systemData, exu.ConfigurationType.Current
    saved = np.asarray(sd.GetODE2Coordinates(configuration=cur))
    try:
        sd.SetODE2Coordinates(np.asarray(q, dtype=float).tolist(), configuration=cur)
        return np.array([float(np.ravel(mbs.GetObjectOutput(u.stop, exu.OutputVariableType.Displacement))[0])
                         for u in plant.units])
    finally:
        sd.SetODE2Coordinates(saved.tolist(), configuration=cur)


def install_stops(plant, log=print):
    """``plant`` with its stops at installed ± clearance and ``installed`` set; ParameterError when the stroke
    is smaller than the 1 g static offset, or the plant's equilibrium already closes a stop or leaves the stroke."""
    from .equilibrium import equilibrium_at, settle
    s = plant.scenario
    n = s.flight.load_factor
    eq = plant.equilibrium
    travel_n = travel_at(plant, eq.q0)
    if n == 1.0:
        travel_1 = travel_n
    else:
        travel_1 = travel_at(plant, equilibrium_at(plant, 1.0, log).q0)
        plant = settle(plant, log=log)          # the 1 g solve moved the loads and the state: back to n
    travel_0 = travel_at(plant, np.zeros_like(eq.q0))
    info = InstalledTravel(travel_1, travel_0 - travel_1, travel_n - travel_1, s.sarib.stop_clearance_m,
                           s.actuator.stroke_m)
    check_travel(info, n)
    for u, centre in zip(plant.units, travel_1):
        plant.mbs.SetObjectParameter(u.stop, "limitStopsLower", float(centre - info.clearance_m))
        plant.mbs.SetObjectParameter(u.stop, "limitStopsUpper", float(centre + info.clearance_m))
    return dataclasses.replace(plant, installed=info)


def check_travel(info: InstalledTravel, load_factor: float) -> None:
    offset_1g = float(np.abs(info.unloaded_offset_m).max())
    if info.stroke_m <= offset_1g:
        raise ParameterError(f"actuator.stroke_m = {info.stroke_m:g} m is smaller than the coil's 1 g static offset "
                             f"{offset_1g * 1e3:.1f} mm (installed at 1 g, the coil travels that far from the unloaded "
                             f"aircraft); allowed ({offset_1g:.4g}, 0.5] m")
    static = float(np.abs(info.static_offset_m).max())
    if static >= info.clearance_m:
        raise ParameterError(f"sarib.stop_clearance_m = {info.clearance_m:g} m is already closed at the equilibrium of "
                             f"load factor n = {load_factor:g} (static travel {static * 1e3:.1f} mm from the 1 g installed "
                             f"position): the run would start in contact; allowed ({static:.4g}, 0.2] m, or a smaller n")
    if static >= info.stroke_m:
        raise ParameterError(f"actuator.stroke_m = {info.stroke_m:g} m: at load factor n = {load_factor:g} the coil sits "
                             f"{static * 1e3:.1f} mm from its 1 g installed position, beyond its stroke; allowed "
                             f"({static:.4g}, 0.5] m")


def reset_contacts(plant) -> None:
    """Every stop open (data coordinates zero) before a run: a previous run may have ended in contact."""
    sd, exu = plant.mbs.systemData, plant.exu
    n = sd.DataSize()
    if n:
        for c in (exu.ConfigurationType.Initial, exu.ConfigurationType.Current, exu.ConfigurationType.StartOfStep):
            sd.SetDataCoordinates([0.0] * n, configuration=c)


def contact_count(travel: np.ndarray, clearance: float) -> np.ndarray:
    """(R,) number of stop contacts: entries of |travel| (T, R) [m from installed] into >= clearance."""
    inside = np.abs(travel) < clearance
    return np.sum(inside[:-1] & ~inside[1:], axis=0) + (~inside[0]).astype(int)


def run_statistics(names, travel: np.ndarray | None, info: InstalledTravel | None, amplifier, engine: str,
                   stops: bool) -> dict:
    """The result's ``saturation_fraction``, ``stop_hits``, ``peak_stroke_m`` {FR..RL} and warnings.

    ``travel`` (T, 4): each unit's travel from its installed (1 g) position over the run; ``stops``:
    whether ``engine`` models the arm stops (a warning when the travel passes them otherwise).
    """
    names = list(names)
    sat = amplifier.saturation_fraction() if amplifier is not None else np.zeros(len(names))
    meta = {"saturation_fraction": dict(zip(names, map(float, sat))), "warnings": []}
    if travel is None or info is None or not len(travel):
        return meta
    peak = np.abs(travel).max(axis=0)
    hits = contact_count(travel, info.clearance_m)
    meta["peak_stroke_m"] = dict(zip(names, map(float, peak)))
    meta["stop_hits"] = dict(zip(names, map(int, hits)))
    meta.update(info.as_dict(names))
    over = [k for k, p in zip(names, peak) if p >= info.clearance_m]
    if over and not stops:
        meta["warnings"].append(
            f"stops: the travel of {', '.join(over)} reaches {peak.max() * 1e3:.2f} mm from the installed position, "
            f"beyond the stop clearance {info.clearance_m * 1e3:.1f} mm; the {engine} engine has no stops, so this run "
            "is not what the aircraft does: use --engine exudyn")
    over_stroke = [k for k, p in zip(names, peak) if p > info.stroke_m]
    if over_stroke:
        meta["warnings"].append(f"stroke: the coil of {', '.join(over_stroke)} travels {peak.max() * 1e3:.2f} mm, beyond "
                                f"its stroke of ±{info.stroke_m * 1e3:.1f} mm (actuator.stroke_m)")
    return meta
