"""Benchmark of davi-view on a folder of many results: start-up until it serves, its memory, and the
time to show a run the first time (it is read then) and again (in memory).

Writes N synthetic results (n = 150 coordinates, a ~6k-vertex fuselage, 2 s at 250 Hz each) to a
temporary folder, starts ``davi-view --scene S --results DIR --port 0 --plain`` as a subprocess and
times it until it prints its URL; reads its peak RSS from /proc while it serves.

    .venv/bin/python benchmarks/bench_viewer_scale.py [--results 500]
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "viewer"))
import viewer_synthetic  # noqa: E402
from bench_viewer import print_table, serve  # noqa: E402

from davi.viewer.app import ViewerApp  # noqa: E402
from davi.viewer.artifacts import load_scene  # noqa: E402
from davi.viewer.results_store import ResultStore, scan_results_dir  # noqa: E402


def write_folder(folder: Path, count: int) -> Path:
    scene = viewer_synthetic.make_scene(subdivisions=5, n=150)
    scene_path = viewer_synthetic.save(folder / "scene_synthetic.npz", scene)
    results = folder / "results"
    results.mkdir()
    for i in range(count):
        label = "passive" if i == 0 else f"controller {i}"
        raw, _ = viewer_synthetic.make_result(scene, label, 1.0 / (1 + i % 7), duration=2.0, dt=4e-3, seed=i)
        viewer_synthetic.save(results / f"run_{i:04d}.npz", raw)
    return scene_path


def show_times(scene_path: Path, results: Path) -> tuple[float, float, float]:
    """(listing [s], first showing of a run [s], showing it again [s]) in-process."""
    scene = load_scene(scene_path)
    t0 = time.perf_counter()
    headers, _ = scan_results_dir(results, scene)
    listing = time.perf_counter() - t0
    app = ViewerApp(scene, ResultStore(headers, scene), port=0, plain=True)
    try:
        app.set_view("run playback")
        t0 = time.perf_counter()
        app.select_run(len(headers) // 2)
        first = time.perf_counter() - t0
        app.select_run(1)
        t0 = time.perf_counter()
        app.select_run(len(headers) // 2)
        again = time.perf_counter() - t0
    finally:
        app.stop()
    return listing, first, again


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=int, default=500)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        scene_path = write_folder(Path(tmp), args.results)
        results = Path(tmp) / "results"
        size_mb = sum(p.stat().st_size for p in results.iterdir()) / 1e6
        rows = [("folder", f"{args.results} results, {size_mb:.0f} MB, written in {time.perf_counter() - t0:.1f} s")]
        seconds, rss = serve(scene_path, results)
        rows.append(("davi-view start until it serves", f"{seconds:.2f} s (target <= 10 s)"))
        rows.append(("its peak RSS then", f"{rss:.0f} MB"))
        listing, first, again = show_times(scene_path, results)
        rows.append(("listing the folder (headers only)", f"{listing:.2f} s"))
        rows.append(("showing a run the first time (read, plot)", f"{1e3 * first:.0f} ms"))
        rows.append(("showing it again (in memory)", f"{1e3 * again:.0f} ms"))
    print_table(rows)


if __name__ == "__main__":
    main()
