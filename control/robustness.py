"""``davi-simulate robustness``: the controllers, tuned and given Ŝ for the nominal aircraft, on perturbed ones.

Each sample draws an aircraft from the ranges of data/robustness.toml (model/perturb.py: payload
and fuel as zone non-structural mass, zone stiffness, bob mass and leaf stiffness per unit,
strut and fitting stiffness per unit), perturbs the nominal linearised plant (no Exudyn build,
no equilibrium, no reduction per sample), runs passive and every controller on it with the
nominal aircraft's Ŝ, and keeps the global RMS change, the peak actuator force and the status.
Samples are Dask tasks (control/cluster.py); a sample is a pure function of (scenario, ranges,
seed, sample index). The engine is the linear one: the perturbation lives in its matrices.
"""
from __future__ import annotations

import dataclasses
import functools
import json
import time
from pathlib import Path

import numpy as np

from davi.model.params_base import ParameterError

NOMINAL = -1     # the sample index of the unperturbed aircraft (the reference of the spread)


@functools.lru_cache(maxsize=2)
def _context(preset, params, control_file, ranges_file, options_json):
    """Everything a sample needs, built once per worker process."""
    from davi.control.config import load_control
    from davi.control.runs import linear_plant_of
    from davi.control.study import study_scenario
    from davi.model import perturb, perturb_zones
    options = json.loads(options_json)
    duration = options.pop("duration", None)
    scenario = study_scenario(preset, params, control_file, duration, options)
    plant, lp = linear_plant_of(preset, params, scenario.key())
    plant = dataclasses.replace(plant, scenario=scenario)
    return {"scenario": scenario, "plant": plant, "lp": lp, "control": load_control(control_file),
            "ranges": perturb.load_ranges(ranges_file, scenario.fuselage), "sens": perturb.sensitivities(plant),
            "zm": perturb_zones.zone_matrices(plant.reduced, log=lambda m: None), "stop_at": options.get("stop_at")}


def run_sample(preset, params, control_file, ranges_file, options_json, seed: int, sample: int,
               controllers: tuple) -> dict:
    """One perturbed aircraft: its draw, passive and controlled figures (a Dask task)."""
    from davi.control.metrics import zone_points, zone_rms
    from davi.control.runs import make_controller
    from davi.model import perturb
    from davi.model.engine_linear import LinearEngine
    from davi.model.simulate import SimulationError, simulate
    c = _context(preset, params, control_file, ranges_file, options_json)
    t0 = time.perf_counter()
    draw = perturb.draw(c["ranges"], seed, sample) if sample >= 0 else perturb.nominal_draw()
    lp = perturb.perturbed_plant(c["lp"], c["sens"], c["zm"], draw)
    engine = LinearEngine(lp, c["scenario"].solver.step_size, LinearEngine.rotations(c["plant"]))
    zones = {"global": zone_points(c["control"].zones, list(c["lp"].sensor_names))["global"]}

    def run(cid):
        ctrl = None if cid is None else make_controller(c["lp"], c["scenario"], c["control"], cid)   # nominal Ŝ
        try:
            res = simulate(c["plant"], ctrl, duration=c["stop_at"], label=f"sample {sample}", progress=False,
                           engine="linear", linear_model=engine)
        except SimulationError as exc:
            res = exc.partial
        return res
    passive = run(None)
    rms_p = zone_rms(passive, zones)["global"]
    out = {"sample": sample, "draw": draw, "passive_global_rms_m_s2": rms_p, "controllers": {}}
    for cid in controllers:
        res = run(cid)
        ok = res.meta["status"] == "completed"
        out["controllers"][cid] = {
            "status": res.meta["status"],
            "global_change_pct": 100.0 * (zone_rms(res, zones)["global"] / rms_p - 1.0) if ok else None,
            "max_force_n": float(np.max(res.stat("abs_max", "actuator_force"))) if ok else None}
    out["wall_time_s"] = time.perf_counter() - t0
    return out


def _percentiles(values, qs) -> dict:
    v = np.array([x for x in values if x is not None], dtype=float)
    return {f"p{q}": (float(np.percentile(v, q)) if len(v) else None) for q in qs}


def summary(samples: list[dict], controllers) -> dict:
    """The issue's JSON figures per controller over the finished samples."""
    out = {}
    for cid in controllers:
        entries = [s["controllers"][cid] for s in samples]
        out[cid] = {"diverged_fraction": float(np.mean([e["status"] != "completed" for e in entries])) if entries else None,
                    "global_change_pct": _percentiles([e["global_change_pct"] for e in entries], (5, 50, 95)),
                    "max_force_n": _percentiles([e["max_force_n"] for e in entries], (50, 95))}
    return out


def run_robustness(out: Path, preset="default", params=None, control_file=None, samples=50, seed=0,
                   controllers=("1", "3"), ranges_file=None, scheduler=None, jobs=None, run_options=None,
                   engine="linear", check_projection=0, log=print) -> dict:
    """Draw, run on Dask, write robustness.json and robustness.png into ``out``; returns the JSON dict."""
    import os
    from davi.control.cluster import dask_client
    from davi.control.config import controller_config, controller_sensors, load_control
    from davi.control.runs import check_band, check_sampling
    from davi.control.study import study_scenario
    from davi.model import perturb
    if samples < 1:
        raise ParameterError(f"--samples {samples}: must be >= 1")
    if engine != "linear":
        raise ParameterError(f"robustness --engine {engine}: the perturbed aircraft exist as linearised plants; "
                             "use --engine linear (the default)")
    options = dict(run_options or {})
    if options.get("path_params"):
        raise ParameterError("robustness --path-params: every run uses the nominal aircraft's Ŝ (of --params); "
                             "leave --path-params out")
    control = load_control(control_file)
    for cid in controllers:                                 # bad input fails before anything runs
        controller_config(control, cid)
        if controller_sensors(control, cid):
            raise ParameterError(f"robustness: controller {cid} has placed sensors; not supported here")
    scenario = study_scenario(preset, params, control_file, options.get("duration"),
                              {k: v for k, v in options.items() if k != "duration"})
    check_band(scenario, control), check_sampling(scenario, control)
    perturb.load_ranges(ranges_file, scenario.fuselage)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    args = (preset, params, control_file, ranges_file, json.dumps(options, sort_keys=True))
    log(f"robustness: {samples} perturbed aircraft x (passive + {', '.join(controllers)}), engine linear")
    _context(*args)                      # builds the nominal plant and fills the caches before the tasks
    results, failed = [], []
    with dask_client(scheduler, jobs or os.cpu_count() or 1) as client:
        futures = [client.submit(run_sample, *args, seed, i, tuple(controllers), pure=False) for i in range(samples)]
        nominal = client.submit(run_sample, *args, seed, NOMINAL, tuple(controllers), pure=False)
        from distributed import as_completed
        for k, fut in enumerate(as_completed(futures), 1):
            try:
                results.append(fut.result())
            except Exception as exc:
                i = futures.index(fut)
                failed.append({"sample": i, "message": f"{type(exc).__name__}: {exc}"})
                log(f"sample {i} (seed {seed}) failed: {type(exc).__name__}: {exc}")
            if k % max(1, samples // 10) == 0 or k == samples:
                log(f"[{k}/{samples}] samples after {time.perf_counter() - t0:.1f} s")
        try:
            nominal = nominal.result()
        except Exception as exc:
            nominal = {"message": f"{type(exc).__name__}: {exc}"}
            log(f"the nominal aircraft's runs failed: {nominal['message']}")
    results.sort(key=lambda s: s["sample"])
    report = {"samples": len(results), "requested_samples": samples, "seed": seed, "preset": preset,
              "engine": "linear", "controllers": summary(results, controllers), "failed_samples": failed,
              "nominal": {k: v for k, v in nominal.items() if k != "draw"},
              "ranges_file": str(ranges_file or "data/robustness.toml"),
              "wall_time_s": time.perf_counter() - t0, "per_sample": results}
    if check_projection:
        report["projection_check"] = projection_checks(args, results[:check_projection], log)
    (out / "robustness.json").write_text(json.dumps(report, indent=1))
    from davi.control.robustness_figure import robustness_figure
    log(f"wrote {out / 'robustness.json'}, {robustness_figure(out / 'robustness.png', report)}")
    return report


def projection_checks(args, samples: list[dict], log) -> list[dict]:
    """The fuselage projection of a few samples against a fresh reduction of each (model/perturb_zones.py)."""
    from davi.model.perturb_zones import projection_check
    c = _context(*args)
    out = []
    for s in samples:
        chk = projection_check(c["plant"].reduced, c["zm"], {z: tuple(v) for z, v in s["draw"]["zones"].items()}, log)
        log(f"sample {s['sample']}: projection vs fresh reduction, free-free modes < 40 Hz: max error "
            f"{100 * chk['max_rel_error']:.3f} % (the perturbation moves them up to {100 * chk['max_rel_shift']:.2f} %)")
        out.append({"sample": s["sample"], **chk})
    return out
