"""``davi-view``: serve modes, transfer functions, RMS maps and run playback in the browser.

The scene comes from ``--scene PATH`` or, without it, from the producer run as a
subprocess (``python -m davi.model.cli scene --preset P``; its last stdout line is
the scene path), so that exudyn never loads into this process.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

from .artifacts import ArtifactError, load_results_dir, load_scene

PLAIN_ENV = "DAVI_VIEW_PLAIN"


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="davi-view", description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="default", choices=("coarse", "default"),
                        help="model preset whose scene is built or reused (default: default)")
    parser.add_argument("--results", type=Path, default=None,
                        help="folder of result files (<label>.npz) from davi-simulate")
    parser.add_argument("--scene", type=Path, default=None,
                        help="scene file to show (skips the producer)")
    parser.add_argument("--host", default="127.0.0.1", help="address to serve on (default 127.0.0.1)")
    parser.add_argument("--port", type=int, default=8080, help="port (a busy one is replaced)")
    parser.add_argument("--plain", action="store_true",
                        help=f"no environment map, no shadows (also ${PLAIN_ENV}=1)")
    parser.add_argument("--duration", type=float, default=None, help=argparse.SUPPRESS)
    return parser.parse_args(argv)


def produce_scene(preset: str) -> Path | None:
    """Run the scene producer in a subprocess, echo its progress; None (with a message) on failure."""
    cmd = [sys.executable, "-m", "davi.model.cli", "scene", "--preset", preset]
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


def main(argv=None) -> int:
    args = parse_args(argv)
    scene_path = args.scene or produce_scene(args.preset)
    if scene_path is None:
        return 2
    try:
        scene = load_scene(scene_path)
    except ArtifactError as exc:
        print(f"davi-view: cannot show the scene: {exc}", file=sys.stderr)
        return 2
    results, problems = load_results_dir(args.results, scene)
    for problem in problems:
        print(f"davi-view: problem: {problem}", file=sys.stderr)
    print(f"davi-view: scene {scene_path} ({scene.n} coordinates, "
          f"{len(scene.frequencies_hz)} modes); {len(results)} result(s)"
          + (f" from {args.results}" if args.results else ""), flush=True)
    from .app import ViewerApp   # viser import only once the inputs are known to be fine

    plain = args.plain or os.environ.get(PLAIN_ENV, "") not in ("", "0")
    app = ViewerApp(scene, results, problems, host=args.host, port=args.port, plain=plain).start()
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
