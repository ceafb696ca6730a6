"""The figures of every command's JSON on the coarse preset, to check that a change keeps them.

Runs, with the Python this script is started with (its venv's davi), in a temporary folder:

  davi-simulate study --preset coarse --engine linear
  davi-simulate study --preset coarse --engine exudyn        (left out with --no-exudyn)
  davi-simulate tone --preset coarse --engine linear
  davi-simulate robustness --preset coarse --samples 4
  davi-simulate placement --preset coarse --count 2

and collects every numeric leaf of their JSON outputs (study.json, tone.json, robustness.json,
placement.json) into one flat map {"command/json.path": value}. Timings (wall and CPU times,
phase clocks), paths, hashes, provenance and dates are left out: they change from run to run.

  python benchmarks/reference_figures.py --write REF.json     # the reference of this checkout
  python benchmarks/reference_figures.py --compare REF.json   # every figure off by > 1e-6 relative; exit 1 if any

Run it from the checkout to measure (its cwd); the plant cache is $DAVI_CACHE's as for any command.
"""
from __future__ import annotations

import argparse
import json
import math
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

RTOL = 1e-6
# a key segment naming a timing, a hash or provenance: not a figure of the physics (paths and dates are strings)
SKIP = re.compile(r"wall|cpu|elapsed|timing|hash|sha256|provenance|version|^date$|^created$")

COMMANDS = {
    "study_linear": (["study", "--engine", "linear"], "study.json"),
    "study_exudyn": (["study", "--engine", "exudyn"], "study.json"),
    "tone_linear": (["tone", "--engine", "linear"], "tone.json"),
    "robustness": (["robustness", "--samples", "4"], "robustness.json"),
    "placement": (["placement", "--count", "2"], "placement.json"),
}


def leaves(node, prefix: str, out: dict) -> dict:
    """Every numeric leaf of ``node`` as out[prefix.key.index] = float (bools as 0/1, None kept, and
    the runs' ``status`` strings)."""
    if isinstance(node, dict):
        for k, v in node.items():
            if not SKIP.search(str(k)):
                leaves(v, f"{prefix}.{k}", out)
    elif isinstance(node, list):
        for i, v in enumerate(node):
            leaves(v, f"{prefix}[{i}]", out)
    elif isinstance(node, (bool, int, float)):
        out[prefix] = float(node)
    elif node is None or prefix.endswith(".status"):      # a figure left undefined; a run's outcome
        out[prefix] = node
    return out


def run_commands(names: list[str], jobs: int) -> dict:
    figures = {}
    with tempfile.TemporaryDirectory(prefix="davi-reference-") as tmp:
        for name in names:
            args, json_name = COMMANDS[name]
            out = Path(tmp) / name
            cmd = [sys.executable, "-m", "davi.control.cli", *args, "--preset", "coarse", "--out", str(out)]
            if args[0] in ("study", "robustness", "placement"):
                cmd += ["--jobs", str(jobs)]
            t0 = time.perf_counter()
            print("$ " + " ".join(cmd[1:]), file=sys.stderr, flush=True)
            proc = subprocess.run(cmd, capture_output=True, text=True)
            print(f"  exit {proc.returncode} in {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
            path = out / json_name
            if not path.exists():
                sys.stderr.write(proc.stdout[-3000:] + proc.stderr[-3000:])
                raise SystemExit(f"reference_figures: {name} wrote no {json_name} (exit {proc.returncode})")
            leaves(json.loads(path.read_text()), name + "/" + json_name.removesuffix(".json"), figures)
            figures[f"{name}/exit_code"] = float(proc.returncode)
    return figures


def differences(new: dict, ref: dict, rtol: float = RTOL) -> list[str]:
    out = []
    for k in sorted(set(ref) | set(new)):
        if k not in new:
            out.append(f"missing  {k} (reference {ref[k]!r})")
        elif k not in ref:
            out.append(f"new      {k} = {new[k]!r}")
        else:
            a, b = new[k], ref[k]
            if not (isinstance(a, float) and isinstance(b, float)):
                if a != b:
                    out.append(f"differs  {k}: {a!r} against {b!r}")
                continue
            same = (math.isnan(a) and math.isnan(b)) or a == b or abs(a - b) <= rtol * max(abs(a), abs(b))
            if not same:
                rel = abs(a - b) / max(abs(a), abs(b))
                out.append(f"differs  {k}: {a!r} against {b!r} (relative {rel:.3g})")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.strip().partition("\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--write", metavar="FILE", help="write the figures of this checkout to FILE")
    g.add_argument("--compare", metavar="FILE", help="compare this checkout's figures with FILE")
    ap.add_argument("--no-exudyn", action="store_true", help="leave out the Exudyn study (slow)")
    ap.add_argument("--only", metavar="LIST", help=f"comma-separated subset of {','.join(COMMANDS)}")
    ap.add_argument("--jobs", type=int, default=2, help="Dask workers of study, robustness, placement (default: 2)")
    a = ap.parse_args(argv)
    names = a.only.split(",") if a.only else [n for n in COMMANDS if not (a.no_exudyn and n == "study_exudyn")]
    bad = [n for n in names if n not in COMMANDS]
    if bad:
        ap.error(f"--only: unknown {bad}; choose from {list(COMMANDS)}")
    figures = run_commands(names, a.jobs)
    if a.write:
        Path(a.write).write_text(json.dumps(figures, indent=0, sort_keys=True))
        print(f"wrote {len(figures)} figures to {a.write}")
        return 0
    ref = json.loads(Path(a.compare).read_text())
    ref = {k: v for k, v in ref.items() if k.split("/", 1)[0] in names}
    diff = differences(figures, ref)
    print("\n".join(diff) if diff else f"{len(figures)} figures: no difference beyond {RTOL:g} relative")
    return 1 if diff else 0


if __name__ == "__main__":
    sys.exit(main())
