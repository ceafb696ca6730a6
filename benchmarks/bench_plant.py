"""Plant benchmark: wall time per simulated second (normal vs AVX2 'fast' Exudyn build), build,
linearisation and eigen-analysis times, and the step-size accuracy at 19 Hz and at the 17 Hz notch.

    python benchmarks/bench_plant.py [--preset default|coarse] [--duration 2] [--steps 0.001,0.0005]
                                     [--freqs 17,19] [--builds normal,fast] [--load-factors 1]

Each timing runs in a fresh process (a process holds one Exudyn build). Numbers go in the
issue notes; nothing here is asserted.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

CHILD = r"""
import dataclasses, json, sys, time
from davi.model.params import load_scenario
preset, fast, step, freq, duration = sys.argv[1], sys.argv[2] == "1", float(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5])
s = load_scenario(preset, load_factor=float(sys.argv[6]))
s = dataclasses.replace(s, solver=dataclasses.replace(s.solver, fast_module=fast, step_size=step))
t = time.perf_counter()
from davi.model.build import build
from davi.model.linear import linearize
from davi.model.modes import eigen
from davi.model.checks import linear_vs_nonlinear
from davi.model.exu import is_fast
plant = build(s, log=lambda m: None); t_build = time.perf_counter() - t
t = time.perf_counter(); lp = linearize(plant); t_lin = time.perf_counter() - t
t = time.perf_counter(); eigen(lp); t_eig = time.perf_counter() - t
r = linear_vs_nonlinear(plant, lp, ["pilot_seat", "deck_3", "frame6_right", "fitting_FR", "tail_rotor"],
                        freq_hz=freq, duration=duration, window=min(1.5, duration / 2))
print(json.dumps({"build_s": t_build, "linearize_s": t_lin, "eigen_s": t_eig, "n": lp.n,
                  "fast": is_fast(plant.exu), "wall_s": r["wall_time_s"], "duration_s": duration,
                  "steps": round(duration / step), "amp_err": r["max_amplitude_rel_error"],
                  "phase_err_deg": r["max_phase_error_deg"]}))
"""


def child(preset, fast, step, freq, duration, load_factor) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "EXUDYN_MODULE"}
    out = subprocess.run([sys.executable, "-c", CHILD, preset, "1" if fast else "0", str(step), str(freq),
                          str(duration), str(load_factor)], capture_output=True, text=True, env=env, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--preset", default="default")
    ap.add_argument("--duration", type=float, default=4.0)
    ap.add_argument("--steps", default="0.001,0.0005")
    ap.add_argument("--freqs", default="17,19", help="tone frequencies [Hz] (2bΩ: e.g. 28,34,40)")
    ap.add_argument("--builds", default="normal,fast")
    ap.add_argument("--load-factors", default="1", help="flight load factors, e.g. 0,1 (real-time ratio loaded vs not)")
    a = ap.parse_args()
    steps = [float(x) for x in a.steps.split(",")]
    print(f"preset {a.preset}, passive tone runs of {a.duration} s (1 s fade-in), fit over the last 1.5 s")
    print(f"{'n':>4s} {'build':>6s} {'h [ms]':>7s} {'f [Hz]':>7s} {'wall/sim s':>11s} {'ms/step':>8s} {'amp err %':>10s} "
          f"{'phase err deg':>14s} {'build s':>8s} {'lin s':>6s} {'eig s':>6s}")
    for n in (float(x) for x in a.load_factors.split(",")):
        for fast in [b == "fast" for b in a.builds.split(",")]:
            for step in steps:
                for freq in [float(x) for x in a.freqs.split(",")]:
                    r = child(a.preset, fast, step, freq, a.duration, n)
                    print(f"{n:4.1f} {'fast' if r['fast'] else 'normal':>6s} {1e3 * step:7.2f} {freq:7.1f} "
                          f"{r['wall_s'] / r['duration_s']:11.2f} {1e3 * r['wall_s'] / r['steps']:8.3f} "
                          f"{100 * r['amp_err']:10.3f} {r['phase_err_deg']:14.3f} {r['build_s']:8.2f} "
                          f"{r['linearize_s']:6.2f} {r['eigen_s']:6.3f}", flush=True)


if __name__ == "__main__":
    main()
