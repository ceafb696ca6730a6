"""Cold and cached fuselage reduction time, node and mode counts, CB check, per preset.

Run: ``python benchmarks/bench_reduction.py [preset ...]`` (default: coarse default). Uses a
fresh temporary cache directory, so the first call of each preset is really cold.
"""
from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from davi.model import craig_bampton as cb
from davi.model import fuselage as fz


def bench(preset: str, cache: Path) -> dict:
    """Times [s] and sizes of one preset: cold reduction, cached reduction, cold check."""
    p = fz.load_fuselage_params(preset=preset)
    t0 = time.perf_counter()
    red = cb.reduce_fuselage(p, cache_dir=cache, log=lambda msg: None)
    t1 = time.perf_counter()
    cb.reduce_fuselage(p, cache_dir=cache, log=lambda msg: None)
    t2 = time.perf_counter()
    check = cb.craig_bampton_check(red, cache_dir=cache, log=lambda msg: None)
    t3 = time.perf_counter()
    return {"preset": preset, "nodes": red.n_nodes, "modes": red.modes.shape[1], "mass": red.mass,
            "cold": t1 - t0, "cached": t2 - t1, "check": t3 - t2, "n_below_40": len(check["full_hz"]),
            "cb_err": check["max_rel_error"], "full_hz": check["full_hz"],
            "nose": check["nose_energy_fraction"]}


def main(argv: list[str] | None = None) -> None:
    presets = (argv if argv is not None else sys.argv[1:]) or ["coarse", "default"]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for preset in presets:
            rows.append(bench(preset, Path(tmp)))
    print(f"{'preset':8} {'nodes':>6} {'modes':>5} {'mass kg':>8} {'cold s':>7} {'cached s':>8} "
          f"{'check s':>7} {'n<40Hz':>6} {'CB err %':>8}")
    for r in rows:
        print(f"{r['preset']:8} {r['nodes']:6d} {r['modes']:5d} {r['mass']:8.1f} {r['cold']:7.1f} "
              f"{r['cached']:8.2f} {r['check']:7.1f} {r['n_below_40']:6d} {100 * r['cb_err']:8.3f}")
    for r in rows:
        modes = ", ".join(f"{f:.2f}" + ("*" if n > 0.45 else "") for f, n in zip(r["full_hz"], r["nose"]))
        print(f"{r['preset']}: full FE free-free [Hz] (* nose energy > 45 %): {modes}")


if __name__ == "__main__":
    main()
