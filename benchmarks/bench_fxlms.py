"""Time per ``Fxlms.step`` call (R = 4 actuators; E = 2, 4, 8, 18 sensors).

Run: ``python benchmarks/bench_fxlms.py [--calls N]``.  Prints the best of
several repeats (µs per call, least disturbed by other load on the machine)
and the median, for plain / normalised steps, with and without sensor
weights, leak and force limit (1e6 N: checked but never reached; 1e-6 N:
the projection runs at every step).  Budget: <= 20 µs per call for R = 4, E = 8.
"""
from __future__ import annotations

import argparse
import statistics
import timeit

import numpy as np

from davi.control import Fxlms


def time_step(n_act, n_sens, calls, repeats, **kwargs):
    """Best and median time [µs] of one step call for a random plant."""
    rng = np.random.default_rng(0)
    s_hat = 1e-3 * (rng.normal(size=(n_sens, n_act)) + 1j * rng.normal(size=(n_sens, n_act)))
    errs = rng.normal(size=(64, n_sens))
    ctrl = Fxlms(n_act, n_sens, mu=1e-3, **kwargs)
    h = 2 * np.pi * 17.0 * 1e-3
    state = {"k": 0}

    def one():
        k = state["k"] = state["k"] + 1
        ctrl.step(k * h, s_hat, errs[k & 63])

    per_call = [t / calls * 1e6 for t in timeit.repeat(one, number=calls, repeat=repeats)]
    return min(per_call), statistics.median(per_call)


CASES = {
    "plain": {},
    "normalized": {"normalized": True},
    "plain+Q+leak+limit": {"leak": 0.9999, "force_limit": 1e6},
    "norm+Q+leak+limit": {"normalized": True, "leak": 0.9999, "force_limit": 1e6},
    "norm+Q+limit active": {"normalized": True, "force_limit": 1e-6},
}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args(argv)
    R = 4
    print(f"Fxlms.step, R = {R}, {args.calls} calls x {args.repeats} repeats; "
          f"µs per call, best / median")
    print(f"{'E':>3} " + " ".join(f"{name:>22}" for name in CASES))
    for E in (2, 4, 8, 18):
        cells = []
        for name, kw in CASES.items():
            if "+Q" in name:
                kw = dict(kw, sensor_weights=np.linspace(0.5, 2.0, E))
            best, med = time_step(R, E, args.calls, args.repeats, **kw)
            cells.append(f"{best:9.2f} / {med:9.2f}")
        print(f"{E:>3} " + " ".join(f"{c:>22}" for c in cells))


if __name__ == "__main__":
    main()
