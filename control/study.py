"""The seed's study: passive suspension and the controllers on the 15 -> 19 Hz sweep (Tables 4-6, Fig. 9).

Its runs are Dask tasks (control/cluster.py): on a local cluster sized to the cores by default,
or on an existing one (``scheduler``). A failing run is reported with its parameters while the
others finish; Ctrl-C cancels what is left, keeps what is finished and writes a study.json that
names the missing runs.
"""
from __future__ import annotations

import functools
import os
import time
from pathlib import Path

import numpy as np

from davi.control.config import CONTROLLER_IDS, load_control
from davi.control.runs import RunSpec, scenario_for
from davi.control.study_warmup import fill_cache, warm_tasks  # noqa: F401 - the study's work before the workers

ACTUATORS = ("FR", "FL", "RR", "RL")


def study_specs(out: Path, preset: str, params=None, control_file=None, controllers=CONTROLLER_IDS,
                duration=None, progress=True, engine="exudyn", store="compact", run_options=None) -> list[RunSpec]:
    """``run_options``: further RunSpec fields (case, stop_at, path_params); the load case is the
    parameter file's (the seed's sweep by default)."""
    base = dict(preset=preset, params=params, control_file=control_file, duration=duration,
                progress=progress, engine=engine, store=store, **(run_options or {}))
    specs = [RunSpec("passive", None, str(out / "passive.npz"), **base)]
    specs += [RunSpec(f"controller_{c}", str(c), str(out / f"controller_{c}.npz"), **base) for c in controllers]
    return specs


def study_scenario(preset: str, params=None, control_file=None, duration=None, run_options=None):
    """The scenario of the study's runs (the load case of the parameter file unless ``run_options``
    names one)."""
    return scenario_for(RunSpec("passive", None, "", preset, params, control_file, duration=duration,
                                **(run_options or {})))


def bound_entry(preset: str, params, control_file, duration, run_options, controller_id: str) -> dict:
    """The optimal bounds of one controller over the study's run (a Dask task, control/study_bounds.py;
    it builds, or reuses in its process, the linearised plant).

    Taken over the run's time window (bΩ at 201 instants to the run's end): the bound under the
    controller's own constraints (force limit, the effort weight of its leak or regularisation:
    optimal_harmonic_change), in all and per harmonic, and the unconstrained harmonic bound of bΩ
    (control.zone_bound.optimal_zone_change).
    ``cpu_time_s``: the task's CPU time in its process.
    """
    cpu0 = time.process_time()
    from davi.control.config import controller_config
    from davi.control.metrics import zone_points
    from davi.control.runs import linear_model_of, make_controller
    from davi.control.laws.common.secondary_path import expand_channels
    from davi.control.zone_bound import optimal_harmonic_change, optimal_zone_change
    from davi.model.loads import RotorLoad
    from davi.control.config import controller_sensors
    from davi.control.placement_sensors import with_sensors
    scenario = study_scenario(preset, params, control_file, duration, run_options)
    control = load_control(control_file, params, (run_options or {}).get("algorithm"))
    sensors = controller_sensors(control, controller_id)
    if sensors:                              # placed sensors: their rows come from the built plant
        from davi.control.runs import linear_plant_of
        plant, lp = linear_plant_of(preset, params, scenario.key())
    else:
        _, lp = linear_model_of(scenario)
    nominal_names = list(lp.sensor_names)
    if sensors:
        _, lp, _ = with_sensors(plant, lp, sensors)
    zones = zone_points(control.zones, nominal_names)
    rotor = RotorLoad(scenario.rotor_load)
    t_end = (run_options or {}).get("stop_at") or scenario.rotor_load.duration
    times = np.linspace(0.0, float(t_end), 201)
    freq = np.array([rotor.frequency_hz(t) for t in times])
    channels = expand_channels(controller_config(control, controller_id).channels, lp.sensor_names)
    bound = optimal_zone_change(lp, channels, zones, rotor.harmonic_phasor(1), freq)
    ctrl = make_controller(lp, scenario, control, controller_id)
    limited = optimal_harmonic_change(lp, channels, zones, rotor, times, ctrl.harmonics, ctrl.law.force_limit,
                                      ctrl.effort_weights)
    from davi.control.config import controller_algorithm
    return {"error_sensors": channels, "reference": ctrl.reference.name, "harmonics": list(ctrl.harmonics),
            "algorithm": controller_algorithm(control, controller_id),
            "optimal_rms_change_pct": limited["rms_change_pct"],
            "unconstrained_optimal_rms_change_pct": bound["rms_change_pct"],
            "optimal_max_force_n": dict(zip(ACTUATORS, bound["force_amplitude_n"].max(axis=0).tolist())),
            "optimal_harmonic_rms_change_pct": limited["harmonic_rms_change_pct"],
            "cpu_time_s": time.process_time() - cpu0}


def tables(out: Path, infos: list[dict], scenario, bounds: dict, control_file=None, log=print,
           results: dict | None = None, reductions=None, control=None) -> dict:
    """study.json content from the saved results and the controllers' optimal ``bounds`` ({id: entry
    of :func:`bound_entry`}).

    Per harmonic, the measured change is that of the demodulated components
    (control.metrics.harmonic_zone_rms), null where the load has no such harmonic. ``results``:
    the runs' results by label, as :func:`load_results` reads them (read here when not given);
    ``reductions``: a :class:`~davi.control.study_reductions.Reductions` that has some of their
    figures already; ``control``: the study's controller configuration (default: ``control_file``'s).
    """
    from davi.control.config import controller_config
    from davi.control.metrics import actuator_figures, rms_change_pct
    from davi.control.study_reductions import Reductions
    from davi.model.loads import HARMONICS
    control = load_control(control_file) if control is None else control
    red = reductions if reductions is not None else Reductions()
    if results is None:
        results = load_results(infos)
    if "passive" not in results:
        return {"preset": scenario.preset, "controllers": {i["label"].removeprefix("controller_"): _bare(i)
                                                           for i in infos}}
    passive = results["passive"]
    header = study_header(scenario, control, passive.sensor_names)
    zones = header["zones"]
    rms_passive = red.zone_rms("passive", passive, zones)
    present = load_harmonics(scenario)
    harm_passive = {h: red.harmonic_zone_rms("passive", passive, zones, h) for h in present}
    study = {**header, "engine": passive.meta.get("engine", "exudyn"),
             "controllers": {"passive": {"rms_m_s2": rms_passive, "status": passive.meta["status"],
                                         "wall_time_s": passive.meta["wall_time_s"], **travel_statistics(passive)}}}
    for info in infos:
        if info["label"] == "passive":
            continue
        cid = info["label"].removeprefix("controller_")
        if info["label"] not in results or cid not in bounds:
            study["controllers"][cid] = _bare(info)
            continue
        res, cfg, b = results[info["label"]], controller_config(control, cid), bounds[cid]
        rms = red.zone_rms(info["label"], res, zones)
        measured = {str(h): (rms_change_pct(red.harmonic_zone_rms(info["label"], res, zones, h), harm_passive[h])
                             if h in present else None) for h in HARMONICS}
        entry = {**figure_fields(cfg, b), "status": res.meta["status"], "reference": b["reference"],
                 "harmonics": b["harmonics"], "algorithm": b.get("algorithm"),
                 "rms_m_s2": rms, "rms_change_pct": rms_change_pct(rms, rms_passive),
                 "worst_window_change_db": red.worst_window_change_db(info["label"], res, passive, zones),
                 "optimal_rms_change_pct": b["optimal_rms_change_pct"],
                 "unconstrained_optimal_rms_change_pct": b["unconstrained_optimal_rms_change_pct"],
                 "optimal_max_force_n": b["optimal_max_force_n"],
                 "harmonic_rms_change_pct": measured,
                 "optimal_harmonic_rms_change_pct": b["optimal_harmonic_rms_change_pct"],
                 "wall_time_s": res.meta["wall_time_s"]}
        entry.update(actuator_figures(res, scenario.actuator))
        entry.update(travel_statistics(res))
        study["controllers"][cid] = entry
    return study


def load_harmonics(scenario) -> list[int]:
    """The harmonics of bΩ the scenario's hub load has."""
    from davi.model.loads import HARMONICS, RotorLoad
    rotor = RotorLoad(scenario.rotor_load)
    return [h for h in HARMONICS if np.any(rotor.harmonic_phasor(h) != 0)]


def study_header(scenario, control, sensor_names) -> dict:
    """study.json's preset, zones (their points among ``sensor_names``) and load case."""
    from davi.control.metrics import zone_points
    from davi.model.loads import RotorLoad
    load = scenario.rotor_load
    case = {"case": load.case, "bomega_range_hz": list(RotorLoad(load).frequency_range()), "duration_s": load.duration,
            "hub_amplitudes": list(load.amplitudes), "hub_amplitudes_2": list(load.amplitudes_2)}
    if load.case == "sweep":
        case["sweep_hz"] = [load.sweep_start_hz, load.sweep_end_hz]
    if load.case == "profile":
        case["speed_profile"] = [list(p) for p in load.speed_profile]
    return {"preset": scenario.preset, "zones": zone_points(control.zones, sensor_names), "load_case": case}


def figure_fields(cfg, bound: dict) -> dict:
    """What the figures show of a controller besides its results: its label and error sensors."""
    return {"label": cfg.label, "error_sensors": bound["error_sensors"]}


def load_results(infos: list[dict], read: dict | None = None) -> dict:
    """{label: SimulationResult} of the runs that have a result file (``read``: those already read)."""
    from davi.model.results import SimulationResult
    read = read or {}
    return {i["label"]: read[i["label"]] if i["label"] in read else SimulationResult.load(i["path"])
            for i in infos if i.get("path")}


TRAVEL_KEYS = ("saturation_fraction", "stop_hits", "peak_stroke_m", "warnings")


def travel_statistics(res) -> dict:
    """The run's amplifier and travel statistics {FR..RL} (and warnings) from its metadata."""
    return {k: res.meta[k] for k in TRAVEL_KEYS if k in res.meta}


def _bare(info: dict) -> dict:
    """study.json entry of a run without a result (failed or never run)."""
    return {k: v for k, v in info.items() if k in ("status", "message", "parameters", "wall_time_s")}


def complete_entries(study: dict) -> dict:
    """The study with only the controllers whose tables are complete (for the text tables and figures)."""
    keep = {k: v for k, v in study["controllers"].items() if k == "passive" or "rms_change_pct" in v}
    return {**study, "controllers": keep}


def run_study(out: Path, preset="default", params=None, control_file=None, jobs=None, controllers=CONTROLLER_IDS,
              duration=None, log=print, engine="exudyn", scheduler=None, store="compact", run_options=None,
              figures=True) -> dict:
    """Run everything, write results, study.json and figures into ``out``; returns the study dict.

    ``jobs``: workers of the local cluster (default: the cores); ``scheduler``: the address of an
    existing Dask cluster instead; ``figures``: False leaves out rms_maps.png and time_histories.png. On Ctrl-C the finished runs are kept, study.json marks the
    missing ones (``missing_runs``), and KeyboardInterrupt is raised again.
    """
    from davi.model.blas import one_thread
    from davi.model.engines import check_engine
    check_engine(engine)
    # this process and the workers share the cores: BLAS on one thread in each (idle OpenBLAS threads
    # spin on the cores the others compute on); the forked workers inherit it
    with one_thread():
        return _study(out, preset, params, control_file, jobs, controllers, duration, log, engine, scheduler,
                      store, run_options, figures)


def _study(out: Path, preset, params, control_file, jobs, controllers, duration, log, engine, scheduler, store,
           run_options, figures) -> dict:
    """:func:`run_study`'s work."""
    from davi.control import study_report
    from davi.control.cluster import SHORT_TASK_PRIORITY, dask_client, run_tasks, task_key
    from davi.control.study_bounds import gather_bounds, submit_bounds
    from davi.control.config import controller_config
    from davi.model.provenance import record_provenance
    control = load_control(control_file, params, (run_options or {}).get("algorithm"))
    from davi.control.runs import check_placed_engine
    for cid in controllers:                  # bad input fails before anything runs
        controller_config(control, cid)
        check_placed_engine(control, cid, engine)
    from davi.control.runs import check_band, check_sampling
    scenario = study_scenario(preset, params, control_file, duration, run_options)
    if controllers:
        check_band(scenario, control), check_sampling(scenario, control)
    out.mkdir(parents=True, exist_ok=True)
    jobs = jobs or os.cpu_count() or 1
    specs = study_specs(out, preset, params, control_file, controllers, duration, progress=False, engine=engine,
                        store=store, run_options=run_options)
    t0 = time.perf_counter()
    clock = PhaseClock()
    where = f"the Dask cluster at {scheduler}" if scheduler else f"a local Dask cluster of {jobs} worker(s)"
    from davi.control.config import controller_algorithm
    laws = {cid: controller_algorithm(control, cid) for cid in controllers}
    log(f"study: {len(specs)} runs on {where}, engine {engine}, law {', '.join(sorted(set(laws.values()))) or '-'}, "
        f"results in {out}")
    closing: list = []                       # the local cluster closes while the tables and figures are made
    from davi.control.study_reductions import Reductions
    reductions = Reductions(load_harmonics(scenario), control.zones)
    try:
        bound_of = functools.partial(bound_entry, preset, params, control_file, duration, run_options)
        if not scheduler:                    # before the local workers start: forked, they inherit it
            warm_tasks(scenario, engine, control, controllers)
            clock.mark("plant")
        with dask_client(scheduler, jobs, closing) as client:       # a scheduler that does not answer fails here, first
            clock.mark("cluster_start")
            if scheduler:
                fill_cache(scenario, engine)
                clock.mark("plant")
            bounds = {}

            def meanwhile():            # the bounds' tasks after the runs (short: they fill the end), the figures' set-up
                bounds.update(submit_bounds(client, bound_of, controllers, task_key, SHORT_TASK_PRIORITY))
                if figures:
                    study_report.prepare_figures(preset, params)

            infos, interrupted = run_tasks(client, specs, log=log, meanwhile=meanwhile,
                                           on_result=lambda info: reductions.add(info["label"], info["path"]))
            clock.mark("runs")
            bounds, interrupted = gather_bounds(client, bounds, interrupted, log)
            clock.mark("bounds")
        clock.mark("cluster_close")
        results = load_results(infos, reductions.results)     # once, for the tables and the figures
        study = tables(out, infos, scenario, bounds, control_file, log, results, reductions, control)
        clock.mark("tables")
        study["engine"] = engine
        study["algorithm"] = laws                          # the law each controller ran
        record_provenance(study, scenario, control)          # code_version, parameters_hash, plant_hash
        study["wall_time_s"] = time.perf_counter() - t0
        clock.tasks_cpu = {"run_tasks": sum(i.get("cpu_time_s", 0.0) for i in infos),
                           "bound_tasks": sum(b.get("cpu_time_s", 0.0) for b in bounds.values())}
        study["timing_s"] = clock.summary()
        missing = [i["label"] for i in infos if not i.get("path")]
        if missing:
            study["missing_runs"] = missing
        study["interrupted"] = interrupted
        write_study(out, study)
        if interrupted:
            log(f"study interrupted: {len(missing)} run(s) missing ({', '.join(missing)}), finished ones kept; "
                f"wrote {out / 'study.json'}")
            from davi.model import interrupt
            interrupt.raise_if_requested()       # the signal's own exit code (130 SIGINT, 143 SIGTERM)
            raise KeyboardInterrupt
        shown = complete_entries(study)
        if "rms_m_s2" in shown["controllers"].get("passive", {}):
            log(study_report.format_tables(shown))
            if figures:
                written = study_report.figures(out, shown, preset, params, lambda m: None, results)
                for path in written:
                    log(f"wrote {path}")
                clock.mark("figures")
                study["timing_s"] = clock.summary()
                write_study(out, study)        # again, with the figures' time
        log(format_timing(study["timing_s"]))
        return study
    finally:
        from davi.control.laws.common.secondary_path import persist_responses
        persist_responses(False)             # warm_tasks' switch: for this study's plant only
        for thread in closing:
            thread.join()


class PhaseClock:
    """Wall and CPU time [s] of the study's phases, each from the end of the one before (:meth:`mark`).

    :meth:`summary`: {"wall": {phase: s, ..., "total": s}, "cpu": {phase: s of this process (the
    local scheduler's threads included), ..., "total": s, "run_tasks": s, "bound_tasks": s}}, the
    tasks' CPU time as measured in the workers (``tasks_cpu``)."""

    def __init__(self):
        self.start, self.cpu0 = time.perf_counter(), time.process_time()
        self.last, self.last_cpu = self.start, self.cpu0
        self.wall: dict[str, float] = {}
        self.cpu: dict[str, float] = {}
        self.tasks_cpu: dict[str, float] = {}

    def mark(self, name: str) -> None:
        now, cpu = time.perf_counter(), time.process_time()
        self.wall[name], self.cpu[name] = now - self.last, cpu - self.last_cpu
        self.last, self.last_cpu = now, cpu

    def summary(self) -> dict:
        return {"wall": {**self.wall, "total": time.perf_counter() - self.start},
                "cpu": {**self.cpu, "total": time.process_time() - self.cpu0, **self.tasks_cpu}}


def format_timing(timing: dict) -> str:
    """One line per clock of :meth:`PhaseClock.summary`."""
    return "\n".join(f"study timing, {clock} [s]: " + ", ".join(f"{k} {v:.2f}" for k, v in values.items())
                     for clock, values in timing.items())


def write_study(out: Path, study: dict) -> None:
    """``out/study.json``, written atomically."""
    import json
    tmp = out / f".study.json.{os.getpid()}.tmp"
    tmp.write_text(json.dumps(study, indent=1))
    os.replace(tmp, out / "study.json")
