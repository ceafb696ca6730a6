"""davi-simulate: the seed's study of the controllers, the switch-on tone case and single runs.

commands:
  study   passive suspension + controllers 1-6 on the 8 kN vertical 15 -> 19 Hz sweep in 10 s:
          Tables 4-6 on the console and in study.json, rms_maps.png, time_histories.png
  tone    a fixed bΩ tone, the controller switched on during the run (the seed's Fig. 10): tone.png
  run     one scenario, saved for the viewer (davi-view --results DIR)
  robustness  the controllers, with the nominal Ŝ, on perturbed aircraft (data/robustness.toml): distributions
  placement   E error accelerometers chosen on the force-limited optimal bound, then run in the loop

bΩ is the blade-passing frequency (number of blades b times the rotor speed Ω), 17 Hz nominal.
Run "davi-simulate COMMAND --help" for the options of each command.

Every command also takes --stop-at S (end the run early, <= the load case's duration) and --path-params FILE
(the controller's Ŝ from another plant); --params FILE selects a flight case, e.g. data/cases/*.toml.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from davi.model.cli_options import add_model_options, add_store_option, add_subparser, parser


TONE_WINDOW_S = 1.0    # tone_figures' attenuation windows before switch-on and at the end


def _common(p, out_default: str, duration_help: str, engine_default: str = "exudyn"):
    from davi.model.cli_args import add_debug, field_type
    from davi.model.params import RotorLoadParams
    add_model_options(p)
    p.add_argument("--control", metavar="FILE",
                   help="controller TOML whose keys override those of data/control.toml shipped with davi "
                        "(default: none)")
    p.add_argument("--out", metavar="DIR", default=out_default, help=f"output folder (default: {out_default})")
    p.add_argument("--duration", metavar="S", type=field_type(RotorLoadParams, "duration", "--duration"),
                   help=duration_help)
    add_store_option(p)
    p.add_argument("--stop-at", metavar="S", type=field_type(RotorLoadParams, "duration", "--stop-at"),
                   help="end the run(s) early at this time [s], <= the load case's duration (default: at the end of the load case)")
    p.add_argument("--path-params", metavar="FILE", help="plant TOML of the controller's secondary-path model Ŝ "
                   "(default: the plant's own; e.g. another payload)")
    add_debug(p)
    from davi.model.params import add_load_factor_option
    add_load_factor_option(p)
    _engine_option(p, engine_default)


def _engine_option(p, default: str):
    from davi.model.engines import ENGINES
    p.add_argument("--engine", metavar="|".join(ENGINES), default=default,
                   help="; ".join(f"{e.name}: {e.summary}" for e in ENGINES.values()) + f" (default: {default})")


def _check_inputs(a) -> None:
    """Input files readable and --out a writable folder, before any work."""
    from davi.model.cli_args import input_file, output_folder
    from davi.model.params_base import ParameterError
    from davi.model.engines import check_engine
    check_engine(a.engine)
    switch_on = getattr(a, "switch_on", None)
    if switch_on is not None and a.duration is not None and switch_on >= a.duration:
        raise ParameterError(f"--switch-on = {switch_on} s must be earlier than the end of the run "
                             f"(--duration = {a.duration} s)")
    if a.cmd == "tone" and (a.switch_on < TONE_WINDOW_S or a.duration - a.switch_on <= TONE_WINDOW_S):
        raise ParameterError(f"tone: --switch-on = {a.switch_on} s needs {TONE_WINDOW_S:g} s before it and more than "
                             f"{TONE_WINDOW_S:g} s after it before --duration = {a.duration} s (the attenuation windows)")
    input_file(a.params, "--params")
    input_file(a.control, "--control")
    input_file(a.path_params, "--path-params")
    output_folder(a.out)


def cmd_study(a) -> int:
    from davi.control.study import run_study
    ids = tuple(x.strip() for x in a.controllers.split(",")) if a.controllers else None
    kwargs = {"controllers": ids} if ids else {}
    study = run_study(Path(a.out), a.preset, a.params, a.control, a.jobs, duration=a.duration,
                      log=lambda m: print(m, flush=True), store=a.store, engine=a.engine,
                      scheduler=a.scheduler,
                      run_options={**_run_options(a), "case": a.case, "load_factor": a.load_factor,
                                   "algorithm": a.algorithm}, **kwargs)
    bad = [k for k, v in study["controllers"].items() if v["status"] != "completed"]
    return 1 if bad else 0


def _run(a, controller_id, case, **extra) -> tuple[dict, Path]:
    from davi.control.runs import RunSpec, run_one
    from davi.model import interrupt
    label = "passive" if controller_id is None else f"controller_{controller_id}"
    out = Path(a.out)
    spec = RunSpec(label, controller_id, str(out / f"{label}.npz"), a.preset, a.params, a.control, case=case,
                   duration=a.duration, store=a.store, engine=a.engine, **_run_options(a),
                   load_factor=a.load_factor, algorithm=a.algorithm, **extra)
    if controller_id is not None:
        print(f"{label}: {_law_line(a, [controller_id])}", flush=True)
    info = run_one(spec)
    print(f"{label}: {info['status']} in {info['wall_time_s']:.1f} s wall -> {info['path']}")
    if info["status"] != "completed":
        print(f"davi-simulate: {info['message']}", file=sys.stderr)
    for w in info.get("warnings", []):
        print(f"davi-simulate: warning: {w}", file=sys.stderr)
    interrupt.raise_if_requested()         # SIGINT/SIGTERM: the partial result is saved, stop here
    return info, Path(info["path"])


def _run_options(a) -> dict:
    return {"stop_at": a.stop_at, "path_params": a.path_params}


def _law_line(a, controller_ids) -> str:
    """The console header: the law each controller runs (the files' or --algorithm)."""
    from davi.control.config import controller_algorithm, load_control
    control = load_control(a.control, a.params, a.algorithm)
    laws = {cid: controller_algorithm(control, cid) for cid in controller_ids}
    if len(set(laws.values())) == 1:
        return f"law: {next(iter(laws.values()))}"
    return "laws: " + ", ".join(f"controller {c} {law}" for c, law in laws.items())


def cmd_tone(a) -> int:
    from davi.control.tone import format_tone, tone_figures, tone_plot
    from davi.model.results import SimulationResult
    info, path = _run(a, a.controller, "tone", tone_hz=a.frequency, switch_on=a.switch_on)
    res = SimulationResult.load(path)
    from davi.control.config import load_control
    from davi.control.metrics import zone_points
    zones = zone_points(load_control(a.control, a.params, a.algorithm).zones, res.sensor_names)
    figs = {"algorithm": res.meta.get("algorithm"), **tone_figures(res, a.switch_on, zones=zones)}
    if res.meta.get("supervisor") is not None:
        figs["supervisor"] = res.meta["supervisor"]
    print(format_tone(figs))
    (path.parent / "tone.json").write_text(json.dumps(figs, indent=1))
    if a.json:
        _write_json(Path(a.json), figs)
        print(f"wrote {a.json}")
    print(f"wrote {tone_plot(res, a.switch_on, path.with_name('tone.png'))}")
    return 0 if info["status"] == "completed" else 1


def _write_json(path: Path, data: dict) -> None:
    """Write ``data`` to ``path`` (its folder created); a ParameterError naming --json if that fails."""
    from davi.model.params_base import ParameterError
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(data, indent=1))
    except OSError as exc:
        raise ParameterError(f"tone --json {path}: cannot write ({exc.strerror})") from None


def cmd_run(a) -> int:
    cid = None if a.controller == "passive" else a.controller
    info, _ = _run(a, cid, a.case, tone_hz=a.frequency, switch_on=a.switch_on)
    return 0 if info["status"] == "completed" else 1


def build_parser():
    from davi.control.config import FxlmsParams
    from davi.model.cli_args import field_type
    from davi.model.params import RotorLoadParams
    from davi.control import cli_scale
    frequency = field_type(RotorLoadParams, "tone_hz", "--frequency")
    switch_on = field_type(FxlmsParams, "switch_on_time", "--switch-on")
    ap = parser("davi-simulate", __doc__)
    sub = ap.add_subparsers(dest="cmd", required=True, metavar="{study,tone,run,robustness,placement}")
    st = add_subparser(sub, "study", "passive + controllers 1-6 on the 15 -> 19 Hz sweep (Tables 4-6, Fig. 9)")
    _common(st, "results/study", "the load case's duration [s]: a sweep still runs 15 -> 19 Hz, at the rate "
                                  "that follows (default: data/loads.toml's, 10 s)")
    cli_scale.add_cluster_options(st)
    cli_scale.add_algorithm_option(st)
    st.add_argument("--controllers", metavar="LIST", help="comma-separated controller ids 1-6 or names of "
                    "[controllers.NAME] tables of the --control file (default: 1,2,3,4,5,6)")
    st.add_argument("--case", choices=["sweep", "tone", "profile"],
                    help="load case (default: the parameter file's; the seed's sweep unless --params says otherwise)")
    to = add_subparser(sub, "tone", "fixed bΩ tone, controller switched on during the run (Fig. 10)")
    _common(to, "results/tone", "simulated time [s] (default: switch-on time + 8 s)")
    to.add_argument("--frequency", metavar="HZ", type=frequency, default=17.0, help="bΩ of the tone [Hz] (default: 17)")
    to.add_argument("--switch-on", metavar="S", type=switch_on, default=4.0,
                    help="controller switch-on time [s] (default: 4)")
    to.add_argument("--controller", metavar="ID", default="1", help="controller 1-6 (default: 1)")
    cli_scale.add_algorithm_option(to)
    to.add_argument("--json", metavar="PATH", help="also write the tone figures (attenuation_db per error sensor, "
                    "time_to_20db_s, time_to_20db_raw_s, weights_settling_time_s, ...) to PATH (default: only "
                    "OUT/tone.json)")
    ru = add_subparser(sub, "run", "one scenario, result saved for the viewer")
    _common(ru, "results/run", "simulated time [s] (default: the load case's, 10 s)")
    ru.add_argument("--controller", metavar="ID", default="passive", help="passive or 1-6 (default: passive)")
    cli_scale.add_algorithm_option(ru)
    ru.add_argument("--case", choices=["sweep", "tone", "profile"],
                    help="load case (default: data/loads.toml's, sweep 15 -> 19 Hz; profile: rotor_load.speed_profile, "
                         "e.g. --params data/cases/nr_transition.toml)")
    ru.add_argument("--frequency", metavar="HZ", type=frequency,
                    help="bΩ of the tone case [Hz] (default: data/loads.toml's, 17)")
    ru.add_argument("--switch-on", metavar="S", type=switch_on,
                    help="controller switch-on time [s] (default: control.toml fxlms.switch_on_time, 0)")
    cli_scale.add_parsers(sub, _common, add_subparser)
    return ap


def main(argv=None) -> int:
    from davi.model.cli_args import run_main
    a = build_parser().parse_args(argv)

    def command():
        if a.cmd == "tone":
            a.duration = a.duration or a.switch_on + 8.0
        _check_inputs(a)
        if a.cmd in ("robustness", "placement"):
            from davi.control import cli_scale
            options = {**_run_options(a), "case": a.case, "load_factor": a.load_factor, "duration": a.duration}
            if a.cmd == "robustness" and a.algorithm is not None:
                options["algorithm"] = a.algorithm
            return getattr(cli_scale, f"cmd_{a.cmd}")(a, options)
        return {"study": cmd_study, "tone": cmd_tone, "run": cmd_run}[a.cmd](a)
    return run_main("davi-simulate", command, a.debug)


if __name__ == "__main__":
    sys.exit(main())
