"""Cost of the controller in the Exudyn time loop: passive vs FXLMS-controlled runs, one process.

Run: ``python benchmarks/bench_loop.py [--preset coarse|default] [--duration D] [--repeats N]``.

For a 17 Hz tone and the 15 -> 19 Hz sweep (both D s long, the load case's 0.3 s fade-in) it
times, on the same built plant: a passive run, a run whose controller only reads its channels
and returns zero forces (hook + sensor-read cost), and controller 1 (cockpit seats, FXLMS with
the table Ŝ) switched on from t = 0. Wall time is Exudyn's ``SolveDynamic`` (``meta.wall_time_s``);
the best of ``--repeats`` alternated repeats is kept (least disturbed by other load). Goal: the
FXLMS run costs at most 1.15 x the passive one. Real-time factor = wall time / simulated time
(> 1: slower than real time). "Newton/step" is Exudyn's Newton iteration count per step: the cost
per step follows it, so a ratio is only a hook cost when the counts agree.

Every run starts from the same state: ``simulate`` resets the actuator loads but not the hub load,
which Exudyn uses for the initial accelerations, so a run after another starts with the previous
run's final hub load (an 8 kN kick after a 17 Hz run of whole periods, 35 % more Newton iterations
on the coarse plant). ``reset_hub_load`` clears it before each timed run.
"""
from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from davi.model.step_logic import ControllerBase


class ReadOnly(ControllerBase):
    """Reads the same channels as the FXLMS controller, commands nothing."""

    def __init__(self, channels):
        self.channels = list(channels)
        self.zero = np.zeros(4)

    def update(self, t, phase, frequency_hz, signals):
        return self.zero


def load_case(plant, case: str, duration: float):
    s = plant.scenario
    load = dataclasses.replace(s.rotor_load, case=case, tone_hz=17.0, sweep_start_hz=15.0, sweep_end_hz=19.0,
                               duration=duration, ramp_time=min(0.3, 0.5 * duration))
    return dataclasses.replace(plant, scenario=dataclasses.replace(s, rotor_load=load))


def reset_hub_load(plant) -> None:
    """Hub load parameters back to zero, the value of the fade-in at t = 0 (see the module docstring)."""
    plant.mbs.SetLoadParameter(plant.hub_force, "loadVector", [0.0, 0.0, 0.0])
    plant.mbs.SetLoadParameter(plant.hub_torque, "loadVector", [0.0, 0.0, 0.0])


def timed(plant, controller, duration: float, label: str) -> tuple[float, int]:
    """(wall time of SolveDynamic [s], Newton iterations) of one run."""
    from davi.model.simulate import simulate
    reset_hub_load(plant)
    res = simulate(plant, controller, duration=duration, label=label, progress=False)
    return res.meta["wall_time_s"], int(plant.mbs.sys["dynamicSolver"].it.newtonStepsCount)


def bench_case(plant, lp, control, case: str, duration: float, repeats: int, controller_id: str) -> dict:
    from davi.control.runs import make_controller
    p = load_case(plant, case, duration)
    best = {"passive": (np.inf, 0), "read-only hook": (np.inf, 0), f"FXLMS controller {controller_id}": (np.inf, 0)}
    for _ in range(repeats):
        fx = make_controller(lp, p.scenario, control, controller_id, switch_on=0.0)   # fresh weights
        runs = (("passive", None), ("read-only hook", ReadOnly(fx.channels)),
                (f"FXLMS controller {controller_id}", fx))
        for name, ctrl in runs:
            best[name] = min(best[name], timed(p, ctrl, duration, name))
    return best


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="coarse", choices=["coarse", "default"])
    ap.add_argument("--duration", type=float, default=3.0, help="simulated time per run [s] (default 3)")
    ap.add_argument("--repeats", type=int, default=2, help="alternated repeats, best kept (default 2)")
    ap.add_argument("--controller", default="1", help="controller 1-6 (default 1)")
    a = ap.parse_args(argv)
    from davi.control.config import load_control
    from davi.model.build import build
    from davi.model.exu import is_fast
    from davi.model.linear import linearize
    from davi.model.params import load_scenario
    t0 = time.perf_counter()
    plant = build(load_scenario(a.preset), log=lambda m: None)
    lp = linearize(plant)
    control = load_control()
    h = plant.scenario.solver.step_size
    steps = int(round(a.duration / h))
    print(f"preset {a.preset}: {lp.n} coordinates, h = {h * 1e3:g} ms, {steps} steps per run, "
          f"exudyn {'fast' if is_fast(plant.exu) else 'normal'} build; plant ready in {time.perf_counter() - t0:.1f} s")
    print(f"{'case':6s} {'run':22s} {'wall [s]':>9s} {'ms/step':>8s} {'x real time':>11s} {'vs passive':>10s} "
          f"{'Newton/step':>11s} {'ms/Newton':>9s}")
    worst = 0.0
    for case in ("tone", "sweep"):
        best = bench_case(plant, lp, control, case, a.duration, a.repeats, a.controller)
        base = best["passive"][0]
        for name, (wall, newton) in best.items():
            ratio = wall / base
            if name.startswith("FXLMS"):
                worst = max(worst, ratio)
            print(f"{case:6s} {name:22s} {wall:9.2f} {1e3 * wall / steps:8.3f} {wall / a.duration:11.2f} {ratio:10.3f} "
                  f"{newton / steps:11.2f} {1e3 * wall / newton:9.3f}")
    verdict = "within" if worst <= 1.15 else "OVER"
    print(f"worst FXLMS / passive ratio {worst:.3f}: {verdict} the 1.15 goal")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
