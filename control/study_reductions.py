"""The study tables' per-run figures that need no other run, computed as each result is saved.

While the workers compute, the command itself waits: :class:`Reductions` reads each result as it
comes (:meth:`Reductions.add`) and reduces it to its zones' RMS, demodulated harmonic RMS and
windowed levels (the bulk of the tables' work), so that at the end :func:`davi.control.study.tables`
only combines them.
Asked again with the same run and zones, it answers the same arrays' numbers; asked otherwise it
computes them then.
"""
from __future__ import annotations

import json


class Reductions:
    """The results read so far ({label: SimulationResult}, ``results``) and their reductions."""

    def __init__(self, harmonics=(), zone_groups=None):
        self.results: dict = {}
        self.harmonics = tuple(harmonics)        # the load's harmonics (the tables demodulate each)
        self.zone_groups = zone_groups           # control.toml's zones (points by name)
        self._values: dict = {}

    def add(self, label: str, path) -> None:
        """Read run ``label``'s result at ``path`` and reduce it over the zones among its sensors; a
        result that cannot be read or reduced is left for the tables, which report it."""
        from davi.control.metrics import zone_points
        from davi.model.results import SimulationResult
        try:
            res = SimulationResult.load(path)
            if self.zone_groups is not None:
                zones = zone_points(self.zone_groups, res.sensor_names)
                self.zone_rms(label, res, zones)
                for h in self.harmonics:
                    self.harmonic_zone_rms(label, res, zones, h)
                self.window_levels(label, res, zones)
        except Exception:           # noqa: BLE001 - only work done ahead
            return
        self.results[label] = res

    def zone_rms(self, label: str, res, zones: dict) -> dict:
        from davi.control.metrics import zone_rms
        return self._memo((label, "rms", _key(zones)), lambda: zone_rms(res, zones))

    def harmonic_zone_rms(self, label: str, res, zones: dict, harmonic: int) -> dict:
        from davi.control.metrics import harmonic_zone_rms
        return self._memo((label, harmonic, _key(zones)), lambda: harmonic_zone_rms(res, zones, harmonic))

    def window_levels(self, label: str, res, zones: dict):
        """The run's :func:`~davi.control.metrics.window_levels` (its part of the worst window's change)."""
        from davi.control.metrics import window_levels
        return self._memo((label, "windows", _key(zones)), lambda: window_levels(res, zones))

    def worst_window_change_db(self, label: str, res, passive, zones: dict) -> dict:
        """:func:`~davi.control.metrics.worst_window_change_db` of run ``label`` against the passive run."""
        from davi.control.metrics import worst_window_change_db
        levels = (self.window_levels(label, res, zones), self.window_levels("passive", passive, zones))
        return worst_window_change_db(res, passive, zones, levels=levels)

    def _memo(self, key, compute):
        if key not in self._values:
            self._values[key] = compute()
        return self._values[key]


def _key(zones: dict) -> str:
    return json.dumps(zones, sort_keys=True)
