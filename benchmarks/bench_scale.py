"""Studies at scale, part 2: robustness and placement, timed end to end as the commands run them.

    python benchmarks/bench_scale.py robustness [--preset default] [--samples 200] [--jobs 2] [--check-projection 2] [--resummarize]
    python benchmarks/bench_scale.py placement [--preset default] [--candidates mesh] [--params data/cases/cruise.toml]
    python benchmarks/bench_scale.py sensitivities [--preset default]
    python benchmarks/bench_scale.py sample [--preset default]
    python benchmarks/bench_scale.py growth [--preset default] [--sample 2] [--controllers 1,3] [--tone-s 6]

``robustness`` and ``placement`` run ``davi-simulate`` as a subprocess (cluster start, plant build,
runs and figures included) and print the command's wall time with its JSON figures (robustness
``--resummarize``: the saved samples through the current runaway and path criteria, no run; placement:
the search's screened and exact evaluations and its own wall time). ``sensitivities`` compares the
suspension's sensitivities (model/perturb.py) with a full rebuild and linearisation of the plant
(equilibrium included) for a fitting stiffness, a strut stiffness and a bob mass 30 % up on every
unit: the modes in 3-30 Hz. The rebuild keeps the nominal leaf tuning k_θ (the build would retune
it to the changed strut and bob: a scatter is a change at fixed tuning). ``sample`` does the same for
a whole aircraft: cabin payload -1000 kg, cabin and boom stiffness -10 % / +10 %, every unit's bob
+3 %, leaf -5 %, strut +20 %, fitting -30 %: the perturbed linearised plant against a full rebuild
(fresh reduction, FFRF interface, equilibrium, linearisation), modes in 3-30 Hz and the
accelerance of every named point to the hub's vertical force and to the actuators at 15-19 Hz. ``growth``
checks the robustness study's growth rate of the averaged loop (control/robustness.path_rates) against
the FXLMS on a perturbed aircraft: a tone at the bΩ of the fastest predicted growth, no force or amplifier limit,
the weights' measured growth rate; the nominal aircraft on the same tone for contrast. The machine may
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
    if a.resummarize:              # the saved runs again through the criteria (no run, no wall time)
        from davi.control.robustness import resummarize
        rep = resummarize(out)
        rep.pop("per_sample")
        return rep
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


def bench_sample(a) -> dict:
    import numpy as np
    import scipy.linalg as sla
    from davi.control.runs import linear_plant_of
    from davi.control.placement import responses
    from davi.model import perturb, perturb_zones, tuning
    from davi.model.build import build
    from davi.model.linear import linearize
    from davi.model.params import load_scenario
    s = load_scenario(a.preset)
    plant, lp = linear_plant_of(a.preset, None, s.key())
    sens, zm = perturb.sensitivities(plant), perturb_zones.zone_matrices(plant.reduced)
    zones = {"cabin": (-1000.0, 0.9), "boom": (0.0, 1.1)}
    unit = {"bob_mass": 1.03, "leaf": 0.95, "strut": 1.2, "fitting": 0.7}
    draw = {"zones": {z: list(v) for z, v in zones.items()}, "units": {u: dict(unit) for u in sens.bob}}
    t0 = time.process_time()
    lp1 = perturb.perturbed_plant(lp, sens, zm, draw)
    cpu_p = time.process_time() - t0
    # the rebuild: the same aircraft from its parameters; the leaf spring is the nominal tuning x 0.95
    tuning.flight_tuned_leaf_stiffness = lambda scenario, k=plant.k_theta: 0.95 * k
    sr = s.sarib
    s2 = dataclasses.replace(s, fuselage=perturb_zones.perturbed_params(s.fuselage, zones), sarib=dataclasses.replace(
        sr, bob_mass=1.03 * sr.bob_mass, strut_stiffness=1.2 * sr.strut_stiffness,
        fitting_stiffness=tuple(0.7 * v for v in sr.fitting_stiffness),
        leaf_translation_stiffness=tuple(0.95 * v for v in sr.leaf_translation_stiffness),
        leaf_rotation_stiffness=0.95 * sr.leaf_rotation_stiffness))
    t0, w0 = time.process_time(), time.perf_counter()
    lp2 = linearize(build(s2, log=print))
    cpu_r, wall_r = time.process_time() - t0, time.perf_counter() - w0

    def hz(m):
        f = np.sort(np.sqrt(np.abs(sla.eigh(m.K, m.M, eigvals_only=True))) / (2 * np.pi))
        return f[(f > 3.0) & (f < 30.0)]
    f0, f1, f2 = hz(lp), hz(lp1), hz(lp2)
    freq = np.linspace(15.0, 19.0, 41)
    hub = np.zeros(6)
    hub[2] = 1.0
    acc = {}
    for name, m in (("nominal", lp), ("perturbed", lp1), ("rebuilt", lp2)):
        d, g = responses(m, freq, hub, m.C_acc)
        acc[name] = np.concatenate([d[..., None], g], axis=2)
    rel = lambda x, y: float(np.linalg.norm(x - y) / np.linalg.norm(y))
    return {"perturb_cpu_s": cpu_p, "rebuild_cpu_s": cpu_r, "rebuild_wall_s": wall_r,
            "modes_max_shift_pct": float(100 * np.max(np.abs(f2 - f0) / f2)),
            "modes_max_error_pct": float(100 * np.max(np.abs(f1 - f2) / f2)),
            "accelerance_change_rel": rel(acc["nominal"], acc["rebuilt"]),
            "accelerance_error_rel": rel(acc["perturbed"], acc["rebuilt"])}


def bench_growth(a) -> dict:
    """The averaged loop's predicted growth rate (control/robustness.path_rates) against the FXLMS on
    the perturbed plant: a tone at the bΩ of the fastest predicted growth, the force limit lifted to
    1 MN and the amplifier's current and supply limits off (nothing holds the runaway), the growth rate of the weights' norm fitted over the run's
    second half; the nominal aircraft on the same tone as the control case."""
    import numpy as np
    from davi.control import robustness as rob
    from davi.control.runs import make_controller
    from davi.model import perturb
    from davi.model.engine_linear import LinearEngine
    from davi.model.simulate import SimulationError, simulate
    c = rob._context(a.preset, None, None, None, json.dumps({}, sort_keys=True))
    sc, control = c["scenario"], c["control"]
    free = dataclasses.replace(control, fxlms=dataclasses.replace(control.fxlms, force_limit=1e6))
    grid = np.linspace(sc.rotor_load.sweep_start_hz, sc.rotor_load.sweep_end_hz, 161)
    out = {"sample": a.sample, "seed": a.seed, "tone_s": a.tone_s, "mu_scale": a.mu_scale, "controllers": {}}
    for cid in a.controllers.split(","):
        entry = {}
        for label, draw in (("perturbed", perturb.draw(c["ranges"], a.seed, a.sample)), ("nominal", perturb.nominal_draw())):
            lp = perturb.perturbed_plant(c["lp"], c["sens"], c["zm"], draw)
            ctrl0 = make_controller(c["lp"], sc, free, cid, mu_scale=a.mu_scale)
            if label == "perturbed":
                rates = rob.path_rates(c, lp, cid, ctrl0, grid)
                f_star = float(grid[int(np.argmax(rates["rate_per_s"]))])
            tone = dataclasses.replace(sc, rotor_load=dataclasses.replace(sc.rotor_load, case="tone", tone_hz=f_star,
                                                                          duration=a.tone_s),
                                       actuator=dataclasses.replace(sc.actuator, amplifier_limits=False))
            plant = dataclasses.replace(c["plant"], scenario=tone)
            ctrl = make_controller(c["lp"], tone, free, cid, mu_scale=a.mu_scale)   # nominal Ŝ, no force limit
            predicted = float(rob.path_rates(c, lp, cid, ctrl0, [f_star])["rate_per_s"][0])
            engine = LinearEngine(lp, tone.solver.step_size, LinearEngine.rotations(c["plant"]))
            try:
                res = simulate(plant, ctrl, label=f"{label} tone", progress=False, engine="linear", linear_model=engine)
            except SimulationError as exc:
                res = exc.partial
            t, w = np.asarray(res.controller_time), np.asarray(res.controller_state)
            norm = np.linalg.norm(w, axis=1)
            sel = (t > 0.5 * t[-1]) & (norm > 0)
            measured = float(np.polyfit(t[sel], np.log(norm[sel]), 1)[0])
            entry[label] = {"tone_hz": f_star, "predicted_rate_per_s": predicted, "measured_rate_per_s": measured,
                            "status": res.meta["status"], "end_s": float(t[-1]), "final_weight_norm_n": float(norm[-1])}
        out["controllers"][cid] = entry
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=["robustness", "placement", "sensitivities", "sample", "growth"])
    ap.add_argument("--preset", default="default")
    ap.add_argument("--samples", type=int, default=200)
    ap.add_argument("--controllers", default="1,3")
    ap.add_argument("--check-projection", type=int, default=2)
    ap.add_argument("--resummarize", action="store_true",
                    help="robustness: recompute the summary and figure of the saved OUT/robustness-PRESET/robustness.json")
    ap.add_argument("--candidates", default="mesh", choices=["named", "mesh"])
    ap.add_argument("--count", type=int, default=4)
    ap.add_argument("--params")
    ap.add_argument("--sample", type=int, default=2, help="growth: the robustness sample (of --seed)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--tone-s", type=float, default=6.0, help="growth: the tone's duration [s]")
    ap.add_argument("--mu-scale", type=float, help="growth: the controllers' mu_scale (default: data/control.toml's)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default="results/bench_scale")
    a = ap.parse_args()
    res = {"robustness": bench_robustness, "placement": bench_placement, "sensitivities": bench_sensitivities,
           "sample": bench_sample, "growth": bench_growth}[a.what](a)
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
