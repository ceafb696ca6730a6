"""davi-model: the plant's linearised checks and the viewer's scene file.

commands:
  modes   eigenfrequencies below 60 Hz with a description, the isolated SARIB unit's anti-resonance,
          the passive transmissibility notch, Craig-Bampton vs full FE frequencies and a linear vs
          nonlinear check at 17 Hz (an 11 s Exudyn run on the default preset; --no-nonlinear skips it)
  scene   write (or reuse) the viewer's scene file and print its path

The first call of a preset meshes the fuselage and reduces it (coarse about 20 s, default about
1 min) and computes the full FE check (coarse 15 s, default about 1 min); both are cached.
Run "davi-model COMMAND --help" for the options of each command.
"""
from __future__ import annotations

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


def build_parser():
    from .cli_args import add_debug
    from .cli_options import add_model_options, add_subparser, parser
    ap = parser("davi-model", __doc__)
    sub = ap.add_subparsers(dest="cmd", required=True, metavar="{modes,scene}")
    for name, helptext in (("modes", "eigenfrequencies, anti-resonance, notch, CB and linear-vs-nonlinear checks"),
                           ("scene", "write (or reuse) the viewer's scene file and print its path")):
        p = add_subparser(sub, name, helptext)
        add_model_options(p)
        add_debug(p)
    modes = sub.choices["modes"]
    modes.add_argument("--json", metavar="PATH", help="write every figure of the report as JSON (default: none)")
    modes.add_argument("--export", metavar="PATH.npz",
                       help="write M, K, D, B_hub, B_act, C_acc, sensor_names as NPZ (default: none)")
    modes.add_argument("--plot", metavar="PATH.png",
                       help="PNG of the passive transmissibility and accelerance, 14-20 Hz (default: none)")
    modes.add_argument("--no-nonlinear", action="store_true",
                       help="skip the nonlinear 17 Hz check, a 5 s Exudyn run (default: run it)")
    sub.choices["scene"].add_argument("--out", metavar="PATH",
                                      help="scene file to write (default: scene_<preset>.npz in the cache)")
    return ap


def main(argv=None) -> int:
    from .cli_args import input_file, output_folder, run_main
    args = build_parser().parse_args(argv)

    def command():
        input_file(args.params, "--params")
        for flag in ("json", "export", "plot", "out"):     # output files: their folders are writable
            if getattr(args, flag, None):
                output_folder(Path(getattr(args, flag)).parent, f"--{flag}")
        return {"modes": cmd_modes, "scene": cmd_scene}[args.cmd](args)
    return run_main("davi-model", command, args.debug)


if __name__ == "__main__":
    sys.exit(main())
