"""Secondary-path phase error in the loop: where does the FXLMS stop converging?

    python benchmarks/bench_path_error.py [--preset coarse] [--controller 1] [--tau 16]
                                          [--phases -120,-100,-90,-75,-60,0,60,75,90,100,120] [--duration 7]

A 17 Hz tone (8 kN vertical) with controller ``--controller`` switched on at 1 s, its Ŝ rotated by
each phase error (``[fxlms] path_error_phase_deg``). Reported per run: the bΩ error power of the
last second against the passive one (the second before switch-on) [dB], the largest force [N],
and the verdict (converged: < -10 dB; diverged: above passive or stopped). Beside it the
prediction of the averaged loop with the plant's dynamics (:func:`averaged_loop_margins`).
Nothing here is asserted; the numbers go into the issue note.
"""
from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import math

import numpy as np


def averaged_loop_margins(lp, channels, tau_periods, f0=17.0, span=3.0, n=6001):
    """Phase errors [deg] at which the averaged loop with the plant's dynamics becomes unstable.

    Normalised FXLMS at tau periods: dY/dt = -k Ŝ(f0)ᴴ [S(f0 + s/(2πj)) Y] + ..., k = f0 / (tau p), p =
    ||S(f0)||_F². With Ŝ = e^{jφ} S, a root s = jν sits on the axis where k e^{-jφ} λ_i(ν) = -jν for an
    eigenvalue λ_i(ν) of A(ν) = S(f0)ᴴ S(f0 + ν/2π): |k λ_i(ν)| = |ν| fixes ν, then φ = arg(k λ_i) -
    arg(-jν). Returns (the smallest positive, the largest negative) such φ. Slow adaptation (k -> 0)
    gives ±90 deg; the lightly damped modes near f0 make S's phase turn within the adaptation
    bandwidth, unequally above and below f0, hence a smaller and sign-dependent margin.
    """
    from davi.control.laws.common.secondary_path import channel_response
    s0 = -channel_response(lp, channels, f0, lp.B_act)[0]
    k = f0 / (tau_periods * np.vdot(s0, s0).real)
    nu = np.linspace(-span, span, n) * 2 * np.pi             # rad/s, around the adaptation rate ~ k p
    S = -channel_response(lp, channels, f0 + nu / (2 * np.pi), lp.B_act)
    lam = np.array([np.linalg.eigvals(k * s0.conj().T @ x) for x in S])                       # (n, R)
    perms = [np.array(p) for p in itertools.permutations(range(lam.shape[1]))]
    for j in range(1, n):                                    # follow each eigenvalue continuously in ν
        lam[j] = lam[j][min(perms, key=lambda p: np.abs(lam[j][p] - lam[j - 1]).sum())]
    phis = []
    for i in range(lam.shape[1]):
        g = np.abs(lam[:, i]) - np.abs(nu)
        for j in np.flatnonzero(np.sign(g[:-1]) != np.sign(g[1:])):
            if nu[j] == 0:
                continue
            phis.append(np.degrees(np.angle(lam[j, i] / (-1j * nu[j]))))
    pos = min([p for p in phis if p > 0], default=180.0)
    neg = max([p for p in phis if p < 0], default=-180.0)
    return pos, neg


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
    pos, neg = averaged_loop_margins(lp, ctrl.channels, a.tau)
    print(f"averaged loop with the plant's dynamics (tau = {a.tau:g} periods): unstable beyond {neg:+.0f} deg and "
          f"{pos:+.0f} deg (slow adaptation: ±90 deg)")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({"rows": rows, "predicted_limits_deg": [neg, pos]}, fh, indent=1)


if __name__ == "__main__":
    main()
