"""The engines a run can step with: the registry of engines with their capabilities (each implements
:class:`~davi.model.engine_interface.Engine`), and the check of an ``--engine`` value. Light (no model code): a command checks its
input with it before it imports the engines; an engine's class is imported when a run needs it.

A new engine is one module with a class that implements :class:`Engine` and one entry of
``ENGINES``: ``simulate``, the runs, the study's cluster and the command line read the registry.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from .engine_interface import Engine, PlantChange  # noqa: F401 (the interface, re-exported)
from .params_base import ParameterError

PLANT_KINDS = ("multibody", "linear")   # what a run's plant is: model.build's Plant, or its cached LinearModel


@dataclass(frozen=True)
class EngineInfo:
    """An engine of the registry: ``load()`` returns its class (constructed as ``cls(prepared)``, where
    ``prepared`` is what a caller kept for it between runs, or None); ``plant_kind``: the plant a run
    gives it (``PLANT_KINDS``); capabilities: ``placed_sensors`` (controllers with placed
    accelerometers, which exist in the linearised plant only), ``supports_plant_change`` (a plant that
    changes mid-run, :class:`PlantChange`), ``perturbed_plants`` (the robustness study's perturbed
    linearised aircraft), ``stops`` (the arm stops are modelled; otherwise a run whose travel passes
    them is warned about)."""
    name: str
    summary: str
    load: Callable[[], type]
    plant_kind: str
    placed_sensors: bool = False
    supports_plant_change: bool = False
    perturbed_plants: bool = False
    stops: bool = False


def _exudyn():
    from .engine_exudyn import ExudynEngine
    return ExudynEngine


def _linear():
    from .engine_linear_run import LinearRun
    return LinearRun


ENGINES: dict[str, EngineInfo] = {e.name: e for e in (
    EngineInfo("exudyn", "the multibody model", _exudyn, "multibody", stops=True),
    EngineInfo("linear", "the same plant linearised and stepped exactly (fast; small motion only)", _linear,
               "linear", placed_sensors=True, supports_plant_change=True, perturbed_plants=True),
)}


def check_engine(engine: str) -> str:
    """``engine`` itself, or a ParameterError (bad input) naming the allowed engines."""
    if engine not in ENGINES:
        raise ParameterError(f"unknown engine {engine!r}: choose one of {', '.join(ENGINES)} (--engine)")
    return engine


def engine_info(engine: str) -> EngineInfo:
    """The registry's entry of ``engine`` (checked)."""
    return ENGINES[check_engine(engine)]
