"""Flight-condition benchmark: the static solve's time (cold, from the unloaded reference) and the
notch and isolated-unit anti-resonance against load factor, with their shift per g.

    python benchmarks/bench_flight.py [--preset default|coarse] [--load-factors 0,0.5,1,1.5,2,2.5]

Numbers go in the issue notes; nothing here is asserted.
"""
from __future__ import annotations

import argparse
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--preset", default="default")
    ap.add_argument("--load-factors", default="0,0.5,1,1.5,2,2.5")
    a = ap.parse_args()
    from davi.model.build import build
    from davi.model.equilibrium import solve
    from davi.model.flight_report import static_figures
    from davi.model.params import load_scenario
    rows = []
    print(f"preset {a.preset}")
    print(f"{'n':>4s} {'build s':>8s} {'static s':>9s} {'Newton':>7s} {'trim deg':>9s} {'notch Hz':>9s} "
          f"{'anti-res Hz':>12s} {'strut FR kN':>12s} {'arm FR deg':>11s}")
    for n in (float(x) for x in a.load_factors.split(",")):
        t = time.perf_counter()
        plant = build(load_scenario(a.preset, load_factor=n), log=lambda m: None)
        t_build = time.perf_counter() - t
        cold = (float("nan"), 0)
        if n > 0:      # the same solve again from the unloaded reference (the cached one is not timed)
            sd, cfg = plant.mbs.systemData, plant.exu.ConfigurationType
            zero = np.zeros(sd.ODE2Size()).tolist()
            sd.SetODE2Coordinates(zero, configuration=cfg.Initial)
            sd.SetODE2Coordinates(zero, configuration=cfg.Current)
            eq = solve(plant, log=lambda m: None)
            cold = eq.solve_time_s, eq.iterations
        r = static_figures(plant)
        rows.append(r)
        print(f"{n:4.1f} {t_build:8.2f} {cold[0]:9.2f} {cold[1]:7d} {r['trim_angle_deg']:9.3f} {r['notch_hz']:9.3f} "
              f"{r['antiresonance_hz']:12.4f} {r['strut_axial_force_n']['FR'] / 1e3:12.2f} "
              f"{r['arm_rotation_deg']['FR']:11.3f}", flush=True)
    n = np.array([r["load_factor"] for r in rows])
    for key in ("notch_hz", "antiresonance_hz"):
        y = np.array([r[key] for r in rows])
        slope = np.polyfit(n, y, 1)[0] if len(n) > 1 else float("nan")
        print(f"{key}: linear fit {slope:+.4f} Hz per g over n = {n.min():g}..{n.max():g}"
              + "".join(f"; {n[i]:g} -> {n[i + 1]:g}: {(y[i + 1] - y[i]) / (n[i + 1] - n[i]):+.4f} Hz/g"
                        for i in range(len(n) - 1)))


if __name__ == "__main__":
    main()
