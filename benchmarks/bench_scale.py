"""Studies at scale, part 2: robustness and placement, timed end to end as the commands run them.

    python benchmarks/bench_scale.py robustness [--preset default] [--samples 200] [--jobs 2] [--check-projection 2]
    python benchmarks/bench_scale.py placement [--preset default] [--candidates mesh] [--params data/cases/cruise.toml]
    python benchmarks/bench_scale.py sensitivities [--preset default]

``robustness`` and ``placement`` run ``davi-simulate`` as a subprocess (cluster start, plant build,
runs and figures included) and print the command's wall time with its JSON figures (placement:
the search's screened and exact evaluations and its own wall time). ``sensitivities`` compares the
suspension's sensitivities (model/perturb.py) with a full rebuild and linearisation of the plant
(equilibrium included) for a fitting stiffness, a strut stiffness and a bob mass 30 % up on every
unit: the modes in 3-30 Hz. The rebuild keeps the nominal leaf tuning k_θ (the build would retune
it to the changed strut and bob: a scatter is a change at fixed tuning). The machine may
be shared: compare CPU-light ratios, repeat and report the spread.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import subprocess
import sys
import time
from pathlib import Path


def _cli() -> str:
    return str(Path(sys.executable).with_name("davi-simulate"))


def _timed(args: list[str]) -> float:
    t0 = time.perf_counter()
    r = subprocess.run([_cli(), *args], text=True)
    if r.returncode not in (0, 1):
        raise SystemExit(f"davi-simulate {' '.join(args)} failed ({r.returncode})")
    return time.perf_counter() - t0


def bench_robustness(a) -> dict:
    out = Path(a.out) / f"robustness-{a.preset}"
    wall = _timed(["robustness", "--preset", a.preset, "--samples", str(a.samples), "--jobs", str(a.jobs),
                   "--controllers", a.controllers, "--check-projection", str(a.check_projection), "--out", str(out)])
    rep = json.loads((out / "robustness.json").read_text())
    rep.pop("per_sample")
    return {"command_wall_s": wall, **rep}


def bench_placement(a) -> dict:
    tag = Path(a.params).stem if a.params else "sweep"
    out = Path(a.out) / f"placement-{a.preset}-{a.candidates}-{tag}"
    args = ["placement", "--preset", a.preset, "--candidates", a.candidates, "--count", str(a.count),
            "--jobs", str(a.jobs), "--out", str(out)]
    wall = _timed(args + (["--params", a.params] if a.params else []))
    rep = json.loads((out / "placement.json").read_text())
    return {"command_wall_s": wall, **rep}


def bench_sensitivities(a) -> dict:
    import numpy as np
    import scipy.linalg as sla
    from davi.control.runs import linear_plant_of
    from davi.model import perturb, perturb_zones
    from davi.model.build import build
    from davi.model.linear import linearize
    from davi.model.params import load_scenario
    s = load_scenario(a.preset)
    plant, lp = linear_plant_of(a.preset, None, s.key())
    t0 = time.process_time()
    sens = perturb.sensitivities(plant)
    cpu = time.process_time() - t0
    zm = perturb_zones.zone_matrices(plant.reduced)

    def hz(m):
        f = np.sort(np.sqrt(np.abs(sla.eigh(m.K, m.M, eigvals_only=True))) / (2 * np.pi))
        return f[(f > 3.0) & (f < 30.0)]
    out = {"sensitivities_cpu_s": cpu}
    ones = {"bob_mass": 1.0, "leaf": 1.0, "strut": 1.0, "fitting": 1.0}
    from davi.model import tuning
    tuning.flight_tuned_leaf_stiffness = lambda scenario, k=plant.k_theta: k      # fixed tuning (see above)
    for key, field in (("fitting", "fitting_stiffness"), ("strut", "strut_stiffness"), ("bob_mass", "bob_mass")):
        value = getattr(s.sarib, field)
        value = tuple(1.3 * v for v in value) if isinstance(value, tuple) else 1.3 * value
        t0 = time.process_time()
        p2 = perturb.perturbed_plant(lp, sens, zm, {"zones": {}, "units": {u: {**ones, key: 1.3} for u in sens.bob}})
        cpu_p = time.process_time() - t0
        t0 = time.process_time()
        rebuilt = linearize(build(dataclasses.replace(s, sarib=dataclasses.replace(s.sarib, **{field: value})),
                                  log=lambda m: None))
        cpu_r = time.process_time() - t0
        a0, a1, a2 = hz(lp), hz(p2), hz(rebuilt)
        out[key] = {"max_shift_pct": float(100 * np.max(np.abs(a2 - a0) / a2)),
                    "max_error_pct": float(100 * np.max(np.abs(a1 - a2) / a2)),
                    "perturb_cpu_s": cpu_p, "rebuild_cpu_s": cpu_r}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=["robustness", "placement", "sensitivities"])
    ap.add_argument("--preset", default="default")
    ap.add_argument("--samples", type=int, default=200)
    ap.add_argument("--controllers", default="1,3")
    ap.add_argument("--check-projection", type=int, default=2)
    ap.add_argument("--candidates", default="mesh", choices=["named", "mesh"])
    ap.add_argument("--count", type=int, default=4)
    ap.add_argument("--params")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default="results/bench_scale")
    a = ap.parse_args()
    res = {"robustness": bench_robustness, "placement": bench_placement, "sensitivities": bench_sensitivities}[a.what](a)
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
