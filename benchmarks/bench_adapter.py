"""Cost per integration step of the controller the Exudyn hook calls (no Exudyn): the tachometer
reference and the second harmonic.

Run: ``python benchmarks/bench_adapter.py [--calls N] [--repeats N]``. Times
``FxlmsController.update`` (what the hook calls once per step, h = 0.5 ms, controller at 2 kHz) on a
synthetic table Ŝ (R = 4; E = 2, 4, 23), for the exact reference and the tachometer, with harmonics
[1] and [1, 2], and the tachometer reference alone. Best of the repeats (µs per call) / median.
"""
from __future__ import annotations

import argparse
import statistics
import timeit

import numpy as np

from davi.control.laws.fxlms.controller import FxlmsController
from davi.control.laws.common.reference import ExactReference, Tachometer, TachometerReference
from davi.control.laws.common.secondary_path import SecondaryPath

H = 5e-4


def controller(E, harmonics, reference):
    rng = np.random.default_rng(0)
    freq = np.linspace(14.0, 20.0, 241)
    tables = {h: 1e-3 * (rng.normal(size=(len(freq), E, 4)) + 1j * rng.normal(size=(len(freq), E, 4)))
              for h in harmonics}
    path = SecondaryPath.from_tables([f"s{i}" for i in range(E)], freq, tables)
    return FxlmsController(path, H, 16.0, leak=0.999999, force_limit=400.0, sample_rate_hz=2000.0,
                           harmonics=harmonics, reference=reference)


def tachometer():
    return TachometerReference(Tachometer(4, 4, 1e-5, 1e-6, seed=1))


def time_calls(fn, calls, repeats):
    per = [t / calls * 1e6 for t in timeit.repeat(fn, number=calls, repeat=repeats)]
    return min(per), statistics.median(per)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args(argv)
    rng = np.random.default_rng(1)
    f = 17.0
    print(f"µs per update() call, best / median of {a.repeats} x {a.calls} calls (h = 0.5 ms, 2 kHz, R = 4)")
    state = {"k": 0}
    ref = tachometer()

    def tach_only():
        k = state["k"] = state["k"] + 1
        t = k * H
        ref(t, 2 * np.pi * f * t, f)

    best, med = time_calls(tach_only, a.calls, a.repeats)
    print(f"{'tachometer reference alone':38s} {best:7.2f} / {med:7.2f}")
    for E in (2, 4, 23):
        errs = rng.normal(size=(64, E)) * 1e-2
        for label, harmonics, make_ref in (("exact, harmonics [1]", (1,), ExactReference),
                                           ("tachometer, harmonics [1]", (1,), tachometer),
                                           ("tachometer, harmonics [1, 2]", (1, 2), tachometer)):
            ctrl = controller(E, harmonics, make_ref())
            state["k"] = 0

            def one():
                k = state["k"] = state["k"] + 1
                t = k * H
                ctrl.update(t, 2 * np.pi * f * t, f, errs[k & 63])

            best, med = time_calls(one, a.calls, a.repeats)
            print(f"E = {E:2d}, {label:30s} {best:7.2f} / {med:7.2f}")


if __name__ == "__main__":
    main()
