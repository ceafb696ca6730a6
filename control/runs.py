"""One simulation run as an independent job (a process of its own in the study)."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from davi.control.config import ControlParams, controller_config, load_control
from davi.model.params_base import ParameterError


@dataclass(frozen=True)
class RunSpec:
    label: str                       # "passive", "controller_1", ...
    controller_id: str | None        # None: passive
    out: str                         # result file (.npz)
    preset: str = "default"
    params: str | None = None        # plant override TOML
    control_file: str | None = None  # control TOML (default data/control.toml)
    case: str | None = None          # "sweep" | "tone" (default: the parameter file's)
    tone_hz: float | None = None
    duration: float | None = None
    switch_on: float | None = None   # s (default: control.toml fxlms.switch_on_time)
    mu_scale: float | None = None    # overrides the controller's mu_scale
    progress: bool | str = True      # True: bar, "lines": a line per 10 % (parallel jobs), False
    store: str = "compact"           # result file: "compact" (thinned, float32) or "full" (model/results.py)


def scenario_for(spec: RunSpec):
    """The plant scenario of a run: the preset and override file, then the run's load case."""
    from davi.model.params import load_scenario
    s = load_scenario(spec.preset, spec.params)
    changes = {k: v for k, v in (("case", spec.case), ("tone_hz", spec.tone_hz), ("duration", spec.duration))
               if v is not None}
    if changes:
        load = dataclasses.replace(s.rotor_load, **changes)
        problem = load.check()
        if problem:
            raise ParameterError(f"run {spec.label}: {problem}")
        s = dataclasses.replace(s, rotor_load=load)
    return s


def check_band(scenario, control: ControlParams) -> None:
    """The load case's bΩ range must lie inside the tabulated secondary path."""
    f, load = control.fxlms, scenario.rotor_load
    lo, hi = sorted((load.sweep_start_hz, load.sweep_end_hz)) if load.case == "sweep" else (load.tone_hz,) * 2
    if lo < f.band_hz[0] or hi > f.band_hz[1]:
        raise ParameterError(f"the load case spans {lo:g}-{hi:g} Hz, outside the tabulated secondary path "
                         f"{list(f.band_hz)} Hz (control.toml fxlms.band_hz)")


def make_controller(lp, scenario, control: ControlParams, controller_id: str, switch_on: float | None = None,
                    mu_scale: float | None = None):
    """The FXLMS adapter of controller ``controller_id`` for the linearised plant ``lp``."""
    from davi.control.adapter import FxlmsController
    from davi.control.secondary_path import SecondaryPath, expand_channels
    cfg = controller_config(control, controller_id)
    check_band(scenario, control)
    f = control.fxlms
    path = SecondaryPath(lp, expand_channels(cfg.channels, lp.sensor_names), f.band_hz, f.band_points)
    return FxlmsController(path, scenario.solver.step_size, f.time_constant_periods, leak=f.leak,
                           force_limit=f.force_limit,
                           switch_on_time=f.switch_on_time if switch_on is None else switch_on,
                           normalized=f.normalized, mu_scale=cfg.mu_scale if mu_scale is None else mu_scale)


def run_one(spec: RunSpec) -> dict:
    """Build, (linearise,) simulate and save one run; returns {label, path, status, wall_time_s}.

    A run that stops early saves its partial result and reports why; it does not raise.
    """
    from davi.model.build import build
    from davi.model.linear import linearize
    from davi.model import interrupt
    from davi.model.provenance import record_provenance
    from davi.model.simulate import SimulationError, simulate
    scenario = scenario_for(spec)
    control = load_control(spec.control_file)
    if spec.controller_id is not None:          # bad input fails before the plant is built
        controller_config(control, spec.controller_id)
        check_band(scenario, control)
    plant = build(scenario, log=lambda m: None)
    controller = None
    if spec.controller_id is not None:
        controller = make_controller(linearize(plant), scenario, control, spec.controller_id,
                                     spec.switch_on, spec.mu_scale)
    with interrupt.deferred():          # a signal stops the run at its next step; the result is kept
        try:
            res = simulate(plant, controller, label=spec.label, progress=spec.progress)
            message = None
        except SimulationError as exc:
            res, message = exc.partial, str(exc)
        res.meta["controller_id"] = spec.controller_id
        if controller is not None:
            res.meta["controller_label"] = controller_config(control, spec.controller_id).label
        record_provenance(res.meta, scenario, control)
        path = res.save(spec.out, store=spec.store)
    info = {"label": spec.label, "path": str(Path(path)), "status": res.meta["status"],
            "wall_time_s": res.meta["wall_time_s"]}
    if message:
        info["message"] = message
    return info
