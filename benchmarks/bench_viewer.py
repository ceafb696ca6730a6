"""Benchmark of davi-view on a synthetic ~6k-vertex fuselage with n = 150 coordinates.

Measures: server-side time per animation frame (mode view and run playback; goal
<= 2 ms), vertex updates per second delivered to one headless chromium client
(message windows viser sends it), the tab's repaint rate, and start-up time of
``davi-view --scene`` until it prints its URL. Prints a table.

    .venv/bin/python benchmarks/bench_viewer.py [--frames 300] [--seconds 5]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "viewer"))
import viewer_synthetic  # noqa: E402

from davi.viewer import geometry  # noqa: E402
from davi.viewer.app import ViewerApp  # noqa: E402
from davi.viewer.artifacts import load_scene  # noqa: E402
from davi.viewer.results_store import ResultStore, scan_results_dir  # noqa: E402

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--no-first-run"]


def frame_times(app: ViewerApp, view: str, frames: int) -> np.ndarray:
    """Wall time [ms] of ``frames`` calls of app.tick in ``view`` (no client connected)."""
    app.panels.view.value = view
    if view == "run playback":
        app.panels.run.value = app.store.options[-1]
        app.panels.run_playing.value = True
    out = []
    for _ in range(frames):
        t0 = time.perf_counter()
        app.tick(1 / 30)
        out.append(1e3 * (time.perf_counter() - t0))
    return np.array(out)


def marker_ms(app: ViewerApp, repeats: int = 20) -> float:
    """Cost [ms] of one time-marker redraw of the run plot (image copy + encode + send)."""
    from davi.viewer import plots

    t0 = time.perf_counter()
    for i in range(repeats):
        app.panels.run_plot.image = plots.mark_time(app.run_view(len(app.store) - 1)[1], 0.05 * i)
    return 1e3 * (time.perf_counter() - t0) / repeats


def matvec_ms(scene, result, repeats: int = 200) -> float:
    stack = geometry.stack_scene(scene)
    t0 = time.perf_counter()
    for i in range(repeats):
        geometry.deformed_vertices(stack.rest, stack.C, result.q[i % len(result.q)], 1.0)
    return 1e3 * (time.perf_counter() - t0) / repeats


def _count_windows(stamps: list) -> bool:
    """Record the time of every message window viser hands to a websocket (viser internals;
    False if they moved). Windows are yielded once the previous send has completed, so their
    rate is the rate of updates delivered to the client's socket."""
    try:
        from viser.infra import _async_message_buffer as amb
    except ImportError:
        return False
    original = amb.AsyncMessageBuffer.window_generator

    def counting(self, *args, **kwargs):
        gen = original(self, *args, **kwargs)

        async def wrapped():
            async for window in gen:
                if any(type(m).__name__ == "SceneNodeUpdateMessage" for m in window):
                    stamps.append(time.perf_counter())
                yield window
        return wrapped()

    amb.AsyncMessageBuffer.window_generator = counting
    return True


def client_rates(app: ViewerApp, seconds: float, stamps: list, counting: bool):
    """(vertex updates sent to one headless chromium tab per s, its repaints per s);
    None if chromium is missing."""
    if not os.path.exists(CHROMIUM):
        return None
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        page = browser.new_page(viewport={"width": 1200, "height": 800})
        page.goto(app.url)
        page.wait_for_selector("canvas", timeout=60_000)
        app.panels.view.value = "modes"
        time.sleep(2.0)
        page.evaluate("window.__n = 0; (function f() { window.__n++; requestAnimationFrame(f); })()")
        stamps.clear()
        time.sleep(seconds)
        repaints = page.evaluate("window.__n") / seconds
        updates = len(stamps) / seconds if counting else float("nan")
        browser.close()
    return updates, repaints


def serve(scene_path: Path, results: Path) -> tuple[float, float]:
    """(seconds from launching davi-view --scene until it prints its URL, its peak RSS [MB] then)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "davi.viewer.cli", "--scene", str(scene_path),
                             "--results", str(results), "--port", "0", "--plain"],
                            stdout=subprocess.PIPE, text=True)
    try:
        for line in proc.stdout:
            if "serving on" in line:
                seconds = time.perf_counter() - t0
                status = Path(f"/proc/{proc.pid}/status").read_text().splitlines()
                rss = next((int(s.split()[1]) / 1024 for s in status if s.startswith("VmHWM:")), float("nan"))
                return seconds, rss
        raise RuntimeError("davi-view exited without serving")
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def print_table(rows) -> None:
    width = max(len(r[0]) for r in rows)
    print(f"\n{'quantity':<{width}}  value\n{'-' * width}  {'-' * 40}")
    for name, value in rows:
        print(f"{name:<{width}}  {value}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--seconds", type=float, default=5.0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        scene_path, results_dir = viewer_synthetic.write_case(Path(tmp), subdivisions=5, n=150)
        gen_s = time.perf_counter() - t0
        scene = load_scene(scene_path)
        headers, _ = scan_results_dir(results_dir, scene)
        store = ResultStore(headers, scene)
        results = [store.get(i) for i in range(len(store))]
        nv = len(scene.fuselage_vertices)
        stamps: list[float] = []
        counting = _count_windows(stamps)
        t0 = time.perf_counter()
        app = ViewerApp(scene, store, port=0, plain=True)
        build_s = time.perf_counter() - t0
        rows = [("synthetic case", f"{nv} fuselage vertices, n = {scene.n}, "
                                   f"{len(results[0].time)} samples/run"),
                ("writing the synthetic artifacts", f"{gen_s:.2f} s")]
        try:
            for view in ("modes", "run playback"):
                ms = frame_times(app, view, args.frames)
                rows.append((f"server frame, {view}",
                             f"median {np.median(ms):.2f} ms, mean {ms.mean():.2f} ms, "
                             f"p95 {np.percentile(ms, 95):.2f} ms"))
            rows.append(("run-plot time marker redraw (<= 4 /s)", f"{marker_ms(app):.1f} ms"))
            rows.append(("rest + C @ q (one frame, all points)", f"{matvec_ms(scene, results[0]):.3f} ms"))
            rows.append(("ViewerApp construction (in-process)", f"{build_s:.2f} s"))
            app.start()
            rates = client_rates(app, args.seconds, stamps, counting)
            if rates is None:
                rows.append(("headless chromium client", "chromium missing"))
            else:
                rows.append(("vertex updates delivered to 1 chromium tab", f"{rates[0]:.1f} /s (target 30)"))
                rows.append(("repaints of that tab (SwiftShader, no GPU)", f"{rates[1]:.1f} /s"))
        finally:
            app.stop()
        rows.append(("start-up, davi-view --scene until URL", f"{serve(scene_path, results_dir)[0]:.2f} s"))
    print_table(rows)


if __name__ == "__main__":
    main()
