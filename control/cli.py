"""``davi-simulate``: the seed's study of the controllers, the switch-on tone case, single runs.

    davi-simulate study [--preset coarse|default] [--out DIR] [--jobs N] [--controllers 1,2,..] [--duration S]
    davi-simulate tone  [--frequency 17] [--switch-on 4] [--controller 1] [--duration 12] [--out DIR]
    davi-simulate run   [--controller passive|1..6] [--case sweep|tone] [--frequency F] [--out DIR] ...
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


TONE_WINDOW_S = 1.0    # tone_figures' attenuation windows before switch-on and at the end


def _common(p: argparse.ArgumentParser, out_default: str):
    from davi.model.cli_args import add_debug, field_type
    from davi.model.params import RotorLoadParams
    p.add_argument("--preset", default="default", choices=["default", "coarse"])
    p.add_argument("--params", help="TOML file overriding plant parameters (data/*.toml keys)")
    p.add_argument("--control", help="controller TOML (default data/control.toml)")
    p.add_argument("--out", default=out_default, help=f"output folder (default {out_default})")
    p.add_argument("--duration", type=field_type(RotorLoadParams, "duration", "--duration"),
                   help="simulated time [s] (default: the load case's)")
    add_debug(p)


def _check_inputs(a) -> None:
    """Input files readable and --out a writable folder, before any work."""
    from davi.model.cli_args import input_file, output_folder
    from davi.model.params_base import ParameterError
    switch_on = getattr(a, "switch_on", None)
    if switch_on is not None and a.duration is not None and switch_on >= a.duration:
        raise ParameterError(f"--switch-on = {switch_on} s must be earlier than the end of the run "
                             f"(--duration = {a.duration} s)")
    if a.cmd == "tone" and (a.switch_on < TONE_WINDOW_S or a.duration - a.switch_on <= TONE_WINDOW_S):
        raise ParameterError(f"tone: --switch-on = {a.switch_on} s needs {TONE_WINDOW_S:g} s before it and more than "
                             f"{TONE_WINDOW_S:g} s after it before --duration = {a.duration} s (the attenuation windows)")
    input_file(a.params, "--params")
    input_file(a.control, "--control")
    output_folder(a.out)


def cmd_study(a) -> int:
    from davi.control.study import run_study
    ids = tuple(x.strip() for x in a.controllers.split(",")) if a.controllers else None
    kwargs = {"controllers": ids} if ids else {}
    study = run_study(Path(a.out), a.preset, a.params, a.control, a.jobs, duration=a.duration,
                      log=lambda m: print(m, flush=True), **kwargs)
    bad = [k for k, v in study["controllers"].items() if v["status"] != "completed"]
    return 1 if bad else 0


def _run(a, controller_id, case, **extra) -> tuple[dict, Path]:
    from davi.control.runs import RunSpec, run_one
    from davi.model import interrupt
    label = "passive" if controller_id is None else f"controller_{controller_id}"
    out = Path(a.out)
    spec = RunSpec(label, controller_id, str(out / f"{label}.npz"), a.preset, a.params, a.control, case=case,
                   duration=a.duration, **extra)
    info = run_one(spec)
    print(f"{label}: {info['status']} in {info['wall_time_s']:.1f} s wall -> {info['path']}")
    if info["status"] != "completed":
        print(f"davi-simulate: {info['message']}", file=sys.stderr)
    interrupt.raise_if_requested()         # SIGINT/SIGTERM: the partial result is saved, stop here
    return info, Path(info["path"])


def cmd_tone(a) -> int:
    from davi.control.tone import tone_figures, tone_plot
    from davi.model.results import SimulationResult
    info, path = _run(a, a.controller, "tone", tone_hz=a.frequency, switch_on=a.switch_on)
    res = SimulationResult.load(path)
    figs = tone_figures(res, a.switch_on)
    for ch, db in zip(figs["channels"], figs["attenuation_db"]):
        print(f"  {ch:18s} attenuation {db:+7.2f} dB")
    print(f"  convergence: error level within 1 dB of its final value {figs['convergence_time_s']:.2f} s, "
          f"weights within 10 % of their final value {figs['weights_settling_time_s']:.2f} s after switch-on")
    print("  force amplitudes " + ", ".join(f"{k} {v:.1f} N" for k, v in figs["force_amplitude_n"].items())
          + f"; front/rear ratio {figs['front_to_rear_force_ratio']:.2f}")
    (path.parent / "tone.json").write_text(json.dumps(figs, indent=1))
    print(f"wrote {tone_plot(res, a.switch_on, path.with_name('tone.png'))}")
    return 0 if info["status"] == "completed" else 1


def cmd_run(a) -> int:
    cid = None if a.controller == "passive" else a.controller
    info, _ = _run(a, cid, a.case, tone_hz=a.frequency, switch_on=a.switch_on)
    return 0 if info["status"] == "completed" else 1


def main(argv=None) -> int:
    from davi.control.config import FxlmsParams
    from davi.model.cli_args import field_type, run_main, value_type
    from davi.model.params import RotorLoadParams
    from davi.model.params_base import integer
    frequency = field_type(RotorLoadParams, "tone_hz", "--frequency")
    switch_on = field_type(FxlmsParams, "switch_on_time", "--switch-on")
    ap = argparse.ArgumentParser(prog="davi-simulate", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    st = sub.add_parser("study", help="passive + controllers 1-6 on the 15 -> 19 Hz sweep (Tables 4-6, Fig. 9)")
    _common(st, "results/study")
    st.add_argument("--jobs", type=value_type(integer(1, 256), "--jobs"),
                    help="parallel processes, [1, 256] (default: number of cores)")
    st.add_argument("--controllers", help="comma-separated subset of 1-6 (default all)")
    to = sub.add_parser("tone", help="fixed tone, controller switched on (Fig. 10)")
    _common(to, "results/tone")
    to.add_argument("--frequency", type=frequency, default=17.0, help="bΩ [Hz] (default 17)")
    to.add_argument("--switch-on", type=switch_on, default=4.0, help="controller switch-on time [s] (default 4)")
    to.add_argument("--controller", default="1", help="controller 1-6 (default 1)")
    ru = sub.add_parser("run", help="one scenario, result saved for the viewer")
    _common(ru, "results/run")
    ru.add_argument("--controller", default="passive", help="passive or 1-6")
    ru.add_argument("--case", choices=["sweep", "tone"], help="load case (default: the parameter file's)")
    ru.add_argument("--frequency", type=frequency, help="bΩ of the tone case [Hz]")
    ru.add_argument("--switch-on", type=switch_on, help="controller switch-on time [s]")
    a = ap.parse_args(argv)

    def command():
        if a.cmd == "tone":
            a.duration = a.duration or a.switch_on + 8.0
        _check_inputs(a)
        return {"study": cmd_study, "tone": cmd_tone, "run": cmd_run}[a.cmd](a)
    return run_main("davi-simulate", command, a.debug)


if __name__ == "__main__":
    sys.exit(main())
