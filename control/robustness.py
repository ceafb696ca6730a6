"""``davi-simulate robustness``: the controllers, tuned and given Ŝ for the nominal aircraft, on perturbed ones.

Each sample draws an aircraft from the ranges of data/robustness.toml (model/perturb.py: payload
and fuel as zone non-structural mass, zone stiffness, bob mass and leaf stiffness per unit,
strut and fitting stiffness per unit), perturbs the nominal linearised plant (no Exudyn build,
no equilibrium, no reduction per sample), runs passive and every controller on it with the
nominal aircraft's Ŝ, and keeps the global RMS change, the peak actuator force, the status, each
run in 0.1 s blocks (force at the limit, global vibration against passive: the runaway criterion of
control/robustness_metrics.py is applied to these afterwards, :func:`resummarize`) and the phase
error and growth of the nominal Ŝ against the sample's own path.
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

from davi.control.robustness_metrics import HUB_LOAD_LAWS, blocks, largest_growth, path_figures, runaway_parts
from davi.model.params_base import ParameterError

GROWTH_NP = 1.0  # Np: an e-fold growth along the run (the summary's count of predicted runaways)
NOMINAL = -1     # the sample index of the unperturbed aircraft (the reference of the spread)
CONTROLLER_MODELS = ("nominal", "own")   # the controllers' model: the nominal aircraft, or each sample's own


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
    return {"scenario": scenario, "plant": plant, "lp": lp,
            "control": load_control(control_file, params, options.get("algorithm")),
            "ranges": perturb.load_ranges(ranges_file, scenario.fuselage), "sens": perturb.sensitivities(plant),
            "zm": perturb_zones.zone_matrices(plant.reduced, log=lambda m: None), "stop_at": options.get("stop_at")}


def run_sample(preset, params, control_file, ranges_file, options_json, seed: int, sample: int,
               controllers: tuple, controller_model: str = "nominal") -> dict:
    """One perturbed aircraft: its draw, passive and controlled figures (a Dask task). ``controller_model``:
    "nominal" (every controller built on the nominal aircraft) or "own" (on the sample's own linearised
    plant: an upper reference, not a controller)."""
    from davi.control.config import controller_algorithm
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
    faults, changes = sample_faults(c, params, lp, sample)

    model = lp if controller_model == "own" else c["lp"]

    def run(cid):
        ctrl = None if cid is None else make_controller(model, c["scenario"], c["control"], cid)
        try:
            res = simulate(c["plant"], ctrl, duration=c["stop_at"], label=f"sample {sample}", progress=False,
                           engine="linear", linear_model=engine, plant_changes=changes, faults=faults)
        except SimulationError as exc:
            res = exc.partial
        return res, ctrl
    passive, _ = run(None)
    rms_p = zone_rms(passive, zones)["global"]
    out = {"sample": sample, "draw": draw, "passive_global_rms_m_s2": rms_p, "controllers": {}}
    for cid in controllers:
        res, ctrl = run(cid)
        ok = res.meta["status"] == "completed"
        out["controllers"][cid] = {
            "status": res.meta["status"],
            "global_change_pct": 100.0 * (zone_rms(res, zones)["global"] / rms_p - 1.0) if ok else None,
            "max_force_n": float(np.max(res.stat("abs_max", "actuator_force"))) if ok else None,
            "blocks": blocks(res, passive, c["control"].fxlms.force_limit),
            "law": controller_algorithm(c["control"], cid),
            "supervisor_interventions": len(res.meta.get("supervisor", [])),
            "path": sample_path_figures(c, lp, cid, ctrl, passive, model),
            **self_tuning_figures(c, lp, ctrl, rms_p, model)}
    out["wall_time_s"] = time.perf_counter() - t0
    return out


def sample_faults(c: dict, params, lp, sample: int) -> tuple:
    """(model.faults.RunFaults, plant changes) of a sample: the noise (seeded with the sample: run seed sample + 2, the nominal aircraft 1), faults
    and events of the preset's and ``params`` files; a mass event changes the sample's own plant ``lp``."""
    from davi.model.engines import PlantChange
    from davi.model.faults import load_faults
    from davi.model.mass_event import event_plants
    from davi.model.params_base import preset_files
    from davi.model.paths import data_dir
    sc = c["scenario"]
    layers = preset_files(sc.preset, data_dir()) + ([params] if params else [])
    duration = c["stop_at"] if c["stop_at"] is not None else sc.rotor_load.duration
    faults = load_faults(layers, duration, list(lp.sensor_names), sc.fuselage, run_seed=sample + 2)   # nominal: 1
    return faults, [PlantChange(t, p) for t, p in event_plants(lp, c["sens"], c["zm"], faults.events)]


def path_rates(c: dict, lp, cid: str, ctrl, freq, model_lp=None) -> dict:
    """Per bΩ of ``freq`` [Hz]: the Ŝ of controller ``ctrl`` (``cid``; its model: ``model_lp``, default
    the nominal aircraft) against the path of the
    perturbed plant ``lp`` (control/robustness_metrics.path_figures), with ``rate_per_s`` the averaged
    loop's growth rate [1/s] (the log growth per update x the updates per second), and the tables
    ``s_hat`` (the controller's Ŝ) and ``s_true`` (what its commands meet: the same known delays and
    amplifier lag, without the model error of ``[fxlms] path_error_*``)."""
    freq = np.atleast_1d(np.asarray(freq, dtype=float))
    s_true = true_path(c, lp, ctrl, ctrl.channels, freq)
    s_hat = model_path(c, model_lp, ctrl, freq)
    algorithm, gain, ctrl = loop_of(c["control"], cid, ctrl)
    mus = None
    if algorithm not in HUB_LOAD_LAWS:   # the FXLMS step at each bΩ (normalised by Ŝ's power)
        mus = []
        for fi, sh in zip(freq, s_hat):
            ctrl.law.mu = ctrl.mu_for(fi)
            mus.append(ctrl.law.cores[0].effective_mu(sh))
    fig = path_figures(s_true, s_hat, algorithm, gain, mus)
    updates_per_s = freq if algorithm in HUB_LOAD_LAWS else np.full(len(freq), ctrl.sample_rate_hz)
    return {**fig, "freq_hz": freq, "rate_per_s": fig["log_growth"] * updates_per_s, "s_hat": s_hat, "s_true": s_true}


def loop_of(control, cid: str, ctrl) -> tuple[str, float, object]:
    """(the law whose loop the controller's model drives, its gain per period, its controller): a
    self-tuning controller is judged by the law it follows (its own relaxed loop, |1 - g ν| per
    period as the hub-load laws', when it follows none)."""
    from davi.control.config import controller_algorithm
    algorithm = controller_algorithm(control, cid)
    if algorithm == "selftuning":
        own = control.law_params("selftuning")
        if own.follow == "none":
            return "observer", own.gain, ctrl
        algorithm, ctrl = own.follow, ctrl.law.inner
    gain = control.law_params("estimator").gain if algorithm == "estimator" \
        else 1.0 / control.law_params("observer").time_constant_periods
    return algorithm, gain, ctrl


def true_path(c: dict, lp, ctrl, channels, freq) -> np.ndarray:
    """(F, E, R) what the commands of ``ctrl`` meet on the plant ``lp`` at ``channels``: the path with the
    loop's known delays and the amplifier's lag (no model error)."""
    from davi.control.laws.common.sampled import sampling_factor
    from davi.control.laws.common.secondary_path import channel_response
    from davi.model.actuator import CurrentAmplifier
    k = sampling_factor(freq, ctrl.h, ctrl.m, ctrl.delay)
    known = k * CurrentAmplifier(c["scenario"].actuator, c["scenario"].solver.step_size).lag(freq)
    return -channel_response(lp, channels, freq, lp.B_act) * known[:, None, None]


def model_path(c: dict, model_lp, ctrl, freq) -> np.ndarray:
    """(F, E, R) the controller's Ŝ from its model ``model_lp`` (None: the nominal aircraft): as
    :func:`true_path`, times the model error of ``[fxlms] path_error_*``."""
    from davi.control.laws.common.sampled import sampling_factor
    model_error = ctrl.path_factor(freq) / sampling_factor(freq, ctrl.h, ctrl.m, ctrl.delay)
    return true_path(c, c["lp"] if model_lp is None else model_lp, ctrl, ctrl.channels, freq) * model_error[:, None, None]


def self_tuning_figures(c: dict, lp, ctrl, passive_rms: float, model_lp=None) -> dict:
    """For a self-tuning controller (``ctrl.periods()``), against the sample's own path ``lp``: the
    largest phase error of the model its command used in each period (the followed law's Ŝ while
    following, the identified Ĝ after; ``model_phase_error_deg``, the direct check of the 90°
    criterion), the identified Ĝ's over the run (``identified_phase_error_deg``), and the probe's own
    contribution to the global RMS, relative to the passive global RMS (``probe_global_rms_pct``);
    {} for the other laws."""
    from davi.control.laws.selftuning.controller import SelfTuningController
    from davi.control.robustness_metrics import nonzero_eigs
    if not isinstance(ctrl, SelfTuningController) or not len(ctrl.periods()[0]):
        return {}
    f = c["control"].fxlms
    freq, following, G, probe = ctrl.periods()
    grid = np.linspace(f.band_hz[0], f.band_hz[1], f.band_points)
    at = np.clip(np.rint((freq - grid[0]) / (grid[1] - grid[0])).astype(int), 0, len(grid) - 1)
    used = np.unique(at)
    s_true = dict(zip(used, true_path(c, lp, ctrl, ctrl.channels, grid[used])))
    s_model = dict(zip(used, model_path(c, model_lp, ctrl, grid[used])))

    def phase(s, g):
        lam = nonzero_eigs(s, np.linalg.pinv(g))
        return float(np.degrees(np.abs(np.angle(lam)).max()))
    identified = [phase(s_true[i], g) for i, g in zip(at, G)]
    model = [phase(s_true[i], s_model[i]) if fol else ph for i, fol, ph in zip(at, following, identified)]
    names = list(lp.sensor_names)
    everywhere = [f"{n}:{axis}" for n in names for axis in "xyz"]
    g_all = dict(zip(used, true_path(c, lp, ctrl, everywhere, grid[used])))
    power = [np.sum(np.abs(g_all[i] @ p[0]) ** 2) / (2 * len(names)) for i, p in zip(at, probe)]
    return {"model_phase_error_deg": max(model), "identified_phase_error_deg": max(identified),
            "probe_global_rms_pct": 100.0 * float(np.sqrt(np.mean(power))) / passive_rms}


def sample_path_figures(c: dict, lp, cid: str, ctrl, passive, model_lp=None) -> dict:
    """:func:`path_rates` over the table frequencies inside the bΩ range of the run ``passive``: the
    largest phase error, where, the law's margin there, the band beyond the margin [Hz] and the
    largest growth the averaged loop builds along the run [Np]."""
    f = c["control"].fxlms
    lo, hi = float(np.min(passive.frequency_hz)), float(np.max(passive.frequency_hz))
    grid = np.linspace(f.band_hz[0], f.band_hz[1], f.band_points)
    freq = grid[(grid >= lo - 1e-9) & (grid <= hi + 1e-9)]
    if not len(freq):
        freq = np.array([0.5 * (lo + hi)])
    fig = path_rates(c, lp, cid, ctrl, freq, model_lp)
    i = int(np.argmax(fig["phase_error_deg"]))
    step = freq[1] - freq[0] if len(freq) > 1 else 0.0
    return {"phase_error_deg": float(fig["phase_error_deg"][i]), "at_hz": float(freq[i]),
            "margin_deg": float(fig["margin_deg"][i]),
            "beyond_margin_hz": float(step * np.sum(fig["phase_error_deg"] > fig["margin_deg"])),
            "growth_np": largest_growth(passive.time, passive.frequency_hz, freq, fig["rate_per_s"])}


def _percentiles(values, qs) -> dict:
    v = np.array([x for x in values if x is not None], dtype=float)
    return {f"p{q}": (float(np.percentile(v, q)) if len(v) else None) for q in qs}


def summary(samples: list[dict], controllers) -> dict:
    """The issue's JSON figures per controller over the finished samples. ``diverged_fraction``: the
    runaways (control/robustness_metrics.py: stopped on divergence, or a second at the force limit
    with the global vibration above passive); its parts ``stopped_fraction``,
    ``at_force_limit_fraction`` (a second at the limit), ``worse_than_passive_fraction`` (the run's
    global change > 0) and ``last_second_runaway_fraction`` (the test on the last second alone);
    ``path_phase_error_deg`` {p50, p95, max} of the nominal Ŝ against each aircraft's path,
    ``beyond_margin_fraction`` (phase error beyond the law's margin somewhere in the band:
    ``beyond_margin_hz`` > 0),
    ``growth_np`` {p50, p95, max} (the averaged loop's largest growth along the run) and how the
    runaways, the samples worse than passive, those beyond the margin and those with a growth above
    ``GROWTH_NP`` overlap (counts of samples)."""
    out = {}
    for cid in controllers:
        entries = [s["controllers"][cid] for s in samples]
        parts = [runaway_parts(e) for e in entries]
        frac = {k: (float(np.mean([bool(p[k]) for p in parts])) if parts else None)
                for k in ("diverged", "stopped", "at_force_limit", "worse_than_passive", "last_second")}
        paths = [(p["diverged"], e["path"]) for p, e in zip(parts, entries) if e.get("path")]
        phase, growth = [q["phase_error_deg"] for _, q in paths], [q["growth_np"] for _, q in paths]
        beyond = [q["beyond_margin_hz"] > 0.0 for _, q in paths]
        grows = [q["growth_np"] > GROWTH_NP for _, q in paths]
        worse = [p["worse_than_passive"] for p, e in zip(parts, entries) if e.get("path")]
        runaway = [r for r, _ in paths]
        out[cid] = {"diverged_fraction": frac["diverged"],
                    "global_change_pct": _percentiles([e["global_change_pct"] for e in entries], (5, 50, 95)),
                    "max_force_n": _percentiles([e["max_force_n"] for e in entries], (50, 95)),
                    "stopped_fraction": frac["stopped"], "at_force_limit_fraction": frac["at_force_limit"],
                    "worse_than_passive_fraction": frac["worse_than_passive"],
                    "last_second_runaway_fraction": frac["last_second"],
                    "path_phase_error_deg": _spread(phase), "growth_np": _spread(growth),
                    "beyond_margin_fraction": float(np.mean(beyond)) if beyond else None,
                    "runaways": int(sum(runaway)), "beyond_margin": int(sum(beyond)),
                    "runaways_beyond_margin": int(sum(r and b for r, b in zip(runaway, beyond))),
                    "worse_than_passive": int(sum(worse)),
                    "worse_than_passive_beyond_margin": int(sum(w and b for w, b in zip(worse, beyond))),
                    "growth_above": int(sum(grows)),
                    "runaways_growth_above": int(sum(r and g for r, g in zip(runaway, grows))),
                    "law": entries[0].get("law") if entries else None,
                    "supervisor_interventions": _spread([e.get("supervisor_interventions", 0) for e in entries])}
        for key in ("model_phase_error_deg", "identified_phase_error_deg", "probe_global_rms_pct"):
            values = [e[key] for e in entries if key in e]
            if values:
                out[cid][key] = _spread(values)
    return out


def _spread(values) -> dict:
    return {**_percentiles(values, (50, 95)), "max": float(max(values)) if values else None}


def run_robustness(out: Path, preset="default", params=None, control_file=None, samples=50, seed=0,
                   controllers=("1", "3"), ranges_file=None, scheduler=None, jobs=None, run_options=None,
                   engine="linear", check_projection=0, controller_model="nominal", log=print) -> dict:
    """Draw, run on Dask, write robustness.json and robustness.png into ``out``; returns the JSON dict."""
    import os
    from davi.control.cluster import dask_client
    from davi.control.config import controller_config, controller_sensors, load_control
    from davi.control.runs import check_band, check_sampling
    from davi.control.study import study_scenario
    from davi.model import perturb
    if samples < 1:
        raise ParameterError(f"--samples {samples}: must be >= 1")
    from davi.model.engines import ENGINES, engine_info
    if not engine_info(engine).perturbed_plants:
        able = ", ".join(e.name for e in ENGINES.values() if e.perturbed_plants)
        raise ParameterError(f"robustness --engine {engine}: the perturbed aircraft exist as linearised plants; "
                             f"use --engine {able} (the default: linear)")
    if controller_model not in CONTROLLER_MODELS:
        raise ParameterError(f"--controller-model {controller_model!r}: choose one of {', '.join(CONTROLLER_MODELS)}")
    options = dict(run_options or {})
    if options.get("path_params"):
        raise ParameterError("robustness --path-params: every run uses the nominal aircraft's Ŝ (of --params); "
                             "leave --path-params out")
    control = load_control(control_file, params, options.get("algorithm"))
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
    from davi.control.config import controller_algorithm
    laws = {cid: controller_algorithm(control, cid) for cid in controllers}
    log(f"robustness: {samples} perturbed aircraft x (passive + {', '.join(controllers)}), engine linear, "
        f"law {', '.join(sorted(set(laws.values())))}")
    _context(*args)                      # builds the nominal plant and fills the caches before the tasks
    results, failed = [], []
    with dask_client(scheduler, jobs or os.cpu_count() or 1) as client:
        futures = [client.submit(run_sample, *args, seed, i, tuple(controllers), controller_model, pure=False)
                   for i in range(samples)]
        nominal = client.submit(run_sample, *args, seed, NOMINAL, tuple(controllers), controller_model, pure=False)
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
              "engine": "linear", "algorithm": laws, "controller_model": controller_model,
              "controllers": summary(results, controllers),
              "failed_samples": failed,
              "nominal": {k: v for k, v in nominal.items() if k != "draw"},
              "ranges_file": str(ranges_file or "data/robustness.toml"),
              "wall_time_s": time.perf_counter() - t0, "per_sample": results}
    if check_projection:
        report["projection_check"] = projection_checks(args, results[:check_projection], log)
    return write_report(out, report, log)


def write_report(out: Path, report: dict, log=print) -> dict:
    """robustness.json and robustness.png of ``report`` into ``out``."""
    from davi.control.robustness_figure import robustness_figure
    (out / "robustness.json").write_text(json.dumps(report, indent=1))
    log(f"wrote {out / 'robustness.json'}, {robustness_figure(out / 'robustness.png', report, GROWTH_NP)}")
    return report


def resummarize(out: Path, log=print) -> dict:
    """Recompute the summary and the figure of a saved OUT/robustness.json from its samples (the
    runs are not repeated): after a change of the criteria in control/robustness_metrics.py."""
    report = json.loads((out / "robustness.json").read_text())
    report["controllers"] = summary(report["per_sample"], list(report["controllers"]))
    return write_report(out, report, log)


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
