"""The seed's study: passive suspension and the controllers on the 15 -> 19 Hz sweep (Tables 4-6, Fig. 9)."""
from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os
import sys
import time
from pathlib import Path

import numpy as np

from davi.control.config import CONTROLLER_IDS, load_control
from davi.control.runs import RunSpec, run_one, scenario_for

ACTUATORS = ("FR", "FL", "RR", "RL")


def study_specs(out: Path, preset: str, params=None, control_file=None, controllers=CONTROLLER_IDS,
                duration=None, progress=True, store="compact", run_options=None) -> list[RunSpec]:
    """``run_options``: further RunSpec fields (case, stop_at, path_params); the load case is the
    parameter file's (the seed's sweep by default)."""
    base = dict(preset=preset, params=params, control_file=control_file, duration=duration,
                progress=progress, store=store, **(run_options or {}))
    specs = [RunSpec("passive", None, str(out / "passive.npz"), **base)]
    specs += [RunSpec(f"controller_{c}", str(c), str(out / f"controller_{c}.npz"), **base) for c in controllers]
    return specs


def run_jobs(specs: list[RunSpec], jobs: int, log=print) -> list[dict]:
    """Run the specs in ``jobs`` independent processes (spawned: Exudyn state is per process)."""
    if jobs <= 1:
        return [run_one(s) for s in specs]
    done = []
    with cf.ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("spawn")) as pool:
        futures = {pool.submit(run_one, s): s for s in specs}
        for fut in cf.as_completed(futures):
            info = fut.result()
            done.append(info)
            log(f"[{len(done)}/{len(specs)}] {info['label']}: {info['status']} ({info['wall_time_s']:.1f} s)")
    order = [s.label for s in specs]
    return sorted(done, key=lambda d: order.index(d["label"]))


def linear_plant(preset: str, params=None, control_file=None, duration=None, log=print, run_options=None):
    """(scenario of the study, its linearised plant); building it also fills the mesh/reduction cache."""
    from davi.model.build import build
    from davi.model.linear import linearize
    scenario = scenario_for(RunSpec("passive", None, "", preset, params, control_file, duration=duration,
                                    **(run_options or {})))
    return scenario, linearize(build(scenario, log=log))


def tables(out: Path, infos: list[dict], scenario, lp, control_file=None, log=print) -> dict:
    """study.json content from the saved results, plus the optimal bounds from the linear plant ``lp``.

    The bounds are taken over the same time window as the runs (bΩ at the run's times, to the last
    time the passive run reached); per harmonic, the measured change is that of the demodulated
    components (control.metrics.harmonic_zone_rms) and the bound the controller's own
    (force limit, leak: control.zone_bound.optimal_harmonic_change); null where the load has no
    such harmonic.
    """
    from davi.control.config import controller_config
    from davi.control.metrics import actuator_figures, harmonic_zone_rms, rms_change_pct, zone_points, zone_rms
    from davi.control.runs import make_controller
    from davi.control.secondary_path import expand_channels
    from davi.control.zone_bound import optimal_harmonic_change, optimal_zone_change
    from davi.model.loads import HARMONICS, RotorLoad
    from davi.model.results import SimulationResult
    control = load_control(control_file)
    results = {i["label"]: SimulationResult.load(i["path"]) for i in infos}
    passive = results["passive"]
    zones = zone_points(control.zones, passive.sensor_names)
    rms_passive = zone_rms(passive, zones)
    load = scenario.rotor_load
    rotor = RotorLoad(load)
    times = np.linspace(0.0, float(passive.time[-1]), 201)
    freq = np.array([rotor.frequency_hz(t) for t in times])
    present = [h for h in HARMONICS if np.any(rotor.harmonic_phasor(h) != 0)]
    harm_passive = {h: harmonic_zone_rms(passive, zones, h) for h in present}
    case = {"case": load.case, "bomega_range_hz": list(rotor.frequency_range()), "duration_s": load.duration,
            "hub_amplitudes": list(load.amplitudes), "hub_amplitudes_2": list(load.amplitudes_2)}
    if load.case == "sweep":
        case["sweep_hz"] = [load.sweep_start_hz, load.sweep_end_hz]
    if load.case == "profile":
        case["speed_profile"] = [list(p) for p in load.speed_profile]
    study = {"preset": scenario.preset, "zones": zones, "load_case": case,
             "controllers": {"passive": {"rms_m_s2": rms_passive, "status": passive.meta["status"],
                                         "wall_time_s": passive.meta["wall_time_s"]}}}
    for info in infos:
        if info["label"] == "passive":
            continue
        cid = info["label"].split("_")[1]
        res, cfg = results[info["label"]], controller_config(control, cid)
        channels = expand_channels(cfg.channels, lp.sensor_names)
        bound = optimal_zone_change(lp, channels, zones, rotor.harmonic_phasor(1), freq)
        ctrl = make_controller(lp, scenario, control, cid)
        limited = optimal_harmonic_change(lp, channels, zones, rotor, times, ctrl.harmonics, ctrl.fxlms.force_limit,
                                          ctrl.effort_weights)
        rms = zone_rms(res, zones)
        measured = {str(h): (rms_change_pct(harmonic_zone_rms(res, zones, h), harm_passive[h]) if h in present
                             else None) for h in HARMONICS}
        entry = {"label": cfg.label, "error_sensors": channels, "status": res.meta["status"],
                 "reference": ctrl.reference.name, "harmonics": list(ctrl.harmonics),
                 "rms_m_s2": rms, "rms_change_pct": rms_change_pct(rms, rms_passive),
                 "optimal_rms_change_pct": bound["rms_change_pct"],
                 "optimal_max_force_n": dict(zip(ACTUATORS, bound["force_amplitude_n"].max(axis=0).tolist())),
                 "harmonic_rms_change_pct": measured,
                 "optimal_harmonic_rms_change_pct": limited["harmonic_rms_change_pct"],
                 "wall_time_s": res.meta["wall_time_s"]}
        entry.update(actuator_figures(res, scenario.actuator))
        study["controllers"][cid] = entry
    return study


def run_study(out: Path, preset="default", params=None, control_file=None, jobs=None, controllers=CONTROLLER_IDS,
              duration=None, log=print, store="compact", run_options=None) -> dict:
    """Run everything, write results, study.json and figures into ``out``; returns the study dict."""
    import json
    from davi.control import study_report
    from davi.control.config import controller_config
    from davi.model.provenance import record_provenance
    control = load_control(control_file)
    for cid in controllers:                  # bad input fails before anything runs
        controller_config(control, cid)
    from davi.control.runs import check_band, check_sampling
    probe = scenario_for(study_specs(out, preset, params, control_file, (), duration, run_options=run_options)[0])
    if controllers:
        check_band(probe, control), check_sampling(probe, control)
    out.mkdir(parents=True, exist_ok=True)
    jobs = jobs or os.cpu_count() or 1
    specs = study_specs(out, preset, params, control_file, controllers, duration,
                        progress=True if jobs == 1 else "lines", store=store, run_options=run_options)
    t0 = time.perf_counter()
    log(f"study: {len(specs)} runs on {jobs} process(es), results in {out}")
    scenario, lp = linear_plant(preset, params, control_file, duration,  # fills the cache before the jobs
                                lambda m: print(m, file=sys.stderr, flush=True), run_options)
    infos = run_jobs(specs, jobs, log)
    study = tables(out, infos, scenario, lp, control_file, log)
    record_provenance(study, scenario, control)          # code_version, parameters_hash, plant_hash
    study["wall_time_s"] = time.perf_counter() - t0
    tmp = out / ".study.json.tmp"
    tmp.write_text(json.dumps(study, indent=1))
    os.replace(tmp, out / "study.json")
    log(study_report.format_tables(study))
    study_report.figures(out, study, preset, params, log)
    return study
