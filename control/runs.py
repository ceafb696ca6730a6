"""One simulation run as an independent job (a Dask task in the study).

A run is a pure function of its :class:`RunSpec`: scenario (preset, parameter file, load case),
controller configuration, engine and seed. It writes its result file and returns a summary;
nothing depends on the process or the machine that ran it.
"""
from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from pathlib import Path

from davi.control.config import (ControlParams, controller_algorithm, controller_config, controller_sensors,
                                 load_control)
from davi.model.params_base import ParameterError


@dataclass(frozen=True)
class RunSpec:
    label: str                       # "passive", "controller_1", ...
    controller_id: str | None        # None: passive
    out: str                         # result file (.npz)
    preset: str = "default"
    params: str | None = None        # plant override TOML
    control_file: str | None = None  # control TOML layered on data/control.toml (default: none)
    case: str | None = None          # "sweep" | "tone" | "profile" (default: the parameter file's)
    tone_hz: float | None = None
    duration: float | None = None    # the load case's duration [s] (a sweep's rate follows from it)
    stop_at: float | None = None     # end the run early at this time [s] (<= duration)
    path_params: str | None = None   # plant TOML of the controller's secondary-path model (default: params)
    switch_on: float | None = None   # s (default: control.toml fxlms.switch_on_time)
    mu_scale: float | None = None    # overrides the controller's mu_scale
    progress: bool | str = True      # True: bar, "lines": a line per 10 % (parallel jobs), False
    store: str = "compact"           # result file: "compact" (thinned, float32) or "full" (model/results.py)
    engine: str = "exudyn"           # "exudyn" | "linear" (model/engine_linear.py)
    load_factor: float | None = None # flight load factor n (default: [flight] load_factor)
    seed: int = 0                    # seed of the run's random inputs (today's load cases have none), recorded
    algorithm: str | None = None     # every controller's law (--algorithm; default: the control files')

    def parameters(self) -> dict:
        """The fields that define the run (for messages and study.json)."""
        return {k: v for k, v in dataclasses.asdict(self).items() if k not in ("out", "progress")}


def control_of(spec: RunSpec) -> ControlParams:
    """The run's controller configuration: data/control.toml, then its --control file, the control
    tables of its --params file and its --algorithm."""
    return load_control(spec.control_file, spec.params, spec.algorithm)


def scenario_for(spec: RunSpec):
    """The plant scenario of a run: the preset and override file, then the run's load case."""
    from davi.model.params import load_scenario
    s = load_scenario(spec.preset, spec.params, load_factor=spec.load_factor)
    changes = {k: v for k, v in (("case", spec.case), ("tone_hz", spec.tone_hz), ("duration", spec.duration))
               if v is not None}
    if changes:
        load = dataclasses.replace(s.rotor_load, **changes)
        problem = load.check()
        if problem:
            raise ParameterError(f"run {spec.label}: {problem}")
        s = dataclasses.replace(s, rotor_load=load)
    if spec.stop_at is not None and not 0.0 < spec.stop_at <= s.rotor_load.duration:
        raise ParameterError(f"run {spec.label}: --stop-at {spec.stop_at:g} s must be in (0, {s.rotor_load.duration:g}] s, "
                         "the load case's duration (rotor_load.duration or --duration)")
    return s


def check_band(scenario, control: ControlParams) -> None:
    """The load case's bΩ range must lie inside the tabulated secondary path (each harmonic's table
    spans h x band_hz, so bΩ inside band_hz covers every harmonic)."""
    from davi.model.loads import RotorLoad
    f = control.fxlms
    lo, hi = RotorLoad(scenario.rotor_load).frequency_range()
    if lo < f.band_hz[0] or hi > f.band_hz[1]:
        raise ParameterError(f"the load case spans bΩ = {lo:g}-{hi:g} Hz, outside the tabulated secondary path "
                             f"{list(f.band_hz)} Hz (control.toml fxlms.band_hz; allowed bΩ range: that band)")


def check_sampling(scenario, control: ControlParams) -> None:
    """The controller period must be a whole multiple of the integration step."""
    from davi.control.laws.common.sampled import samples_per_step
    samples_per_step(control.fxlms.sample_rate_hz, scenario.solver.step_size)


def make_reference(control: ControlParams):
    """The controller's reference source from ``[fxlms] reference`` and ``[tachometer]``."""
    from davi.control.laws.common.reference import ExactReference, Tachometer, TachometerReference
    if control.fxlms.reference == "exact":
        return ExactReference()
    t = control.tachometer
    return TachometerReference(Tachometer(t.pulses_per_rev, t.blades, t.jitter_s, t.resolution_s, t.seed))


def make_controller(lp, scenario, control: ControlParams, controller_id: str, switch_on: float | None = None,
                    mu_scale: float | None = None, path_lp=None):
    """The controller ``controller_id`` for the linearised plant ``lp``, of the law it is set to (the
    registry, control/laws/__init__.py); its Ŝ comes from ``path_lp`` (another plant's linearisation,
    the controller's model of a different aircraft) when given."""
    from davi.control.laws import LAWS, LawInputs
    from davi.control.laws.common.sampled import path_error_factor
    from davi.control.laws.common.secondary_path import SecondaryPath, expand_channels
    from davi.model.actuator import CurrentAmplifier
    cfg = controller_config(control, controller_id)
    check_band(scenario, control)
    f = control.fxlms
    model_lp = lp if path_lp is None else path_lp
    channels = expand_channels(cfg.channels, model_lp.sensor_names)
    path = SecondaryPath(model_lp, channels, f.band_hz, f.band_points, harmonics=f.harmonics,
                         actuator_lag=CurrentAmplifier(scenario.actuator, scenario.solver.step_size).lag)
    sampling = dict(sample_rate_hz=f.sample_rate_hz, computation_delay_samples=f.computation_delay_samples,
                    reference=make_reference(control), harmonics=f.harmonics,
                    path_error=path_error_factor(f.path_error_gain_db, f.path_error_phase_deg))
    inputs = LawInputs(path, model_lp, channels, scenario, f, sampling,
                       f.switch_on_time if switch_on is None else switch_on,
                       cfg.mu_scale if mu_scale is None else mu_scale,
                       build_law=lambda name: LAWS[name].build(inputs, control.law_params(name)))
    law = LAWS[controller_algorithm(control, controller_id)]
    return law.build(inputs, control.law_params(law.name))


def path_plant(spec: RunSpec, log=lambda m: None):
    """The linearised plant of ``spec.path_params`` (None without one)."""
    if spec.path_params is None:
        return None
    from davi.model.build import build
    from davi.model.linear import linearize
    from davi.model.params import load_scenario
    return linearize(build(load_scenario(spec.preset, spec.path_params), log=log))


@functools.lru_cache(maxsize=2)
def linear_plant_of(preset: str, params: str | None, plant_key: str):
    """(plant, its linearisation), built once per process and plant parameters (``plant_key``:
    ``Scenario.key()``; the load case and solver are replaced per run). For work on the Exudyn
    plant itself; a linear run needs only :func:`linear_model_of`."""
    from davi.model.build import build
    from davi.model.linear import linearize
    from davi.model.params import load_scenario
    plant = build(load_scenario(preset, params), log=lambda m: None)
    return plant, linearize(plant)


_LINEAR_MODELS: dict = {}     # this process's linear models and engines, by plant tables (a worker runs many tasks)


def _linear_entry(scenario, log=lambda m: None) -> tuple:
    """(LinearModel of ``scenario``'s plant, its engines {step size: LinearEngine}) of this process
    (``log``: the build's progress on a cache miss)."""
    import json
    from davi.model.linear_model import cached_linear_model, plant_inputs
    key = json.dumps(plant_inputs(scenario), sort_keys=True, default=str)
    if key not in _LINEAR_MODELS:
        if len(_LINEAR_MODELS) >= 2:
            _LINEAR_MODELS.pop(next(iter(_LINEAR_MODELS)))
        _LINEAR_MODELS[key] = (cached_linear_model(scenario, log=log), {})
    return _LINEAR_MODELS[key]


def linear_model_of(scenario, log=lambda m: None):
    """(:class:`~davi.model.linear_model.LinearModel` of ``scenario``'s plant with that scenario, its
    linearised plant): from the cache (built, linearised and stored on a miss), once per process."""
    model = _linear_entry(scenario, log)[0]
    return model.with_scenario(scenario), model.lp


def linear_engine_of(scenario):
    """The linear engine of that plant at the scenario's step, built once per process."""
    model, engines = _linear_entry(scenario)
    h = scenario.solver.step_size
    if h not in engines:
        engines[h] = model.engine(h)
    return engines[h]


def placed_plant(spec: RunSpec, control: ControlParams, plant, lp, engine):
    """The run's plant, linearisation and prepared engine with its controller's placed sensors
    (control/placement_sensors.py); unchanged without any (an engine with ``placed_sensors`` runs
    on linear plants: check_placed_engine)."""
    sensors = controller_sensors(control, spec.controller_id) if spec.controller_id is not None else {}
    if not sensors:
        return plant, lp, engine
    from davi.control.placement_sensors import with_sensors
    from davi.model.linear_model import LinearModel
    if isinstance(plant, LinearModel):           # the rows come from the built plant's reduced body
        built, built_lp = linear_plant_of(spec.preset, spec.params, plant.scenario.key())
        _, lp, _ = with_sensors(built, built_lp, sensors)
        plant = dataclasses.replace(plant, lp=lp)
        return plant, lp, plant.engine(engine.h)
    from davi.model.engine_linear import LinearEngine
    plant, lp, _ = with_sensors(plant, lp, sensors)
    return plant, lp, LinearEngine(lp, engine.h, engine.rotation_index)


def check_placed_engine(control: ControlParams, controller_id, engine: str) -> None:
    """Placed sensors exist in the linearised plant only: on an engine that declares ``placed_sensors``."""
    from davi.model.engines import ENGINES, engine_info
    if controller_id is not None and controller_sensors(control, controller_id) \
            and not engine_info(engine).placed_sensors:
        able = ", ".join(e.name for e in ENGINES.values() if e.placed_sensors)
        raise ParameterError(f"controller {controller_id} has placed sensors ([controllers.{controller_id}.sensors]): "
                             f"they run on --engine {able} only")


def plant_for(spec: RunSpec, scenario):
    """(plant with the run's scenario, linearised plant, prepared engine or None) for ``spec``, by the
    engine's ``plant_kind`` (model/engines.py).

    An engine on the multibody plant gets a freshly built plant (its state is the integrator's);
    one on linear plants gets the plant's :class:`~davi.model.linear_model.LinearModel` (cached, no
    Exudyn model) and reuses its linear engine for the same plant parameters and step in this
    process."""
    from davi.model.engines import engine_info
    if engine_info(spec.engine).plant_kind == "linear":
        model, lp = linear_model_of(scenario)
        return model, lp, linear_engine_of(scenario)
    from davi.model.build import build
    from davi.model.linear import linearize
    plant = build(scenario, log=lambda m: None)
    return plant, (linearize(plant) if spec.controller_id is not None else None), None


def run_faults(spec: RunSpec, scenario, sensor_names):
    """The run's noise, faults and events (model/faults.py) of its preset's and ``--params`` files, checked
    for its duration and engine (a mass event needs an engine that changes its plant mid-run)."""
    from davi.model.faults import check_events_engine, load_faults
    from davi.model.params_base import preset_files
    from davi.model.paths import data_dir
    layers = preset_files(spec.preset, data_dir()) + ([spec.params] if spec.params else [])
    duration = spec.stop_at if spec.stop_at is not None else scenario.rotor_load.duration
    faults = load_faults(layers, duration, sensor_names, scenario.fuselage, spec.seed)
    check_events_engine(faults, spec.engine)
    return faults


def event_changes(spec: RunSpec, scenario, lp, faults) -> list:
    """The plant changes (model/engines.PlantChange) of the run's mass events on its linearised plant ``lp``."""
    if not faults.events:
        return []
    from davi.model import perturb_zones
    from davi.model.engines import PlantChange
    from davi.model.mass_event import event_plants
    from davi.model.perturb import fuselage_frame
    built, _ = linear_plant_of(spec.preset, spec.params, scenario.key())
    zm = perturb_zones.zone_matrices(built.reduced, log=lambda m: None)
    return [PlantChange(t, p) for t, p in event_plants(lp, fuselage_frame(built), zm, faults.events)]


def run_one(spec: RunSpec) -> dict:
    """Build, (linearise,) simulate and save one run; returns {label, path, status, wall_time_s, ...}.

    A run that stops early saves its partial result and reports why; it does not raise.
    ``cpu_time_s``: the task's CPU time in its process, building included.
    """
    import time
    cpu0 = time.process_time()
    from davi.model import interrupt
    from davi.model.provenance import record_provenance
    from davi.model.simulate import SimulationError, simulate
    from davi.model.engines import check_engine
    check_engine(spec.engine)
    scenario = scenario_for(spec)
    control = control_of(spec)
    if spec.controller_id is not None:          # bad input fails before the plant is built
        controller_config(control, spec.controller_id)
        check_placed_engine(control, spec.controller_id, spec.engine)
        check_band(scenario, control)
        check_sampling(scenario, control)
        if spec.path_params is not None:
            from davi.model.params import load_scenario
            load_scenario(spec.preset, spec.path_params)
    plant, lp, engine = plant_for(spec, scenario)
    if engine is not None:
        plant, lp, engine = placed_plant(spec, control, plant, lp, engine)
    from davi.model.run_meta import plant_view
    faults = run_faults(spec, scenario, plant_view(plant)[0])
    changes = event_changes(spec, scenario, lp, faults)
    controller = None
    if spec.controller_id is not None:
        controller = make_controller(lp, scenario, control, spec.controller_id, spec.switch_on, spec.mu_scale,
                                     path_lp=path_plant(spec))
    with interrupt.deferred():          # a signal stops the run at its next step; the result is kept
        try:
            res = simulate(plant, controller, duration=spec.stop_at, label=spec.label, progress=spec.progress,
                           engine=spec.engine, linear_model=engine, plant_changes=changes, faults=faults)
            message = None
        except SimulationError as exc:
            res, message = exc.partial, str(exc)
        res.meta["controller_id"] = spec.controller_id
        res.meta["seed"] = spec.seed
        if controller is not None:
            res.meta["controller_label"] = controller_config(control, spec.controller_id).label
            res.meta["algorithm"] = controller_algorithm(control, spec.controller_id)
            res.meta["reference"] = controller.reference.name
            res.meta["harmonics"] = list(controller.harmonics)
        record_provenance(res.meta, scenario, control)
        path = res.save(spec.out, store=spec.store)
    info = {"label": spec.label, "path": str(Path(path)), "status": res.meta["status"],
            "wall_time_s": res.meta["wall_time_s"], "engine": spec.engine,
            "cpu_time_s": time.process_time() - cpu0,
            "warnings": list(res.meta.get("warnings", []))}
    if message:
        info["message"] = message
    return info
