"""davi-model: the plant's linearised checks and the viewer's scene file.

commands:
  modes   eigenfrequencies below 60 Hz with a description, the isolated SARIB unit's anti-resonance,
          the passive transmissibility notch, Craig-Bampton vs full FE frequencies and a linear vs
          nonlinear check at 17 Hz (an 11 s Exudyn run on the default preset; --no-nonlinear skips it)
  scene   write (or reuse) the viewer's scene file and print its path
  equilibrium
          the static equilibrium at a load factor (or a --sweep of them): thrust, trim angle, fitting
          and strut loads, arm rotation, MGB displacement, isolated-unit anti-resonance, passive notch

Every command takes --load-factor N (0 <= N <= 4; default [flight] load_factor = 1 g): gravity n g
and the trimmed rotor thrust, the plant linearised about its static equilibrium.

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
    scenario = load_scenario(args.preset, args.params, load_factor=getattr(args, "load_factor", None))
    log(f"building the {args.preset} plant at load factor {scenario.flight.load_factor:g}")
    plant = build(scenario, log=log)
    log("linearising")
    return plant, linearize(plant)


def export_matrices(lp, path: Path, load_factor: float = 0.0) -> Path:
    """NPZ with M, K, D, B_hub, B_act, C_acc and sensor_names (the issue's --export contract), linearised
    about the equilibrium at ``load_factor`` (stored too)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, M=lp.M, K=lp.K, D=lp.D, B_hub=lp.B_hub, B_act=lp.B_act, C_acc=lp.C_acc,
             C_strut=lp.C_strut, C_act=lp.C_act, C_fitting=lp.C_fitting,
             sensor_names=np.array(lp.sensor_names), load_factor=np.array(load_factor))
    return path


def _write_json(path: str, content) -> None:
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(content, indent=1, default=_json_default))
    print(f"wrote {path}")


def cmd_modes(args) -> int:
    from .report import format_report, modes_report, plot_transmissibility
    log = lambda m: print(m, file=sys.stderr, flush=True)
    plant, lp = _plant(args, log)
    report = modes_report(plant, lp, nonlinear=not args.no_nonlinear, log=log)
    report["load_factor"] = plant.scenario.flight.load_factor
    print(format_report(report))
    if args.json:
        _write_json(args.json, report)
    if args.export:
        print(f"wrote {export_matrices(lp, Path(args.export), plant.scenario.flight.load_factor)}")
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
        path = ensure_scene(load_scenario(args.preset, args.params, load_factor=args.load_factor), log=log)
    print(path)
    return 0


def _sweep_values(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--sweep {text!r}: give load factors separated by commas, e.g. 0,0.5,1") from None
    if not values:
        raise argparse.ArgumentTypeError("--sweep: give at least one load factor")
    return values


def cmd_equilibrium(args) -> int:
    from .build import build
    from .flight_report import format_figures, format_sweep, plot_sweep, static_figures
    from .params import load_scenario
    log = lambda m: print(m, file=sys.stderr, flush=True)
    values = args.sweep if args.sweep else [args.load_factor]
    scenarios = [load_scenario(args.preset, args.params, load_factor=n) for n in values]   # all checked first
    rows = []
    for s in scenarios:
        log(f"building the {args.preset} plant at load factor {s.flight.load_factor:g}")
        rows.append(static_figures(build(s, log=log)))
        if not args.sweep:
            print(format_figures(rows[-1]))
    out = {"sweep": rows} if args.sweep else rows[0]
    if args.sweep:
        print(format_sweep(rows))
    if args.json:
        _write_json(args.json, out)
    if args.plot:
        plot_sweep(rows, args.plot, scenarios[0].sarib.antiresonance_hz)
        print(f"wrote {args.plot}")
    return 0


def build_parser():
    from .cli_args import add_debug
    from .cli_options import add_model_options, add_subparser, parser
    ap = parser("davi-model", __doc__)
    from .params import add_load_factor_option
    sub = ap.add_subparsers(dest="cmd", required=True, metavar="{modes,scene,equilibrium}")
    for name, helptext in (("modes", "eigenfrequencies, anti-resonance, notch, CB and linear-vs-nonlinear checks"),
                           ("scene", "write (or reuse) the viewer's scene file and print its path"),
                           ("equilibrium", "static equilibrium at a load factor (or a sweep): trim, fitting and strut "
                                           "loads, arm rotation, MGB displacement, anti-resonance and notch")):
        p = add_subparser(sub, name, helptext)
        add_model_options(p)
        add_debug(p)
        add_load_factor_option(p)
    eq = sub.choices["equilibrium"]
    eq.add_argument("--json", metavar="PATH", help="write the figures as JSON ({'sweep': [...]} with --sweep) (default: none)")
    eq.add_argument("--sweep", type=_sweep_values, metavar="N,N,...",
                    help="load factors, e.g. 0,0.5,1,1.5,2,2.5: a table and one JSON object per n (default: none)")
    eq.add_argument("--plot", metavar="PATH.png",
                    help="PNG of notch and anti-resonance against load factor, with --sweep (default: none)")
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
        return {"modes": cmd_modes, "scene": cmd_scene, "equilibrium": cmd_equilibrium}[args.cmd](args)
    return run_main("davi-model", command, args.debug)


if __name__ == "__main__":
    sys.exit(main())
