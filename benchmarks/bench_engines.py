"""Linear vs Exudyn engine: the study (figures side by side, wall times) and the real-time factor.

    python benchmarks/bench_engines.py study [--preset default] [--engines linear,exudyn] [--jobs 2]
    python benchmarks/bench_engines.py realtime [--preset default] [--controller 6] [--duration 10] [--control FILE]
        [--params FILE]

``study`` runs ``davi-simulate study`` as a subprocess per engine (and per --jobs value, e.g.
``--jobs 1,2``) and times the whole command, wall and CPU time (the command and every process it
started: workers included), with the study's own breakdown (study.json ``timing_s``: cluster
start, plant, runs, bounds, tables, figures; the tasks' CPU time). ``--repeats`` runs each
configuration that many times, interleaved, and keeps the fastest.
``realtime`` times one controlled run on the linear engine: the stepping alone (plant and engine
built beforehand), wall and CPU, next to the same run passive and with a controller that commands
nothing (what the control law itself costs is the difference), and ``davi-simulate run`` end to
end. The machine may be shared: compare ratios within one invocation, repeat, report the spread.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from davi.model.step_logic import ControllerBase

ZONES = ("cockpit", "cabin", "global")


def _cli() -> str:
    return str(Path(sys.executable).with_name("davi-simulate"))


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def time_study(preset: str, engine: str, jobs: int, folder: Path) -> dict:
    """One ``davi-simulate study`` command: wall and CPU time [s], its breakdown and its figures."""
    cpu0, start = _children_cpu(), time.perf_counter()
    proc = subprocess.run([_cli(), "study", "--preset", preset, "--engine", engine, "--jobs", str(jobs),
                           "--out", str(folder)], capture_output=True, text=True)
    wall, cpu = time.perf_counter() - start, _children_cpu() - cpu0
    if proc.returncode != 0:
        raise SystemExit(f"{engine} study failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    study = json.loads((folder / "study.json").read_text())
    return {"engine": engine, "jobs": jobs, "command_wall_s": wall, "command_cpu_s": cpu,
            "timing_s": study.get("timing_s", {}),
            "run_wall_s": {k: v["wall_time_s"] for k, v in study["controllers"].items()},
            "rms_change_pct": {k: v["rms_change_pct"] for k, v in study["controllers"].items() if k != "passive"}}


def compile_sources() -> None:
    """Byte-compile davi's sources first, as Python does on a first run where it may write its cache:
    with PYTHONDONTWRITEBYTECODE set (e.g. in a container) every command would compile what it
    imports anew, a tenth of a second of a linear study's start that is no part of the study."""
    import compileall
    import importlib
    for name in ("davi.model", "davi.control", "davi.viewer"):
        compileall.compile_dir(Path(importlib.import_module(name).__file__).parent, quiet=1)


def bench_study(preset: str, engines: list[str], jobs: list[int], out: Path, repeats: int = 1) -> dict:
    compile_sources()
    rows = {}
    for rep in range(repeats):
        for engine in engines:
            for n in jobs:
                key = f"{engine}-{n}"
                row = time_study(preset, engine, n, out / key)
                print(f"{engine:7s} jobs {n}: {row['command_wall_s']:7.1f} s wall, {row['command_cpu_s']:7.1f} s CPU "
                      "for the whole command", flush=True)
                for clock, values in row["timing_s"].items():
                    print(f"    {clock:4s}: " + ", ".join(f"{k} {v:.2f}" for k, v in values.items()), flush=True)
                wall = row["timing_s"].get("wall", {})
                if "runs" in wall:          # what the command adds to its tasks: start-up, cluster, tables, figures
                    print(f"    the command beyond its runs: {row['command_wall_s'] - wall['runs']:.2f} s wall "
                          f"(whole command minus the runs' phase)", flush=True)
                if key not in rows or row["command_wall_s"] < rows[key]["command_wall_s"]:
                    rows[key] = row
    return rows


def print_study(rows: dict) -> None:
    keys = list(rows)
    first = rows[keys[0]]["rms_change_pct"]
    print("\nRMS change vs passive [%] per zone (cockpit / cabin / global)")
    print(f"{'controller':>10s}" + "".join(f"{k:>26s}" for k in keys))
    for cid in first:
        cells = "".join("   " + " / ".join(f"{rows[k]['rms_change_pct'][cid][z]:+6.1f}" for z in ZONES) for k in keys)
        print(f"{cid:>10s}{cells}")
    print("\nthe whole command [s]: " + ", ".join(
        f"{k} {rows[k]['command_wall_s']:.1f} wall / {rows[k]['command_cpu_s']:.1f} CPU" for k in keys))
    lin = [k for k in keys if rows[k]["engine"] == "linear"]
    exu = [k for k in keys if rows[k]["engine"] == "exudyn"]
    if lin and exu:
        for what in ("wall", "cpu"):
            col = f"command_{what}_s"
            ratios = ", ".join(f"{rows[f'exudyn-{n}'][col] / rows[f'linear-{n}'][col]:.1f} x with {n} worker(s)"
                               for n in sorted({rows[k]['jobs'] for k in keys})
                               if f"exudyn-{n}" in rows and f"linear-{n}" in rows)
            best = min(rows[k][col] for k in exu) / min(rows[k][col] for k in lin)
            print(f"speed-up of the linear engine on the whole study, {what} time: {ratios}; best vs best {best:.1f} x")
        diff = max(abs(rows[a]["rms_change_pct"][c][z] - rows[b]["rms_change_pct"][c][z])
                   for a in lin for b in exu for c in rows[a]["rms_change_pct"] for z in ZONES)
        print(f"largest difference of a figure between the engines: {diff:.2f} points")


class _ZeroController(ControllerBase):
    """Reads the channels, commands nothing: the loop's cost without a control law."""

    def __init__(self, channels):
        self.channels, self.zero = list(channels), np.zeros(4)

    def update(self, t, phase, frequency_hz, signals):
        return self.zero


def _best_of(repeats: int, run) -> tuple[list[float], list[float], object]:
    walls, cpus, res = [], [], None
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        res = run()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return walls, cpus, res


def bench_realtime(preset: str, controller: str, duration: float, repeats: int, out: Path,
                   control_file: str | None = None, params: str | None = None) -> dict:
    """One controlled run of ``duration`` on the linear engine, plant and engine built beforehand: its
    wall and CPU time (best of ``repeats``), next to the same run passive (the engine's bulk work)
    and with a controller that commands nothing (the loop without a control law); then
    ``davi-simulate run`` end to end."""
    from davi.control.config import load_control
    from davi.control.runs import RunSpec, make_controller, plant_for, scenario_for
    from davi.model.simulate import simulate
    spec = RunSpec("bench", controller, str(out / "bench.npz"), preset, case="sweep", duration=duration,
                   progress=False, engine="linear", control_file=control_file, params=params)
    scenario = scenario_for(spec)
    t0 = time.perf_counter()
    plant, lp, engine = plant_for(spec, scenario)
    setup = time.perf_counter() - t0
    control = load_control(control_file, params)

    from davi.control.runs import run_faults
    from davi.model.run_meta import plant_view
    faults = run_faults(spec, scenario, plant_view(plant)[0])      # the default measurement noise

    def run(ctrl):
        return lambda: simulate(plant, ctrl() if ctrl else None, label="bench", progress=False, engine="linear",
                                linear_model=engine, faults=faults)

    walls, cpus, res = _best_of(repeats, run(lambda: make_controller(lp, scenario, control, controller)))
    channels = make_controller(lp, scenario, control, controller).channels
    parts = {"passive": _best_of(repeats, run(None)),
             "zero controller": _best_of(repeats, run(lambda: _ZeroController(channels)))}
    t0 = time.perf_counter()
    cmd = [_cli(), "run", "--preset", preset, "--engine", "linear", "--controller", controller, "--case", "sweep",
           "--out", str(out / "run")] + (["--control", control_file] if control_file else []) \
        + (["--params", params] if params else [])
    proc = subprocess.run(cmd, capture_output=True, text=True)
    command = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"run failed:\n{proc.stderr[-3000:]}")
    best, best_cpu = min(walls), min(cpus)
    r = {"preset": preset, "controller": controller, "control_file": control_file, "duration_s": duration,
         "stepping_wall_s": walls, "stepping_cpu_s": cpus, "real_time_factor": duration / best,
         "real_time_factor_cpu": duration / best_cpu, "setup_wall_s": setup,
         "parts_cpu_s": {k: min(v[1]) for k, v in parts.items()}, "run_command_wall_s": command,
         "run_command_real_time_factor": duration / command, "status": res.meta["status"]}
    print(f"linear engine, controller {controller}, {duration:g} s ({preset}): stepping {best:.3f} s wall "
          f"(best of {repeats}: {', '.join(f'{w:.3f}' for w in walls)}) = {duration / best:.1f} x real time; "
          f"CPU {best_cpu:.3f} s = {duration / best_cpu:.1f} x real time")
    print("  same run, CPU [s]: " + ", ".join(f"{k} {v:.3f}" for k, v in r["parts_cpu_s"].items())
          + f", with the controller {best_cpu:.3f} (the controller's own share: "
          f"{best_cpu - r['parts_cpu_s']['zero controller']:.3f})")
    print(f"  plant + engine setup {setup:.2f} s; `davi-simulate run` end to end {command:.1f} s "
          f"= {duration / command:.1f} x real time")
    return r


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    st = sub.add_parser("study")
    st.add_argument("--preset", default="default")
    st.add_argument("--engines", default="linear,exudyn")
    st.add_argument("--jobs", default=str(os.cpu_count() or 1), help="comma-separated worker counts")
    st.add_argument("--repeats", type=int, default=1, help="runs of each configuration (the fastest is kept)")
    rt = sub.add_parser("realtime")
    rt.add_argument("--preset", default="default")
    rt.add_argument("--controller", default="6")
    rt.add_argument("--duration", type=float, default=10.0)
    rt.add_argument("--repeats", type=int, default=3)
    rt.add_argument("--control", help="control TOML (default data/control.toml), e.g. to pick [fxlms] algorithm")
    rt.add_argument("--params", help="plant TOML of the run, e.g. [noise] without noise or [[faults]]")
    for p in (st, rt):
        p.add_argument("--out", default="results/bench_engines")
        p.add_argument("--json", help="write the numbers here")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    if a.cmd == "study":
        rows = bench_study(a.preset, a.engines.split(","), [int(x) for x in a.jobs.split(",")], out, a.repeats)
        print_study(rows)
        result = {"study": rows}
    else:
        result = {"realtime": bench_realtime(a.preset, a.controller, a.duration, a.repeats, out, a.control, a.params)}
    if a.json:
        Path(a.json).write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
