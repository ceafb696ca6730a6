"""Integrator error of Exudyn's generalized-alpha on the linearised plant, exactly, without a time run.

    python benchmarks/bench_integrator.py [--preset default] [--steps 0.0005,0.0006,0.001] [--rho 0.6,0.8,0.9,1.0]

For a harmonic load sampled at the steps, the steady state of the discrete scheme (Arnold-Bruls
generalized-alpha as Exudyn implements it: alpha_m = (2 rho - 1)/(rho + 1), alpha_f = rho/(rho + 1),
gamma = 1/2 + alpha_f - alpha_m, beta = (gamma + 1/2)^2 / 4, equilibrium at the end of the step with
the end-of-step load) is z^n X with z = exp(j w h). With algorithmic acceleration a = r(z) qdd,
velocity V = s_v(z) qdd and displacement Q = g(z) qdd, the sampled acceleration solves
(M + s_v D + g K) qdd = B f, against (M + D/(j w) - K/w^2) qdd = B f continuously. The amplitude and
phase errors at the sensors of model/checks.py's linear vs nonlinear check are those the time runs
show when the integrator is what differs (benchmarks/bench_realtime.py measures the runs).

``--prewarp-hz F`` adds, for rho = 1 (the trapezoidal rule, whose sampled steady state at w is the
continuous one at w' = (2/h) tan(w h/2)), the correction of that known period error as the time runs
make it (``[solver] prewarp_hz``, model/simulate.py): Exudyn steps with h' = h c, c = w'/w at F
(``SolverParams.time_warp``), each step standing for the physical time h, exact at F. It equals
masses / c^2, damping / c and sensor accelerations / c^2 at the step h (``--check-equivalence``).
"""
from __future__ import annotations

import argparse

import numpy as np

SENSORS = ["pilot_seat", "deck_3", "frame6_right", "fitting_FR", "tail_rotor"]


def coefficients(rho: float) -> tuple[float, float, float, float]:
    am, af = (2 * rho - 1) / (rho + 1), rho / (rho + 1)
    gamma = 0.5 + af - am
    return am, af, gamma, 0.25 * (gamma + 0.5) ** 2


def discrete_operators(w: float, h: float, rho: float, h_step: float | None = None) -> tuple[complex, complex]:
    """(s_v, g): velocity and displacement per unit acceleration of the sampled steady state of a
    load sampled every h (physical time) when the integrator's step is ``h_step`` (default h)."""
    am, af, gamma, beta = coefficients(rho)
    z = np.exp(1j * w * h)
    h = h if h_step is None else h_step
    r = ((1 - af) * z + af) / ((1 - am) * z + am)           # algorithmic / true acceleration
    s_v = h * ((1 - gamma) + gamma * z) / (z - 1) * r
    g = (h * s_v + h * h * ((0.5 - beta) + beta * z) * r) / (z - 1)
    return s_v, g


def warp(f_hz: float, h: float) -> float:
    """h'/h of the time runs' pre-warp at ``f_hz`` (``SolverParams.time_warp``)."""
    from davi.model.params import SolverParams
    return SolverParams(h, 1.0, 1e-3, 1e-4, True, True, 1, False, f_hz).time_warp()


def sampled_accelerance(lp, rows: np.ndarray, load: np.ndarray, f_hz: float, h: float | None, rho: float,
                        prewarp_hz: float | None = None, scaled_matrices: bool = False):
    """Sensor accelerations; ``prewarp_hz``: the integrator steps with h' = h warp (the time runs' way);
    ``scaled_matrices``: instead masses / warp^2, damping / warp, accelerations / warp^2 at the step h."""
    w = 2 * np.pi * f_hz
    c = 1.0 if prewarp_hz is None or h is None else warp(prewarp_hz, h)
    if h is None:
        s_v, g = 1 / (1j * w), -1 / w ** 2
    elif scaled_matrices:
        s_v, g = discrete_operators(w, h, rho)
        return rows @ np.linalg.solve(lp.M / c ** 2 + s_v * lp.D / c + g * lp.K, lp.B_hub @ load) / c ** 2
    else:
        s_v, g = discrete_operators(w, h, rho, h * c)
    return rows @ np.linalg.solve(lp.M + s_v * lp.D + g * lp.K, lp.B_hub @ load)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="default", choices=["coarse", "default"])
    ap.add_argument("--params", help="TOML overrides")
    ap.add_argument("--steps", default="0.0005,0.0006,0.00075,0.001")
    ap.add_argument("--rho", default="0.6,0.8,0.9,1.0")
    ap.add_argument("--freqs", default="19,17", help="frequencies of the table [Hz] (default 19,17)")
    ap.add_argument("--prewarp-hz", type=float, help="also show the period-error correction tuned at this frequency")
    ap.add_argument("--check-equivalence", action="store_true",
                    help="print the largest difference between the time warp and the scaled-matrix form")
    a = ap.parse_args(argv)
    from davi.model.build import build
    from davi.model.linear import linearize
    from davi.model.params import load_scenario
    plant = build(load_scenario(a.preset, a.params), log=lambda m: None)
    lp = linearize(plant)
    load = plant.scenario.rotor_load
    phasor = np.array(load.amplitudes) * np.exp(-1j * np.radians(load.phases_deg))
    rows = lp.C_acc[[3 * lp.sensor_names.index(n) + 2 for n in SENSORS]]
    print(f"preset {a.preset}, {lp.n} coordinates; max over {', '.join(SENSORS)} (vertical): amplitude % / phase deg")
    freqs = [float(f) for f in a.freqs.split(",")]
    print(f"{'h ms':>6s} {'rho':>5s} " + " ".join(f"{f'{f:g} Hz':>14s}" for f in freqs))
    cases = [(float(h), float(r), None) for h in a.steps.split(",") for r in a.rho.split(",")]
    cases += [(float(h), 1.0, a.prewarp_hz) for h in a.steps.split(",")] if a.prewarp_hz else []
    for h, rho, pre in cases:
        cells = []
        for f in freqs:
            exact = sampled_accelerance(lp, rows, phasor, f, None, rho)
            disc = sampled_accelerance(lp, rows, phasor, f, h, rho, pre)
            amp = 100 * np.max(np.abs(np.abs(disc) / np.abs(exact) - 1))
            ph = np.max(np.degrees(np.abs(np.angle(disc / exact))))
            cells.append(f"{amp:6.2f} /{ph:6.2f}")
        print(f"{1e3 * h:6.2f} {rho:5.2f} " + " ".join(f"{c:>14s}" for c in cells)
              + (f"  corrected at {pre:g} Hz" if pre else ""), flush=True)
        if pre and a.check_equivalence:
            d = max(np.max(np.abs(sampled_accelerance(lp, rows, phasor, f, h, rho, pre)
                                  / sampled_accelerance(lp, rows, phasor, f, h, rho, pre, scaled_matrices=True) - 1))
                    for f in (15.0, 17.0, 19.0))
            print(f"{'':12s} time warp vs scaled matrices: max relative difference {d:.1e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
