"""davi-simulate robustness and placement: their options and commands (studies at scale, part 2)."""
from __future__ import annotations

import sys
from pathlib import Path


def _scale_options(p, common, out_default: str) -> None:
    common(p, out_default, "the load case's duration [s] (default: data/loads.toml's, 10 s)",
           engine_default="linear")          # these commands run on the linear engine by default
    add_cluster_options(p)
    p.add_argument("--json", metavar="PATH", help="also write the JSON summary to PATH (default: only "
                   "OUT/robustness.json or OUT/placement.json)")
    p.add_argument("--case", choices=["sweep", "tone", "profile"],
                   help="load case (default: the parameter file's; the seed's sweep unless --params says otherwise)")



def add_cluster_options(p) -> None:
    """--jobs and --scheduler: where the Dask tasks run."""
    import os
    from davi.model.cli_args import value_type
    from davi.model.params_base import integer
    p.add_argument("--jobs", metavar="N", type=value_type(integer(1, 256), "--jobs"),
                   help=f"workers of the local Dask cluster, 1-256 (default: the number of cores, "
                        f"{os.cpu_count()} here)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on the existing Dask cluster at ADDRESS "
                   "(e.g. tcp://host:8786; see the README, Engines and Dask clusters) (default: a local cluster)")

def add_algorithm_option(p) -> None:
    """--algorithm NAME: every controller's law (the registry, control/laws/__init__.py)."""
    from davi.control.laws import ALGORITHMS
    p.add_argument("--algorithm", choices=ALGORITHMS, default=None,
                   help="control law of every controller, over the control files' [law] algorithm and the "
                        "controller tables' own algorithm keys (default: the files')")


def add_parsers(sub, common, add_subparser) -> None:
    from davi.model.cli_args import value_type
    from davi.model.params_base import integer
    ro = add_subparser(sub, "robustness", "controllers with the nominal Ŝ on perturbed aircraft (payload, fuel, "
                       "stiffness and tuning scatter): distributions")
    _scale_options(ro, common, "results/robustness")
    add_algorithm_option(ro)
    ro.add_argument("--samples", metavar="N", type=int, default=50,
                    help="perturbed aircraft drawn, >= 1 (default: 50)")
    ro.add_argument("--seed", metavar="S", type=value_type(integer(0, None), "--seed"), default=0,
                    help="seed of the draws (default: 0)")
    ro.add_argument("--controllers", metavar="LIST", default="1,3",
                    help="comma-separated controller ids or names (default: 1,3)")
    ro.add_argument("--ranges", metavar="FILE", help="perturbation ranges (default: data/robustness.toml)")
    ro.add_argument("--controller-model", choices=["nominal", "own"], default="nominal",
                    help="the controllers' model: the nominal aircraft, or each sample's own linearised plant (an "
                    "upper reference, not a controller) (default: nominal)")
    ro.add_argument("--check-projection", metavar="K", type=value_type(integer(0, 100), "--check-projection"),
                    default=0, help="compare the fuselage projection of the first K samples with a fresh "
                    "Craig-Bampton reduction of each (about a minute each on the default preset) (default: 0)")
    pl = add_subparser(sub, "placement", "choose E error accelerometers minimising the force-limited optimal bound, "
                       "then run them in the loop")
    _scale_options(pl, common, "results/placement")
    pl.add_argument("--count", metavar="E", type=int, default=4, help="accelerometers to choose (default: 4)")
    pl.add_argument("--candidates", choices=["named", "mesh"], default="named",
                    help="named: the named fuselage points; mesh: every fuselage surface node (default: named)")
    pl.add_argument("--no-loop-figures", action="store_true",
                    help="leave out the loop study's rms_maps.png and time_histories.png (default: written)")
    pl.add_argument("--axes", choices=["z", "xyz"], default="z",
                    help="z: vertical accelerometers; xyz: any of the three axes (default: z)")


def _json_copy(path, data: dict) -> None:
    import json
    if path:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        Path(path).write_text(json.dumps(data, indent=1))


def cmd_placement(a, run_options: dict) -> int:
    from davi.control.placement import run_placement
    from davi.model.params_base import ParameterError
    if a.count < 1:
        raise ParameterError(f"--count {a.count}: must be >= 1")
    res = run_placement(Path(a.out), a.preset, a.params, a.control, a.count, a.candidates, a.axes,
                        a.scheduler, a.jobs, run_options, log=lambda m: print(m, flush=True),
                        figures=not a.no_loop_figures)
    _json_copy(a.json, res)
    return 0 if res["loop_status"] == "completed" else 1


def cmd_robustness(a, run_options: dict) -> int:
    from davi.control.robustness import run_robustness
    from davi.model.params_base import ParameterError
    if a.samples < 1:
        raise ParameterError(f"--samples {a.samples}: must be >= 1")
    ids = tuple(x.strip() for x in a.controllers.split(",") if x.strip())
    res = run_robustness(Path(a.out), a.preset, a.params, a.control, a.samples, a.seed, ids, a.ranges,
                         a.scheduler, a.jobs, run_options, engine=a.engine, check_projection=a.check_projection,
                         controller_model=a.controller_model, log=lambda m: print(m, flush=True))
    _json_copy(a.json, res)
    print(f"wrote {Path(a.out) / 'robustness.json'}", file=sys.stderr)
    return 0
