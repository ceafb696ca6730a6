"""The aircraft's layout, defined once: the SARIB units, the pads, the named points and their zones.

Aircraft frame: x aft (nose tip at x = 0), y right, z up, cabin floor underside at z = 0 [m].

- ``UNIT_NAMES``: the four SARIB units, FR FL RR RL (front/rear, right/left); unit ``u`` stands on
  pad ``fitting_<u>``.
- ``PADS``: the six RBE2 pads on the roof (four fittings, two engine mounts), name -> (x, y, side).
- ``point_targets()``: the named accelerometer points of data/sensors.toml (seats, feet, deck,
  frame 6, nose, tail rotor), name -> (target position, mesh zones the node must belong to).
- ``point_zone(name)``: the zone a named point (or pad) belongs to: cockpit, cabin, nose, tail,
  fitting, engine (mode descriptions, the viewer's colours). The study's report zones are the
  lists of data/control.toml ``[zones]`` (user-editable; the shipped ones are this table's
  cockpit and cabin points).
- ``ZONES``: the structural zones of the FE mesh (one material each, model/fuselage.py).
"""
from __future__ import annotations

import numpy as np

UNIT_NAMES = ("FR", "FL", "RR", "RL")
ENGINE_PADS = {"R": "engine_mount_R", "L": "engine_mount_L"}

NOSE_END = 2.0                      # x where the cockpit joins the cabin [m]
CABIN_X = (2.0, 7.2)                # cabin stations [m]
CABIN_HALF_WIDTH = 1.3              # [m]
ROOF_Z = 2.0                        # roof outer surface [m]
DECK_X = (3.0, 6.5)                 # upper deck (thick roof carrying the gearbox) [m]
X_GEARBOX = 4.4                     # gearbox axis and frame 6 station [m]
BOOM_X = (7.2, 13.0)                # tail boom [m]
BOOM_ZONE_X = 6.8                   # the boom zone includes the aft cabin (rear wall, boom junction) [m]
BOOM_RADIUS = 0.4                   # [m]
BOOM_AXIS_Z = 1.4                   # [m]
TAIL_X = 12.4                       # start of the tail zone (fin, tail rotor station) [m]
FIN = ((12.6, 13.2), 0.06, (1.0, 2.6))  # fin x range, half thickness, z range [m]
PAD_HEIGHT = 0.06                   # pads stand on the roof, top face at z = 2.06 [m]
PAD_RADIUS = 0.60                   # fitting pads at 0.60 m from the gearbox axis [m]
_S = PAD_RADIUS / np.sqrt(2.0)
PADS = {  # name -> (x, y, side length); the top face carries the name
    "fitting_FR": (X_GEARBOX - _S, +_S, 0.16), "fitting_FL": (X_GEARBOX - _S, -_S, 0.16),
    "fitting_RR": (X_GEARBOX + _S, +_S, 0.16), "fitting_RL": (X_GEARBOX + _S, -_S, 0.16),
    "engine_mount_R": (6.3, +0.55, 0.20), "engine_mount_L": (6.3, -0.55, 0.20),
}
ZONES = ("cockpit", "cockpit_joint", "cabin", "deck", "frame6", "boom", "tail", "pads")

# named point -> the zone it reports to (the pads: fitting, engine)
_POINT_ZONES = {"pilot_seat": "cockpit", "copilot_seat": "cockpit", "pilot_feet": "cockpit", "copilot_feet": "cockpit",
                "frame6_right": "cabin", "frame6_left": "cabin", "nose_right": "nose", "nose_left": "nose",
                "tail_rotor": "tail", **{f"deck_{i}": "cabin" for i in range(1, 9)},
                **{f"fitting_{u}": "fitting" for u in UNIT_NAMES}, **{pad: "engine" for pad in ENGINE_PADS.values()}}


def point_zone(name: str) -> str:
    """Zone of a named fuselage point or pad: cockpit, cabin, nose, tail, fitting, engine (else "other")."""
    return _POINT_ZONES.get(name, "other")


def point_targets(path=None) -> dict[str, tuple[tuple[float, float, float], tuple[str, ...]]]:
    """Sensor name -> (target position [m], zones the node must belong to) from ``[points]`` of
    data/sensors.toml (or ``path``); the pads are separate. Read when the reduced fuselage is
    loaded, so the file is not part of any mesh or reduction cache key."""
    from .params_base import ParameterError, read_toml
    from .paths import data_dir
    path = data_dir() / "sensors.toml" if path is None else path
    table = read_toml(path).get("points")
    if not isinstance(table, dict) or not table:
        raise ParameterError(f"{path}: table [points] is missing or empty")
    out = {}
    for name, entry in table.items():
        pos = entry.get("position") if isinstance(entry, dict) else None
        zones = entry.get("zones") if isinstance(entry, dict) else None
        if (not isinstance(pos, list) or len(pos) != 3 or not all(isinstance(v, (int, float)) for v in pos)
                or not all(abs(v) <= 100.0 for v in pos)):
            raise ParameterError(f"{path}: points.{name}.position must be [x, y, z] in m, each within [-100, 100]")
        if not isinstance(zones, list) or not zones or set(zones) - set(ZONES) or set(entry) - {"position", "zones"}:
            raise ParameterError(f"{path}: points.{name} needs zones = a non-empty list of {', '.join(ZONES)} "
                                 "(keys: position, zones)")
        if name in PADS:
            raise ParameterError(f"{path}: points.{name}: the pads' names are taken (their top-face centres)")
        out[name] = (tuple(float(v) for v in pos), tuple(zones))
    return out
