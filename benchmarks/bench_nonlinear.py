"""Where the linear engine fails (issue 8): a flight case run by both engines, the steady state at bΩ
fitted at a few accelerometers: amplitude ratio and phase difference (Exudyn against linear), and the
2bΩ distortion |A(2bΩ)| / |A(bΩ)| of each; the stop contacts and warnings of each run; and the Exudyn
run again at half the step (the stop contact's step-size check).

    python benchmarks/bench_nonlinear.py [--preset coarse|default] [--case data/cases/pullup_stops.toml]
        [--duration 3] [--window 1] [--half-step] [--controller ID]

With ``--controller`` (switched on at 0.5 s) and ``--case data/cases/low_supply.toml`` it shows the other
side: the amplifier's saturation is in the step logic both engines share, so there they agree.

Numbers go in the issue notes; nothing here is asserted.
"""
from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

SENSORS = ("pilot_seat", "copilot_seat", "deck_1", "deck_4", "fitting_RR")


def harmonics(res, name: str, f: float, window: float) -> tuple[complex, complex]:
    """Complex amplitudes of the vertical acceleration at f and 2f over the last ``window`` seconds."""
    i = list(res.sensor_names).index(name)
    t, y = res.time, res.sensor_acc[:, i, 2]
    keep = t >= t[-1] - window
    t, y = t[keep], y[keep]
    w = 2 * np.pi * f
    basis = np.column_stack([np.cos(w * t), -np.sin(w * t), np.cos(2 * w * t), -np.sin(2 * w * t), np.ones_like(t)])
    c, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return c[0] + 1j * c[1], c[2] + 1j * c[3]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--preset", default="coarse")
    ap.add_argument("--case", default="data/cases/pullup_stops.toml")
    ap.add_argument("--duration", type=float, default=3.0)
    ap.add_argument("--window", type=float, default=1.0)
    ap.add_argument("--half-step", action="store_true", help="also run Exudyn at half the step size")
    ap.add_argument("--controller", default=None, help="a controller id of data/control.toml (default: passive)")
    a = ap.parse_args()
    from davi.model.build import build
    from davi.model.params import load_scenario
    from davi.model.simulate import simulate
    s = load_scenario(a.preset, a.case)
    s = dataclasses.replace(s, solver=dataclasses.replace(s.solver, progress=False))
    plant = build(s, log=lambda m: None)
    f = s.rotor_load.tone_hz
    runs, lp = {}, None
    if a.controller is not None:
        from davi.control.config import load_control
        from davi.control.runs import make_controller
        from davi.model.linear import linearize
        lp, control = linearize(plant), load_control()
    for label, engine, h in (("exudyn", "exudyn", s.solver.step_size), ("linear", "linear", s.solver.step_size)) + \
            ((("exudyn h/2", "exudyn", 0.5 * s.solver.step_size),) if a.half_step else ()):
        p = dataclasses.replace(plant, scenario=dataclasses.replace(s, solver=dataclasses.replace(s.solver, step_size=h)))
        t0 = time.process_time()
        ctrl = None if lp is None else make_controller(lp, p.scenario, control, a.controller, switch_on=0.5)
        res = simulate(p, ctrl, duration=a.duration, engine=engine, label=label)
        runs[label] = res
        sat = ", ".join(f"{k} {100 * v:.1f}" for k, v in res.meta["saturation_fraction"].items())
        print(f"{label}: {time.process_time() - t0:.1f} CPU s, saturation [%] {sat}, stop hits {res.meta.get('stop_hits')}, "
              f"peak travel [mm] {{{', '.join(f'{k}: {1e3 * v:.2f}' for k, v in res.meta.get('peak_stroke_m', {}).items())}}}")
        for w in res.meta.get("warnings", []):
            print(f"   warning: {w}")
    print(f"\ncase {a.case}, preset {a.preset}, bΩ = {f:g} Hz, fit over the last {a.window:g} s of {a.duration:g} s")
    print(f"{'sensor':>14s} {'|A| lin':>9s} {'|A| exu':>9s} {'ratio':>7s} {'dphase':>8s} {'2bΩ/bΩ lin':>11s} "
          f"{'2bΩ/bΩ exu':>11s}" + (f" {'h/2 ratio':>9s} {'h/2 dph':>8s}" if a.half_step else ""))
    for name in SENSORS:
        if name not in runs["linear"].sensor_names:
            continue
        lin1, lin2 = harmonics(runs["linear"], name, f, a.window)
        exu1, exu2 = harmonics(runs["exudyn"], name, f, a.window)
        row = (f"{name:>14s} {abs(lin1):9.4f} {abs(exu1):9.4f} {abs(exu1) / abs(lin1):7.3f} "
               f"{np.degrees(np.angle(exu1 / lin1)):+8.2f} {abs(lin2) / abs(lin1):11.4f} {abs(exu2) / abs(exu1):11.4f}")
        if a.half_step:
            half1, _ = harmonics(runs["exudyn h/2"], name, f, a.window)
            row += f" {abs(half1) / abs(exu1):9.4f} {np.degrees(np.angle(half1 / exu1)):+8.2f}"
        print(row)


if __name__ == "__main__":
    main()
