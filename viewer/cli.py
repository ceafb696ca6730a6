"""davi-view: modes, transfer functions, RMS maps and run playback of davi in the browser.

The scene comes from --scene PATH or, without it, from the producer run as a subprocess
in an isolated interpreter (python -I -m davi.model.cli scene --preset P [--params FILE]:
a davi/ folder in the working directory cannot shadow the installed code; its last stdout
line is the scene path), so that exudyn never loads into this process. The producer reuses
the cached scene, or rebuilds it when the plant, the model code or the file changed or was
damaged.

A busy --port is refused (an ssh tunnel to it would reach another server); --port 0 picks a
free one and prints it. Results computed on another plant than the scene's (plant_hash) are
shown but flagged. Bad input exits 2 with its message; an internal error exits 1 (traceback
with --debug). On a remote machine, forward the port and open http://127.0.0.1:8080 locally:
ssh -L 8080:127.0.0.1:8080 HOST
"""
from __future__ import annotations

import argparse
import ipaddress
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

from .artifacts import ArtifactError, load_scene

PLAIN_ENV = "DAVI_VIEW_PLAIN"
LISTING_BUDGET_S = 4.0    # results listed before serving; the rest are listed while the page serves


def parse_args(argv=None) -> argparse.Namespace:
    return build_parser().parse_args(argv)


def build_parser() -> argparse.ArgumentParser:
    first, _, rest = __doc__.partition("\n")
    parser = argparse.ArgumentParser(prog="davi-view", description=first, epilog=rest.strip(),
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--preset", default="default", choices=("default", "coarse"),
                        help="model preset whose scene is built or reused: default (the full fuselage "
                             "mesh) or coarse (a fast mesh) (default: default)")
    parser.add_argument("--results", metavar="DIR", type=Path, default=None,
                        help="folder of result files (<label>.npz) from davi-simulate "
                             "(default: none, modes and transfer functions only)")
    parser.add_argument("--scene", metavar="PATH", type=Path, default=None,
                        help="scene file to show (default: built or reused by davi-model scene)")
    parser.add_argument("--host", default="127.0.0.1", help="address to serve on (default: 127.0.0.1)")
    parser.add_argument("--params", metavar="FILE", type=Path, default=None,
                        help="TOML file overriding plant parameters, as given to davi-simulate (default: none)")
    parser.add_argument("--port", type=int, default=8080,
                        help="port (default: 8080; a busy one is refused; 0 picks a free one)")
    parser.add_argument("--debug", action="store_true", help="show the traceback of an internal error (default: off)")
    parser.add_argument("--plain", action="store_true",
                        help=f"the light scene (no environment map, no shadows) in every tab, also on a GPU "
                             f"(also ${PLAIN_ENV}=1) (default: off: each tab on software WebGL gets it, "
                             "one on a GPU the full scene)")
    parser.add_argument("--duration", type=float, default=None, help=argparse.SUPPRESS)
    parser.add_argument("--load-factor", type=float, default=None, metavar="N",
                        help="flight load factor n in [0, 4] of the scene's plant (default: [flight] load_factor)")
    return parser


class ViewerInputError(Exception):
    """Bad input of davi-view (a busy port, a bad port number, ...): message only, exit 2."""


def produce_scene(preset: str, params: Path | None = None, load_factor: float | None = None) -> Path | None:
    """Run the scene producer in an isolated subprocess, echo its progress; None (with a message) on failure."""
    cmd = [sys.executable, "-I", "-m", "davi.model.cli", "scene", "--preset", preset]
    if params is not None:
        cmd += ["--params", str(params)]
    if load_factor is not None:
        cmd += ["--load-factor", repr(load_factor)]
    print(f"davi-view: building or reusing the scene: {' '.join(cmd[1:])}", flush=True)
    try:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
    except OSError as exc:
        print(f"davi-view: cannot start the scene producer: {exc}", file=sys.stderr)
        return None
    last = ""
    for line in proc.stdout:
        line = line.rstrip("\n")
        if line.strip():
            print(f"  {line}", flush=True)
            last = line.strip()
    if proc.wait() != 0 or not last:
        print(f"davi-view: the scene producer failed (exit code {proc.returncode}); "
              "build the model first or pass --scene PATH", file=sys.stderr)
        return None
    return Path(last)


def check_address(host: str, port: int) -> None:
    """Refuse a port outside 0..65535 or one already in use; warn when serving beyond this machine."""
    if not 0 <= port <= 65535:
        raise ViewerInputError(f"--port {port}: must be in [0, 65535] (0: a free one)")
    try:
        local = ipaddress.ip_address(host).is_loopback
    except ValueError:
        local = host == "localhost"
    if not local:
        print(f"davi-view: warning: --host {host} serves an unauthenticated page to every machine that can "
              "reach this one; prefer the default 127.0.0.1 with an ssh tunnel (ssh -L 8080:127.0.0.1:8080 host)",
              file=sys.stderr, flush=True)
    if port == 0:
        return
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)   # as the server binds
        try:
            probe.bind((host, port))
        except OSError as exc:
            raise ViewerInputError(f"--port {port} on {host} is not free ({exc.strerror}): another server "
                                   "(an older davi-view?) listens there; stop it, choose another --port, "
                                   "or --port 0 for a free one") from None


def main(argv=None) -> int:
    args = parse_args(argv)
    try:
        return _main(args)
    except ViewerInputError as exc:
        print(f"davi-view: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:  # noqa: BLE001 - internal error: own message, traceback behind --debug
        if args.debug:
            import traceback
            traceback.print_exc()
        print(f"davi-view: internal error: {type(exc).__name__}: {exc}"
              + ("" if args.debug else " (run with --debug for the traceback)"), file=sys.stderr)
        return 1


def _main(args) -> int:
    check_address(args.host, args.port)
    if args.load_factor is not None and not 0.0 <= args.load_factor <= 4.0:
        raise ViewerInputError(f"--load-factor = {args.load_factor!r} is outside the allowed range [0, 4]")
    if args.params is not None and not args.params.is_file():
        raise ViewerInputError(f"--params {args.params}: no such file")
    scene_path = args.scene or produce_scene(args.preset, args.params, args.load_factor)
    if scene_path is None:
        return 2
    try:
        scene = load_scene(scene_path)
    except ArtifactError as exc:
        print(f"davi-view: cannot show the scene: {exc}", file=sys.stderr)
        return 2
    from .results_store import ResultStore, print_progress, read_headers, result_paths
    paths, problems = result_paths(args.results)
    headers, remaining, deadline = [], paths, time.monotonic() + LISTING_BUDGET_S
    while remaining and (not headers or time.monotonic() < deadline):   # the rest: read while serving
        more, more_problems, remaining = read_headers(remaining, scene, print_progress, deadline)
        headers += more
        problems += more_problems
    from .studies import load_studies
    studies, study_problems = load_studies(args.results)
    problems = list(problems) + study_problems
    for problem in problems:
        print(f"davi-view: problem: {problem}", file=sys.stderr)
    print(f"davi-view: scene {scene_path} ({scene.n} coordinates, "
          f"{len(scene.frequencies_hz)} modes); {len(headers)} result(s)"
          + (f" from {args.results} (each read when first shown)" if args.results else "")
          + (f"; listing {len(remaining)} more while serving" if remaining else ""), flush=True)
    from .app import ViewerApp   # viser import only once the inputs are known to be fine

    plain = args.plain or os.environ.get(PLAIN_ENV, "") not in ("", "0")
    app = ViewerApp(scene, ResultStore(headers, scene), problems, host=args.host, port=args.port, plain=plain,
                    studies=studies, zones=studies.get("zones"))
    if args.port and app.port != args.port:      # taken between the check and the start
        app.stop()
        raise ViewerInputError(f"--port {args.port} on {args.host} was taken meanwhile; choose another or use --port 0")
    app.start()
    if remaining:
        app.list_in_background(remaining)
    print(f"davi-view: serving on {app.url}", flush=True)
    try:
        deadline = None if args.duration is None else time.monotonic() + args.duration
        while deadline is None or time.monotonic() < deadline:
            time.sleep(0.2)
    except KeyboardInterrupt:
        pass
    finally:
        app.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
