"""Real-time benchmark of the nonlinear plant: speed and accuracy of each configuration in one table.

    python benchmarks/bench_realtime.py --levers --duration 5 --sweep 3     # the lever table of the issue
    python benchmarks/bench_realtime.py [--preset default] [--duration 4] [--sweep 3] \
        --config "baseline:" --config "cc12:fuselage.interface_modes=12" \
        --config "h1ms:solver.step_size=0.001;solver.spectral_radius=0.9"

A configuration is ``label:key=value;key=value`` with ``table.key`` names of data/*.toml (written
to a temporary override file) or ``fxlms.key`` of data/control.toml's [fxlms] table (the controlled
sweep's controller, e.g. ``fxlms.sample_rate_hz=1000.0`` with a 1 ms step). The first
configuration is the reference, or ``--reference FILE.json:LABEL`` names one of an earlier run's.
Each runs in a fresh process and reports:
- the cost per simulated second, wall and CPU time of the process (the machine is shared: CPU time
  is the less disturbed figure; compare ratios within one run), for passive tones at 19 and 17 Hz
  (``--duration`` s, 1 s fade-in, fitted over the last 1.5 s), and for the first ``--sweep`` s of
  the default scenario (the 15 -> 19 Hz sweep) passive and with controller ``--controller``;
- Newton iterations per step;
- accuracy: nonlinear vs its own linear model (integrator + nonlinearity), its linear model vs the
  reference configuration's (the reduction), and nonlinear vs the reference linear model (all of
  it): max amplitude error [%] and phase error [deg] over the sensors, at 19 and 17 Hz; the same
  against the linear engine's run of the same tone ("run" columns: the exact discrete linear plant
  with the same fade-in transient, so a transient still ringing in the fit window cancels);
- Craig-Bampton vs full FE: max free-free frequency error below 40 Hz (cached check).
Nothing is asserted; the numbers go in the issue notes.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import tomllib

import numpy as np

SENSORS = ["pilot_seat", "deck_3", "frame6_right", "fitting_FR", "tail_rotor"]   # as model/checks.py's linear vs nonlinear check

CHILD = r"""
import dataclasses, json, sys, time
import numpy as np
from davi.model.params import load_scenario
preset, overrides, duration, sweep, controller_id = sys.argv[1], sys.argv[2] or None, float(sys.argv[3]), float(sys.argv[4]), sys.argv[5]
sensors, fxlms_overrides = json.loads(sys.argv[6]), json.loads(sys.argv[7])
s = load_scenario(preset, overrides)
t = time.perf_counter()
from davi.model.build import build
from davi.model.linear import linearize
from davi.model.checks import linear_vs_nonlinear, tone_run
from davi.model.craig_bampton import craig_bampton_check
from davi.model.simulate import simulate
plant = build(s, log=lambda m: None); t_build = time.perf_counter() - t
lp = linearize(plant)
cb = craig_bampton_check(plant.reduced, log=lambda m: None)
out = {"n": lp.n, "n_modes": plant.fuselage.n_modes, "build_s": t_build, "cb_max_rel_error": cb["max_rel_error"],
       "h": s.solver.step_size}

def timed(run, sim_s):
    c0, w0 = time.process_time(), time.perf_counter()
    res = run()
    c, w = time.process_time() - c0, time.perf_counter() - w0
    steps = round(sim_s / s.solver.step_size)
    return res, {"wall_per_s": w / sim_s, "cpu_per_s": c / sim_s,
                 "newton_per_step": int(plant.mbs.sys["dynamicSolver"].it.newtonStepsCount) / steps}

def zero_hub():
    plant.mbs.SetLoadParameter(plant.hub_force, "loadVector", [0.0, 0.0, 0.0])
    plant.mbs.SetLoadParameter(plant.hub_torque, "loadVector", [0.0, 0.0, 0.0])

from davi.model.engine_linear import LinearEngine
engine = LinearEngine.for_plant(plant, lp)
for f in (19.0, 17.0):
    zero_hub()
    res, cost = timed(lambda: tone_run(plant, f, duration), duration)
    r = linear_vs_nonlinear(plant, lp, sensors, freq_hz=f, duration=duration, window=1.5, res=res)
    lin = linear_vs_nonlinear(plant, lp, sensors, freq_hz=f, duration=duration, window=1.5,
                              res=tone_run(plant, f, duration, engine="linear", linear_model=engine))
    out[f"tone{f:g}"] = cost | {"nonlinear": r["nonlinear_re_im"], "linear": r["linear_re_im"],
                                "linear_engine": lin["nonlinear_re_im"]}
if sweep > 0:
    from davi.control.config import load_control
    from davi.control.runs import make_controller
    zero_hub()
    _, out["sweep_passive"] = timed(lambda: simulate(plant, None, duration=sweep, progress=False), sweep)
    control = load_control()
    control = dataclasses.replace(control, fxlms=dataclasses.replace(control.fxlms, **fxlms_overrides))
    fx = make_controller(lp, plant.scenario, control, controller_id, switch_on=0.0)
    zero_hub()
    _, out["sweep_controller"] = timed(lambda: simulate(plant, fx, duration=sweep, progress=False), sweep)
print(json.dumps(out, default=lambda o: o.item()))
"""


def split_assignments(assignments: str) -> tuple[dict[str, list[str]], dict]:
    """(plant tables {table: ["key = value", ...]}, control.toml [fxlms] overrides {key: value}) from
    ``table.key=value;...``; keys ``fxlms.*`` go to the controller's table."""
    tables: dict[str, list[str]] = {}
    fxlms: dict = {}
    for item in filter(None, (x.strip() for x in assignments.split(";"))):
        key, value = item.split("=", 1)
        table, name = key.strip().rsplit(".", 1)
        if table == "fxlms":
            fxlms[name] = tomllib.loads(f"v = {value.strip()}")["v"]
        else:
            tables.setdefault(table, []).append(f"{name} = {value.strip()}")
    return tables, fxlms


def write_overrides(tables: dict[str, list[str]]) -> str:
    """A temporary TOML file of the plant tables of :func:`split_assignments`; '' for none."""
    if not tables:
        return ""
    fd, path = tempfile.mkstemp(suffix=".toml", prefix="bench_rt_")
    with os.fdopen(fd, "w") as f:
        f.write("\n".join(f"[{t}]\n" + "\n".join(lines) for t, lines in tables.items()) + "\n")
    return path


def child(preset: str, assignments: str, duration: float, sweep: float, controller: str) -> dict:
    tables, fxlms = split_assignments(assignments)
    path = write_overrides(tables)
    try:
        out = subprocess.run([sys.executable, "-c", CHILD, preset, path, str(duration), str(sweep), controller,
                              json.dumps(SENSORS), json.dumps(fxlms)], capture_output=True, text=True, check=False)
    finally:
        if path:
            os.unlink(path)
    if out.returncode != 0:
        raise RuntimeError(f"configuration {assignments!r} failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def phasors(run: dict, which: str) -> np.ndarray:
    return np.array([complex(*z) for z in run[which]])


def error(measured: np.ndarray, reference: np.ndarray) -> tuple[float, float]:
    """(max amplitude error [%], max phase error [deg]) of ``measured`` against ``reference``."""
    return (100 * float(np.max(np.abs(np.abs(measured) / np.abs(reference) - 1))),
            float(np.max(np.degrees(np.abs(np.angle(measured / reference))))))


def accuracy(run: dict, ref: dict) -> dict:
    out = {}
    for f in ("19", "17"):
        r, r0 = run[f"tone{f}"], ref[f"tone{f}"]
        out[f] = {"nl_vs_own_linear": error(phasors(r, "nonlinear"), phasors(r, "linear")),
                  "nl_vs_own_linear_run": error(phasors(r, "nonlinear"), phasors(r, "linear_engine")),
                  "nl_vs_reference_linear_run": error(phasors(r, "nonlinear"), phasors(r0, "linear_engine")),
                  "linear_vs_reference": error(phasors(r, "linear"), phasors(r0, "linear")),
                  "nl_vs_reference_linear": error(phasors(r, "nonlinear"), phasors(r0, "linear"))}
    return out


def print_table(rows: list[tuple[str, dict, dict]]) -> None:
    print("cost per simulated second [s]: wall (cpu); errors: amplitude % / phase deg, max over "
          f"{', '.join(SENSORS)}; 'run': against the linear engine's run of the same load (its transient too)")
    print(f"{'config':14s} {'n':>4s} {'modes':>5s} {'h ms':>5s} {'tone19':>12s} {'tone17':>12s} {'sweep pass':>12s} "
          f"{'sweep ctrl':>12s} {'Nw/st':>5s} {'NL/own lin 19':>14s} {'NL/own lin 17':>14s} "
          f"{'lin/ref 19':>12s} {'lin/ref 17':>12s} {'NL/ref 19':>12s} {'NL/ref 17':>12s} "
          f"{'NL/run 19':>12s} {'NL/run 17':>12s} {'NL/ref run19':>12s} {'NL/ref run17':>12s} {'CB %':>6s}")

    def cost(c):
        return f"{c['wall_per_s']:5.2f}({c['cpu_per_s']:4.2f})" if c else f"{'-':>12s}"

    def err(e):
        return f"{e[0]:5.2f}/{e[1]:5.2f}"
    cols = [("19", "nl_vs_own_linear", 14), ("17", "nl_vs_own_linear", 14), ("19", "linear_vs_reference", 12),
            ("17", "linear_vs_reference", 12), ("19", "nl_vs_reference_linear", 12),
            ("17", "nl_vs_reference_linear", 12), ("19", "nl_vs_own_linear_run", 12), ("17", "nl_vs_own_linear_run", 12),
            ("19", "nl_vs_reference_linear_run", 12), ("17", "nl_vs_reference_linear_run", 12)]
    for label, run, acc in rows:
        print(f"{label:14s} {run['n']:4d} {run['n_modes']:5d} {1e3 * run['h']:5.2f} {cost(run['tone19'])} "
              f"{cost(run['tone17'])} {cost(run.get('sweep_passive'))} {cost(run.get('sweep_controller'))} "
              f"{run['tone19']['newton_per_step']:5.2f} "
              + " ".join(f"{err(acc[f][k]):>{w}s}" for f, k, w in cols)
              + f" {100 * run['cb_max_rel_error']:6.3f}", flush=True)


PREVIOUS = "solver.step_size=0.0005;solver.spectral_radius=0.8;solver.prewarp_hz=0.0;solver.newton_tolerance=1e-3;" \
           "fxlms.sample_rate_hz=2000.0"
TRAPEZOID = "solver.step_size=0.001;solver.spectral_radius=1.0;fxlms.sample_rate_hz=1000.0"
LEVERS = [                      # --levers: issue 14's table, the first row is the reference
    f"h0.5 rho0.8:{PREVIOUS}",
    "default:",
    f"trapezoid 1ms:{TRAPEZOID};solver.prewarp_hz=0.0;solver.newton_tolerance=3e-3",
    f"warp tol1e-3:{TRAPEZOID};solver.prewarp_hz=17.0;solver.newton_tolerance=1e-3",
    "default cc24:fuselage.interface_modes=24",
    "default cc12:fuselage.interface_modes=12",
    "default 30 fixed:fuselage.n_eigen_modes=30",
]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="default", choices=["coarse", "default"])
    ap.add_argument("--duration", type=float, default=4.0, help="simulated seconds per tone run (default 4)")
    ap.add_argument("--sweep", type=float, default=3.0, help="simulated seconds of the default sweep, 0: none (default 3)")
    ap.add_argument("--controller", default="3", help="controller of the sweep run (default 3)")
    ap.add_argument("--config", action="append", default=None, help="label:table.key=value;... (first: reference)")
    ap.add_argument("--levers", action="store_true", help="the lever table of issue 14 (before any --config): "
                    + "; ".join(c.split(":")[0] for c in LEVERS))
    ap.add_argument("--json", help="write every run's numbers here")
    ap.add_argument("--reference", help="JSON:LABEL: take the reference configuration from an earlier --json file")
    a = ap.parse_args(argv)
    configs = [c.split(":", 1) for c in (LEVERS if a.levers else []) + (a.config or [])] or [["baseline", ""]]
    print(f"preset {a.preset}; tones {a.duration} s, sweep {a.sweep} s, controller {a.controller}; "
          f"shared machine (load average {os.getloadavg()[0]:.1f}): compare ratios within this run")
    rows, runs = [], {}
    reference = None
    if a.reference:
        path, ref_label = a.reference.rsplit(":", 1)
        with open(path) as f:
            reference = json.load(f)["runs"][ref_label]
    for label, assignments in configs:
        run = runs[label] = child(a.preset, assignments, a.duration, a.sweep, a.controller)
        rows.append((label, run, accuracy(run, reference or runs[configs[0][0]])))
        print_table(rows[-1:]) if len(rows) > 1 else print_table(rows)
        if a.json:                 # after every configuration: a long run interrupted keeps what it measured
            with open(a.json, "w") as f:
                json.dump({"configs": dict(configs), "runs": runs,
                           "accuracy": {label: acc for label, _, acc in rows}}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
