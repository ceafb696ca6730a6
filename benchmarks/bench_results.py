"""Result-file benchmark: size of a 10 s sweep run stored compact and full, the time to write and read
each, and the study figures (zone RMS, Tables 5-6) from both (they must be equal), on one preset.

    python benchmarks/bench_results.py [--preset default|coarse] [--controller 6] [--duration 10]

Controller 6 (every accelerometer as an error channel) gives the largest result of the study.
Numbers go in the issue notes; nothing here is asserted.
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--preset", default="default", choices=("default", "coarse"))
    ap.add_argument("--controller", default="6", help="controller id or passive (default: 6)")
    ap.add_argument("--duration", type=float, default=10.0, help="sweep duration [s] (default: 10)")
    a = ap.parse_args()
    from davi.control.config import load_control
    from davi.control.metrics import actuator_figures, zone_points, zone_rms
    from davi.control.runs import RunSpec, make_controller, scenario_for
    from davi.model.build import build
    from davi.model.linear import linearize
    from davi.model.results import SimulationResult
    from davi.model.simulate import simulate
    cid = None if a.controller == "passive" else a.controller
    spec = RunSpec("bench", cid, "", a.preset, case="sweep", duration=a.duration)
    scenario, control = scenario_for(spec), load_control()
    plant = build(scenario, log=lambda m: None)
    controller = make_controller(linearize(plant), scenario, control, cid) if cid else None
    t = time.perf_counter()
    res = simulate(plant, controller, label="bench", progress=False)
    t_sim = time.perf_counter() - t
    zones = zone_points(control.zones, res.sensor_names)
    out = {"preset": a.preset, "controller": a.controller, "duration_s": a.duration, "simulate_s": t_sim,
           "n_coordinates": res.q.shape[1], "steps": len(res.time)}
    with tempfile.TemporaryDirectory() as tmp:
        figures = {}
        for store in ("compact", "full"):
            t = time.perf_counter()
            path = res.save(Path(tmp) / store, store=store)
            t_write = time.perf_counter() - t
            t = time.perf_counter()
            back = SimulationResult.load(path)
            t_read = time.perf_counter() - t
            figures[store] = {"zone_rms": zone_rms(back, zones), **actuator_figures(back, scenario.actuator)}
            out[store] = {"bytes": path.stat().st_size, "MB": round(path.stat().st_size / 1e6, 2),
                          "write_s": round(t_write, 2), "read_s": round(t_read, 2), "rows": len(back.time)}
        out["figures_equal"] = figures["compact"] == figures["full"]
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
