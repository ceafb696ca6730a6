"""``davi-model``: linearised checks of the plant and the viewer's scene artifact.

    davi-model modes [--preset coarse|default] [--params FILE] [--json PATH] [--export PATH.npz] [--plot PATH.png]
                     [--no-nonlinear]
    davi-model scene [--preset coarse|default] [--params FILE] [--out PATH]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def _json_default(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    raise TypeError(type(x))


def _plant(args, log):
    from .build import build
    from .linear import linearize
    from .params import load_scenario
    scenario = load_scenario(args.preset, args.params)
    log(f"building the {args.preset} plant")
    plant = build(scenario, log=log)
    log("linearising")
    return plant, linearize(plant)


def export_matrices(lp, path: Path) -> Path:
    """NPZ with M, K, D, B_hub, B_act, C_acc and sensor_names (the issue's --export contract)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, M=lp.M, K=lp.K, D=lp.D, B_hub=lp.B_hub, B_act=lp.B_act, C_acc=lp.C_acc,
             C_strut=lp.C_strut, C_act=lp.C_act, C_fitting=lp.C_fitting,
             sensor_names=np.array(lp.sensor_names))
    return path


def cmd_modes(args) -> int:
    from .report import format_report, modes_report, plot_transmissibility
    log = lambda m: print(m, file=sys.stderr, flush=True)
    plant, lp = _plant(args, log)
    report = modes_report(plant, lp, nonlinear=not args.no_nonlinear, log=log)
    print(format_report(report))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(report, indent=1, default=_json_default))
        print(f"wrote {args.json}")
    if args.export:
        print(f"wrote {export_matrices(lp, Path(args.export))}")
    if args.plot:
        plot_transmissibility(report, args.plot)
        print(f"wrote {args.plot}")
    return 0


def cmd_scene(args) -> int:
    from .params import load_scenario
    from .scene import ensure_scene, write_scene
    log = lambda m: print(m, file=sys.stderr, flush=True)
    if args.out:
        plant, lp = _plant(args, log)
        path = write_scene(plant, lp, Path(args.out))
    else:
        path = ensure_scene(load_scenario(args.preset, args.params), log=log)
    print(path)
    return 0


def main(argv=None) -> int:
    from .cli_args import add_debug, input_file, output_folder, run_main
    ap = argparse.ArgumentParser(prog="davi-model", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    for name, helptext in (("modes", "eigenfrequencies, anti-resonance, notch, CB and linear-vs-nonlinear checks"),
                           ("scene", "write (or reuse) the viewer's scene file and print its path")):
        p = sub.add_parser(name, help=helptext)
        p.add_argument("--preset", default="default", choices=["default", "coarse"])
        p.add_argument("--params", help="TOML file overriding parameters of the preset")
        add_debug(p)
    sub.choices["modes"].add_argument("--json", help="write the figures as JSON")
    sub.choices["modes"].add_argument("--export", help="write M, K, D, B, C as NPZ")
    sub.choices["modes"].add_argument("--plot", help="PNG of the passive transmissibility and accelerance")
    sub.choices["modes"].add_argument("--no-nonlinear", action="store_true", help="skip the nonlinear 17 Hz run")
    sub.choices["scene"].add_argument("--out", help="scene file to write (default: the cache)")
    args = ap.parse_args(argv)

    def command():
        input_file(args.params, "--params")
        for flag in ("json", "export", "plot", "out"):     # output files: their folders are writable
            if getattr(args, flag, None):
                output_folder(Path(getattr(args, flag)).parent, f"--{flag}")
        return {"modes": cmd_modes, "scene": cmd_scene}[args.cmd](args)
    return run_main("davi-model", command, args.debug)


if __name__ == "__main__":
    sys.exit(main())
