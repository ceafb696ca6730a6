"""The goal table of the control laws on a fleet, faults and events: every row from davi's own commands.

    python benchmarks/bench_fleet.py [--preset coarse|default] [--samples 200] [--seed 0]
                                     [--laws fxlms,estimator,selftuning] [--out results/bench_fleet]
                                     [--skip robustness,own,tone,study]

For each law: ``davi-simulate robustness`` (controllers 1 and 3, the nominal model and, for the
``p50 against own`` row, ``--controller-model own``), the 17 Hz switch-on tone of controller 3 with no
fault, a dead actuator FR, a dead error sensor fitting_FR and a cabin mass of -1000 kg at 8 s, and the
default study (linear engine). Prints one table, laws side by side, and writes ``fleet.json`` in the
output folder. The commands it runs are printed as they start.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

FAULTS = {
    "none": "",
    "dead actuator FR": '[[faults]]\nkind = "actuator"\ntarget = "FR"\nat_s = 8.0\n',
    "dead sensor fitting_FR": '[[faults]]\nkind = "sensor"\ntarget = "fitting_FR"\nat_s = 8.0\n',
    "cabin -1000 kg": '[[events]]\nkind = "mass"\nzone = "cabin"\ndelta_kg = -1000.0\nat_s = 8.0\n',
}


def run(args: list[str]) -> None:
    cmd = [sys.executable, "-m", "davi.control.cli", *args]
    print("$ davi-simulate " + " ".join(args), file=sys.stderr, flush=True)
    subprocess.run(cmd, check=False, stdout=subprocess.DEVNULL)


def robustness(out: Path, preset: str, samples: int, seed: int, law: str, model: str) -> dict:
    folder = out / f"robustness-{law}-{model}"
    run(["robustness", "--preset", preset, "--samples", str(samples), "--seed", str(seed), "--algorithm", law,
         "--controller-model", model, "--out", str(folder)])
    path = folder / "robustness.json"
    return json.loads(path.read_text())["controllers"] if path.exists() else {}


def tones(out: Path, preset: str, law: str) -> dict:
    figures = {}
    for name, text in FAULTS.items():
        folder = out / f"tone-{law}-{name.replace(' ', '_')}"
        args = ["tone", "--preset", preset, "--engine", "linear", "--frequency", "17", "--controller", "3",
                "--switch-on", "2", "--duration", "14", "--algorithm", law, "--out", str(folder)]
        if text:
            folder.mkdir(parents=True, exist_ok=True)
            (folder / "case.toml").write_text(text)
            args += ["--params", str(folder / "case.toml")]
        run(args)
        path = folder / "tone.json"
        figures[name] = json.loads(path.read_text()) if path.exists() else {}
    return figures


def study(out: Path, preset: str, law: str) -> dict:
    folder = out / f"study-{law}"
    run(["study", "--preset", preset, "--engine", "linear", "--algorithm", law, "--controllers", "1,3",
         "--out", str(folder)])
    path = folder / "study.json"
    return json.loads(path.read_text())["controllers"] if path.exists() else {}


def fmt(x, spec="{:+.1f}") -> str:
    return "-" if x is None else spec.format(x)


def rows(fig: dict) -> list[tuple[str, str]]:
    """(figure, value) rows of one law."""
    out = []
    for cid in ("1", "3"):
        r, own = fig.get("robustness", {}).get(cid, {}), fig.get("own", {}).get(cid, {})
        g = r.get("global_change_pct", {})
        out += [(f"runaways, controller {cid}", fmt(r.get("diverged_fraction"), "{:.1%}")),
                (f"worse than passive, controller {cid}", fmt(r.get("worse_than_passive_fraction"), "{:.1%}")),
                (f"global change p50 / p95 [%], controller {cid}", f"{fmt(g.get('p50'))} / {fmt(g.get('p95'))}"),
                (f"max force p95 [N], controller {cid}", fmt(r.get("max_force_n", {}).get("p95"), "{:.0f}")),
                (f"p50 own model [%], controller {cid}", fmt(own.get("global_change_pct", {}).get("p50"))),
                (f"supervisor interventions p50 / max, controller {cid}",
                 f"{fmt(r.get('supervisor_interventions', {}).get('p50'), '{:.0f}')} / "
                 f"{fmt(r.get('supervisor_interventions', {}).get('max'), '{:.0f}')}"),
                (f"probe global RMS p95 [% of passive], controller {cid}",
                 fmt(r.get("probe_global_rms_pct", {}).get("p95"), "{:.2f}"))]
        s = fig.get("study", {}).get(cid, {})
        out.append((f"nominal study global change [%], controller {cid}",
                    fmt(s.get("rms_change_pct", {}).get("global"))))
    for name, t in fig.get("tone", {}).items():
        z = t.get("zone_attenuation_db", {})
        out.append((f"tone 17 Hz, {name}: global [dB], time to 20 dB [s]",
                    f"{fmt(z.get('global'))}, {fmt(t.get('time_to_20db_s'), '{:.2f}')}"))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--preset", default="default")
    ap.add_argument("--samples", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--laws", default="fxlms,estimator,selftuning")
    ap.add_argument("--out", default="results/bench_fleet")
    ap.add_argument("--skip", default="", help="comma-separated parts to leave out: robustness, own, tone, study")
    a = ap.parse_args()
    out, skip = Path(a.out), set(filter(None, a.skip.split(",")))
    out.mkdir(parents=True, exist_ok=True)
    figures = {}
    for law in a.laws.split(","):
        fig = {}
        if "robustness" not in skip:
            fig["robustness"] = robustness(out, a.preset, a.samples, a.seed, law, "nominal")
        if "own" not in skip:
            fig["own"] = robustness(out, a.preset, a.samples, a.seed, law, "own")
        if "tone" not in skip:
            fig["tone"] = tones(out, a.preset, law)
        if "study" not in skip:
            fig["study"] = study(out, a.preset, law)
        figures[law] = fig
    (out / "fleet.json").write_text(json.dumps(figures, indent=1))
    table = {law: dict(rows(fig)) for law, fig in figures.items()}
    names = list(next(iter(table.values())))
    width = max(len(n) for n in names)
    print(f"{'figure':{width}s}  " + "  ".join(f"{law:>18s}" for law in table))
    for n in names:
        print(f"{n:{width}s}  " + "  ".join(f"{table[law].get(n, '-'):>18s}" for law in table))
    return 0


if __name__ == "__main__":
    sys.exit(main())
