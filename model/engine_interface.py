"""What an engine is to :func:`davi.model.simulate.simulate` (the registry: model/engines.py)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, Sequence


@dataclass(frozen=True)
class PlantChange:
    """From ``at_s`` [s] on, the plant is ``plant`` (e.g. a mass event: its M and K change), with the
    state continuous in physical coordinates."""
    at_s: float
    plant: Any


class Engine(Protocol):
    """What :func:`davi.model.simulate.simulate` asks of an engine."""

    def run(self, plant, logic, duration: float, label: str, plant_changes: Sequence[PlantChange] = ()) -> dict:
        """Step ``plant`` (of the engine's ``plant_kind``) for ``duration`` [s] with the step logic
        ``logic`` (model/step_logic.py: the hub load, the controller, the logs), switching to each of
        ``plant_changes`` at its time (an engine without the capability gets none). Returns the result's
        arrays on one time grid: ``time``, ``sensor_names``, ``sensor_acc`` (T, S, 3), ``strut_force``,
        ``actuator_velocity``, ``travel`` (T, 4), ``q``, ``qdd_second_moment``, and ``meta`` (the
        run's metadata, :func:`davi.model.simulate.run_meta` included)."""
