"""Closed-loop time stepping with any engine of the registry (model/engines.py: "exudyn", the
multibody model, model/engine_exudyn.py; "linear", the plant linearised and stepped exactly,
model/engine_linear.py): :func:`simulate`. The step logic both share is model/step_logic.py.
"""
from __future__ import annotations

from typing import Sequence

from .actuator import CurrentAmplifier
from .channels import parse_channel
from .engine_interface import PlantChange
from .engines import engine_info
from .faults import CoilFaults, Measurement, acting
from .loads import RotorLoad
from .plant_facts import plant_facts  # noqa: F401 (re-exported)
from .run_meta import plant_view, run_meta  # noqa: F401 (re-exported)
from .step_logic import (ACC_LIMIT, Controller, Progress, SimulationError, StepLogic,  # noqa: F401 (re-exported)
                         assemble_result, finish)
from .travel import installed_travel, run_statistics


def simulate(plant, controller: Controller | None = None, duration: float | None = None,
             label: str = "passive", progress: bool | str | None = None, engine: str = "exudyn",
             linear_model=None, plant_changes: Sequence[PlantChange] = (), faults=None):
    """Run the plant until ``duration`` [s] (default: the load case's duration; at most that: stopping
    early does not change the load case) with ``controller`` (None: passive).

    ``engine``: a name of the registry (model/engines.py), e.g. "exudyn" (the multibody model) or
    "linear" (the plant linearised by ``model.linear.linearize`` and stepped exactly, see
    model/engine_linear.py); ``linear_model``: what the engine reuses between runs (the linear
    engine's :class:`~davi.model.engine_linear.LinearEngine`), or None.
    ``plant``: a Plant, or for an engine on linear plants a :class:`~davi.model.linear_model.LinearModel`
    (no Exudyn model needed).
    ``progress``: True (bar on a terminal), "lines" (a line per 10 %, for parallel jobs), False,
    or None (``solver.progress``).
    ``plant_changes``: the plant from a time on (:class:`~davi.model.engines.PlantChange`), for an
    engine that ``supports_plant_change``.
    ``faults``: the run's measurement noise, faults and events (:class:`~davi.model.faults.RunFaults`;
    None: exact readings, no fault); the events' plants come as ``plant_changes``. ``meta["faults"]``
    and ``meta["events"]`` record those that acted.

    Raises :class:`SimulationError` (with the partial result) when the engine fails, the controller
    raises, or an accelerometer becomes non-finite or exceeds ``ACC_LIMIT``.
    """
    info = engine_info(engine)
    if plant_changes and not info.supports_plant_change:
        raise ValueError(f"{label}: the {engine} engine does not change its plant mid-run")
    sc = plant.scenario
    duration = sc.rotor_load.duration if duration is None else duration
    if not 0.0 < duration <= sc.rotor_load.duration:
        raise ValueError(f"{label}: the run must stop within the load case: stop at {duration:g} s, "
                         f"allowed (0, {sc.rotor_load.duration:g}] s (rotor_load.duration)")
    sensors, unit_names, _, facts = plant_view(plant)
    installed = installed_travel(facts.get("installed_travel"))
    channels = list(controller.channels) if controller is not None else []
    for ch in channels:                       # unknown channels fail before the run
        parse_channel(ch, sensors)
    bar = Progress(label, duration, sc.solver.progress if progress is None else progress)
    amplifier = CurrentAmplifier(sc.actuator, sc.solver.step_size, len(unit_names)) if controller is not None else None
    measurement = coils = None
    if faults is not None and controller is not None:
        measurement = Measurement(faults, channels, sc.solver.step_size, sensors)
        coils = CoilFaults(faults, unit_names, sc.solver.step_size) if any(f.kind == "actuator" for f in faults.faults) \
            else None
    logic = StepLogic(RotorLoad(sc.rotor_load), controller, len(unit_names), sc.solver.step_size, bar, amplifier,
                      measurement, coils)
    out = info.load()(linear_model).run(plant, logic, duration, label, plant_changes)
    if faults is not None:
        out["meta"].update(acting(faults, measurement, coils, duration, out["meta"].pop("plant_changes", [])))
    stats = run_statistics(unit_names, out.pop("travel"), installed, amplifier, engine, info.stops)
    out["meta"]["warnings"] = out["meta"].get("warnings", []) + stats.pop("warnings")
    out["meta"].update(stats)
    res = assemble_result(logic, sc.actuator, out["time"], out["sensor_names"], out["sensor_acc"],
                          out["strut_force"], out["actuator_velocity"], out["q"], out["qdd_second_moment"],
                          unit_names, out["meta"])
    bar.update(float(res.time[-1]) if len(res.time) else 0.0, force=True)   # the time reached
    return finish(res, logic, label, duration)
