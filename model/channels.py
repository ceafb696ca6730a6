"""The channel grammar: what a controller's error channel (or a logged signal) may name.

- ``"point"`` or ``"point:x|y|z"``: the acceleration of a named fuselage point (the points of
  data/fuselage.toml), along one axis of the aircraft frame (default ``z``, vertical);
- ``"strut_FR"`` .. ``"strut_RL"``: the axial force of a unit's strut, tension positive.

(``"*"``, every accelerometer's vertical channel, is expanded by the controller configuration.)
"""
from __future__ import annotations

from .params_base import ParameterError

from .layout import UNIT_NAMES  # noqa: F401 (the four SARIB units: front/rear, right/left)
AXES = {"x": 0, "y": 1, "z": 2}


def parse_channel(ch: str, sensor_names) -> tuple[str, str, int]:
    """("strut", unit, 2) for "strut_FR".."strut_RL", ("acc", point, axis index) for "point[:x|y|z]"
    (default z); a ParameterError naming the allowed channels otherwise."""
    name, sep, axis = ch.partition(":")
    if name.startswith("strut_") and name[6:] in UNIT_NAMES and not sep:
        return "strut", name[6:], 2
    if name in sensor_names and (axis if sep else "z") in AXES:
        return "acc", name, AXES[axis if sep else "z"]
    raise ParameterError(f"unknown sensor channel {ch!r}: use one of {list(sensor_names)} "
                         "with optional :x/:y/:z, or strut_FR/FL/RR/RL")
