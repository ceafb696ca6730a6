"""Secondary-path phase error in the loop: where does the FXLMS stop converging?

    python benchmarks/bench_path_error.py [--preset coarse] [--controller 1] [--tau 16]
                                          [--phases -120,-100,-90,-75,-60,0,60,75,90,100,120] [--duration 7]

A 17 Hz tone (8 kN vertical) with controller ``--controller`` switched on at 1 s, its Ŝ rotated by
each phase error (``[fxlms] path_error_phase_deg``). Reported per run: the bΩ error power of the
last second against the passive one (the second before switch-on) [dB], the largest force [N],
and the verdict (converged: < -10 dB; diverged: above passive or stopped). Beside it the
prediction of the averaged loop with the plant's dynamics (module docstring of davi.control.adapter
and the report): a mode with time constant T_a [s] on a path whose phase falls with frequency at the
rate of a group delay τ_g [s] stays stable for |φ - φ_0| < 90° - (τ_g / T_a) rad, where φ_0 is
nothing for an exact Ŝ; τ_g comes from the phase slope of the dominant eigenvalue of Ŝ(f0)ᴴ S(f).
Nothing here is asserted; the numbers go into the issue note.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math

import numpy as np


def dominant_group_delay(lp, channels, f0=17.0, df=0.01):
    """τ_g [s] of the dominant mode: -d arg(v1ᴴ S(f0)ᴴ S(f) v1) / dω at f0, v1 the top eigenvector."""
    from davi.control.secondary_path import channel_response
    s = [-channel_response(lp, channels, f, lp.B_act)[0] for f in (f0 - df, f0, f0 + df)]
    lam, vec = np.linalg.eigh(s[1].conj().T @ s[1])
    v = vec[:, -1]
    ph = [np.angle(v.conj() @ s[1].conj().T @ x @ v) for x in (s[0], s[2])]
    return -(ph[1] - ph[0]) / (2 * np.pi * 2 * df), lam[::-1] / lam.sum()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--preset", default="coarse")
    ap.add_argument("--controller", default="1")
    ap.add_argument("--tau", type=float, default=16.0)
    ap.add_argument("--phases", default="-120,-100,-90,-75,-60,0,60,75,90,100,120")
    ap.add_argument("--duration", type=float, default=7.0)
    ap.add_argument("--reference", default="tachometer")
    ap.add_argument("--json")
    a = ap.parse_args()
    from davi.control.config import load_control
    from davi.control.runs import make_controller
    from davi.model.build import build
    from davi.model.checks import fit_harmonic
    from davi.model.linear import linearize
    from davi.model.params import load_scenario
    from davi.model.simulate import SimulationError, simulate
    s = load_scenario(a.preset)
    s = dataclasses.replace(s, rotor_load=dataclasses.replace(s.rotor_load, case="tone", tone_hz=17.0,
                                                              duration=a.duration))
    plant = build(s, log=lambda m: None)
    lp = linearize(plant)
    control = load_control()
    on = 1.0
    rows = []
    for phase in [float(x) for x in a.phases.split(",")]:
        f = dataclasses.replace(control.fxlms, path_error_phase_deg=phase, time_constant_periods=a.tau,
                                reference=a.reference)
        ctrl = make_controller(lp, s, dataclasses.replace(control, fxlms=f), a.controller, switch_on=on)
        try:
            res, status = simulate(plant, ctrl, label=f"phase {phase:+g}", progress=False), "completed"
        except SimulationError as exc:
            res, status = exc.partial, "stopped"
        t, e = res.time, res.error_signals
        before = (t >= on - 1.0) & (t < on)
        last = t >= t[-1] - 1.0
        p0 = sum(abs(fit_harmonic(t[before], e[before, i], 17.0)) ** 2 for i in range(e.shape[1]))
        p1 = sum(abs(fit_harmonic(t[last], e[last, i], 17.0)) ** 2 for i in range(e.shape[1]))
        db = 10 * math.log10(p1 / p0)
        fmax = float(np.abs(res.actuator_force).max())
        verdict = "converged" if db < -10 and status == "completed" else (
            "diverged" if db > 0 or status != "completed" else "slow/partial")
        rows.append({"phase_deg": phase, "change_db": db, "max_force_n": fmax, "status": status, "verdict": verdict})
        print(f"phase error {phase:+7.1f} deg: bΩ error {db:+7.2f} dB vs passive, max force {fmax:6.1f} N, "
              f"{status}, {verdict}", flush=True)
    tau_g, modes = dominant_group_delay(lp, ctrl.channels)
    t_a = a.tau / 17.0 / modes[0]            # the dominant mode's time constant [s]
    margin = 90.0 - math.degrees(tau_g / t_a)
    print(f"dominant mode lambda/p = {modes[0]:.2f}, time constant {t_a:.2f} s, path group delay {tau_g:.3f} s: "
          f"predicted stable for |phase error| < {margin:.0f} deg (slow adaptation: 90 deg)")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({"rows": rows, "group_delay_s": tau_g, "mode_fractions": modes.tolist(),
                       "predicted_margin_deg": margin}, fh, indent=1)


if __name__ == "__main__":
    main()
