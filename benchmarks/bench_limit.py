"""The goal figures of the controller at the physical limit in one command.

    python benchmarks/bench_limit.py [--preset default] [--engine linear|exudyn] [--algorithm observer|fxlms]
                                     [--control FILE] [--set KEY=VALUE ...] [--out DIR] [--json PATH]
                                     [--skip sweep,tone,robustness,cost]

- sweep (the study's load case): passive and controllers 1-4 and 6; per controller the global RMS change
  vs passive [%], the peak of max_force_n [N] and worst_window_change_db per zone (goals: controller 3
  <= -70 % at <= 180 N; no window > +3 dB for 1-4 and 6);
- tone: controller 1 switched on at 4 s on a 17 Hz tone, 12 s: time_to_20db_s (goal <= 2.0 s) and
  time_to_20db_raw_s;
- robustness: the same tone with the path errors (±40 deg, ±3 dB) of [fxlms] path_error_phase_deg /
  path_error_gain_db: attenuation of the last second [dB] and time_to_20db_s (None: never).

- cost: µs per controller update() (the plant's per-step call) of controllers 3 and 6 for both algorithms.

``--set`` changes [fxlms] keys of the control file (e.g. ``--set observer_time_constant_periods=16``);
``--algorithm`` is a shorthand for ``--set algorithm="..."``. CPU time per run is printed (a loaded
machine: compare CPU, not wall). Nothing is asserted; the numbers go into the issue note.
"""
from __future__ import annotations

import argparse
import json
import re
import tempfile
import time
from pathlib import Path

import numpy as np

SWEEP_CONTROLLERS = ("1", "2", "3", "4", "6")
PATH_ERRORS = ((40.0, 3.0), (40.0, -3.0), (-40.0, 3.0), (-40.0, -3.0))


def control_file(base: Path, settings: dict, folder: Path, name: str) -> str:
    """A copy of ``base`` with the [fxlms] keys of ``settings`` replaced (each key must be there once)."""
    text = base.read_text()
    for key, value in settings.items():
        text, n = re.subn(rf"^{key} = [^#\n]*", f"{key} = {value}  ", text, flags=re.M)
        if n != 1:
            raise SystemExit(f"--set {key}: the key is not in {base} exactly once")
    path = folder / f"{name}.toml"
    path.write_text(text)
    return str(path)


def run(spec_kwargs: dict):
    from davi.control.runs import RunSpec, run_one
    from davi.model.results import SimulationResult
    t0 = time.process_time()
    info = run_one(RunSpec(progress=False, **spec_kwargs))
    cpu = time.process_time() - t0
    return SimulationResult.load(info["path"]), info, cpu


def update_cost(preset: str, cfile: str, calls: int = 20000) -> dict:
    """µs per controller update() (what the plant calls every step) of controllers 3 and 6, both algorithms,
    17 Hz, random errors: best of 3 repeats."""
    import timeit
    from davi.control.config import load_control
    from davi.control.runs import RunSpec, linear_plant_of, make_controller, scenario_for
    print("\ncost per update() call [µs] (best of 3 x %d calls)" % calls)
    spec = RunSpec("c", "3", "", preset=preset, control_file=cfile, engine="linear")
    scenario = scenario_for(spec)
    _, lp = linear_plant_of(preset, None, scenario.key())
    out = {}
    for algorithm in ("fxlms", "observer", "estimator"):
        text = re.sub(r'^algorithm = "\w+"', f'algorithm = "{algorithm}"', Path(cfile).read_text(), flags=re.M)
        path = Path(cfile).with_name(f"cost_{algorithm}.toml")
        path.write_text(text)
        control = load_control(path)
        for cid in ("3", "6"):
            ctrl = make_controller(lp, scenario, control, cid)
            h, f = scenario.solver.step_size, 17.0
            errs = np.random.default_rng(0).normal(size=(64, len(ctrl.channels))) * 1e-2
            state = {"k": 0}

            def one():
                k = state["k"] = state["k"] + 1
                ctrl.update(k * h, 2 * np.pi * f * k * h, f, errs[k & 63])
            best = min(timeit.repeat(one, number=calls, repeat=3)) / calls * 1e6
            out[f"{algorithm} controller {cid}"] = best
            print(f"  {algorithm:9s} controller {cid} ({len(ctrl.channels):2d} error channels) {best:7.1f}")
    return out


def main(argv=None):
    from davi.control.config import load_control
    from davi.control.metrics import actuator_figures, rms_change_pct, worst_window_change_db, zone_points, zone_rms
    from davi.control.tone import tone_figures
    from davi.model.params import load_scenario
    from davi.model.paths import data_dir
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--preset", default="default")
    ap.add_argument("--engine", default="linear", choices=["linear", "exudyn"])
    ap.add_argument("--algorithm", choices=["estimator", "observer", "fxlms"])
    ap.add_argument("--control", type=Path, default=data_dir() / "control.toml")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--out", type=Path)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--skip", default="")
    a = ap.parse_args(argv)
    settings = dict(s.split("=", 1) for s in a.set)
    if a.algorithm:
        settings["algorithm"] = f'"{a.algorithm}"'
    out = a.out or Path(tempfile.mkdtemp(prefix="bench_limit_"))
    out.mkdir(parents=True, exist_ok=True)
    cfile = control_file(a.control, settings, out, "control")
    control = load_control(cfile)
    print(f"algorithm {control.algorithm}, settings {settings or 'as shipped'}, engine {a.engine}, "
          f"preset {a.preset}, results in {out}")
    skip = set(filter(None, a.skip.split(",")))
    base = dict(preset=a.preset, engine=a.engine)
    report = {"settings": settings, "algorithm": control.algorithm, "engine": a.engine, "preset": a.preset}
    if "sweep" not in skip:
        passive, _, cpu = run(dict(label="passive", controller_id=None, out=str(out / "passive.npz"), **base))
        zones = zone_points(control.zones, passive.sensor_names)
        rms_p = zone_rms(passive, zones)
        print(f"\nsweep (passive {cpu:.1f} s CPU)\n  {'controller':10s} {'global %':>9s} {'max F N':>8s}   "
              f"worst 0.5 s window vs passive [dB]: cockpit cabin global   CPU s")
        report["sweep"] = {}
        for cid in SWEEP_CONTROLLERS:
            res, info, cpu = run(dict(label=f"controller_{cid}", controller_id=cid, out=str(out / f"c{cid}.npz"),
                                      control_file=cfile, **base))
            change = rms_change_pct(zone_rms(res, zones), rms_p)
            fmax = max(actuator_figures(res, load_scenario(a.preset).actuator)["max_force_n"].values())
            worst = worst_window_change_db(res, passive, zones)
            report["sweep"][cid] = {"rms_change_pct": change, "max_force_n": fmax, "worst_window_change_db": worst,
                                    "status": info["status"], "cpu_s": cpu}
            print(f"  {cid:10s} {change['global']:+9.1f} {fmax:8.0f}   "
                  f"{worst['cockpit']:+8.2f} {worst['cabin']:+6.2f} {worst['global']:+6.2f}   {cpu:6.1f}"
                  + ("" if info["status"] == "completed" else f"  [{info['status']}]"))
    tone = dict(controller_id="1", case="tone", tone_hz=17.0, switch_on=4.0, duration=12.0, **base)
    cases = ([("nominal", {})] if "tone" not in skip else []) + (
        [(f"{p:+.0f} deg {g:+.0f} dB", {"path_error_phase_deg": p, "path_error_gain_db": g}) for p, g in PATH_ERRORS]
        if "robustness" not in skip else [])
    if cases:
        print(f"\ntone 17 Hz, controller 1 switched on at 4 s\n  {'path error':16s} {'atten. dB':>10s} "
              f"{'-20 dB bΩ s':>12s} {'-20 dB raw s':>13s}   CPU s")
        report["tone"] = {}
    for name, errors in cases:
        f = control_file(Path(cfile), errors, out, "tone_" + re.sub(r"\W+", "_", name))
        res, info, cpu = run(dict(label="controller_1", out=str(out / f"tone_{len(report['tone'])}.npz"),
                                  control_file=f, **tone))
        figs = tone_figures(res, 4.0)
        report["tone"][name] = {k: figs[k] for k in ("attenuation_db", "time_to_20db_s", "time_to_20db_raw_s")}

        def show(x):
            return f"{x:.2f}" if x is not None else "never"
        print(f"  {name:16s} {float(np.max(figs['attenuation_db'])):+10.1f} {show(figs['time_to_20db_s']):>12s} "
              f"{show(figs['time_to_20db_raw_s']):>13s}   {cpu:6.1f}")
    if "cost" not in skip:
        report["cost_us_per_update"] = update_cost(a.preset, cfile)
    if a.json:
        a.json.write_text(json.dumps(report, indent=1))
        print(f"wrote {a.json}")


if __name__ == "__main__":
    main()
