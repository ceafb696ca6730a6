"""Where the linear study's time goes: each part of ``davi-simulate study --engine linear`` timed alone.

    python benchmarks/bench_study_costs.py [--preset default] [--jobs 2] [--repeats 3] [--out DIR]

Runs the whole command once (wall and CPU time, every process included), then times its parts one
by one in this process, CPU and wall, best of ``--repeats``: the interpreter and the CLI's imports
(a subprocess), the work done before the workers start (imports, linear model, engine, a secondary
path), the local cluster's start and close with a trivial task, each run task (warm, as in a
forked worker), each bound task, the tables, and the figures (set-up, the RMS maps in one go and
in their two steps: the frame rendered while the runs compute, the skins blitted at the end; the
time histories). It prints the whole command's own ``timing_s`` too (its total minus its runs:
what the command adds to the tasks). The sum of the CPU times over the cores is the wall time the study cannot go below
on this machine with this code; the command's own wall time shows what scheduling and the other
processes on the machine add. Compare within one invocation: the machine may be shared.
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


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _command(args: list[str]) -> tuple[float, float]:
    """(wall, CPU) [s] of a subprocess, its own children included."""
    cpu0, t0 = _children_cpu(), time.perf_counter()
    proc = subprocess.run(args, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"{args[:3]} failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    return time.perf_counter() - t0, _children_cpu() - cpu0


def _best(repeats: int, work) -> tuple[float, float]:
    """(wall, CPU) [s] of ``work()`` in this process and the child processes it waited for (the local
    cluster's workers), best of ``repeats`` (CPU and wall each)."""
    walls, cpus = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time() + _children_cpu()
        work()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() + _children_cpu() - c0)
    return min(walls), min(cpus)


def costs(preset: str, jobs: int, repeats: int, out: Path) -> dict:
    exe = Path(sys.executable)
    rows = {"whole command": _command([str(exe.with_name("davi-simulate")), "study", "--preset", preset,
                                       "--engine", "linear", "--jobs", str(jobs), "--out", str(out)]),
            "interpreter + CLI imports": _command([str(exe), "-c", "import davi.control.cli"])}
    from davi.control.config import CONTROLLER_IDS, load_control
    from davi.control.study import bound_entry, load_results, study_scenario, tables, warm_tasks
    scenario, control = study_scenario(preset), load_control(None)
    rows["before the workers (warm_tasks, first call)"] = _best(1, lambda: warm_tasks(scenario, "linear", control,
                                                                                     CONTROLLER_IDS))
    from davi.control.cluster import dask_client

    def cluster():
        with dask_client(None, jobs) as client:
            client.submit(int, 1, pure=False).result()
    rows[f"local cluster of {jobs}: start, a trivial task, close"] = _best(repeats, cluster)
    from davi.control.runs import RunSpec, run_one
    study = json.loads((out / "study.json").read_text())
    labels = ["passive"] + [f"controller_{c}" for c in CONTROLLER_IDS]
    for label in labels:
        cid = None if label == "passive" else label.removeprefix("controller_")
        spec = RunSpec(label, cid, str(out / "bench_costs.npz"), preset, progress=False, engine="linear")
        rows[f"run task {label}"] = _best(repeats, lambda spec=spec: run_one(spec))
    for cid in CONTROLLER_IDS:
        rows[f"bound task {cid}"] = _best(repeats, lambda cid=cid: bound_entry(preset, None, None, None, None, cid))
    infos = [{"label": lab, "path": str(out / f"{lab}.npz"), "status": "completed", "wall_time_s": 0.0}
             for lab in labels]
    bounds = {cid: bound_entry(preset, None, None, None, None, cid) for cid in CONTROLLER_IDS}
    rows["tables (results read + metrics)"] = _best(repeats, lambda: tables(out, infos, scenario, bounds, None,
                                                                            lambda m: None, load_results(infos)))
    from davi.control import study_report
    from davi.control.study import complete_entries
    from davi.control.study_figures import rms_maps
    from davi.control.time_histories import time_histories
    results, shown = load_results(infos), complete_entries(study)
    rows["figures: set-up (matplotlib, scene, skins; while the runs compute)"] = _best(
        1, lambda: study_report.prepare_figures(preset))
    scene = study_report._scene(preset)
    rows["figures: RMS maps"] = _best(repeats, lambda: rms_maps(out, shown, scene, results))
    rows["figures: time histories"] = _best(repeats, lambda: time_histories(out, shown, results))
    return {k: {"wall_s": w, "cpu_s": c} for k, (w, c) in rows.items()}, study["timing_s"]


def print_costs(rows: dict, jobs: int, timing: dict) -> None:
    print(f"{'part':64s} {'wall [s]':>9s} {'CPU [s]':>9s}")
    for k, v in rows.items():
        print(f"{k:64s} {v['wall_s']:9.3f} {v['cpu_s']:9.3f}")
    wall, cpu = timing["wall"], timing["cpu"]
    print("\nthe whole command's study.json timing_s [s]:")
    print("  wall: " + ", ".join(f"{k} {v:.2f}" for k, v in wall.items()))
    print("  cpu:  " + ", ".join(f"{k} {v:.2f}" for k, v in cpu.items()))
    print(f"  total minus runs: {wall['total'] - wall['runs']:.2f} s wall, {cpu['total'] - cpu['runs']:.2f} s CPU "
          "(this process)")
    parts = {k: v["cpu_s"] for k, v in rows.items() if k != "whole command"}
    tasks = sum(v for k, v in parts.items() if k.startswith(("run task", "bound task")))
    total = sum(parts.values())
    cores = min(jobs, os.cpu_count() or 1)
    print(f"\nCPU of the parts: {total:.2f} s, of which the run and bound tasks {tasks:.2f} s; over {cores} core(s): "
          f"at least {total / cores:.2f} s wall")
    whole = rows["whole command"]
    print(f"the whole command: {whole['wall_s']:.2f} s wall, {whole['cpu_s']:.2f} s CPU")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--preset", default="default")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default="results/bench_study_costs")
    ap.add_argument("--json", help="write the numbers here")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows, timing = costs(a.preset, a.jobs, a.repeats, out)
    print_costs(rows, a.jobs, timing)
    if a.json:
        Path(a.json).write_text(json.dumps({"parts": rows, "timing_s": timing}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
