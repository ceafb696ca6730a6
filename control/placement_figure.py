"""placement.png: where the chosen error sensors sit, and the bound of the chosen set against the seed's sets."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def placement_figure(path: Path, red, result: dict) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    pos = red.node_positions[np.unique(red.surface_faces)]
    fig = plt.figure(figsize=(13, 6))
    grid = fig.add_gridspec(2, 2, width_ratios=[2.4, 1])
    side, top, bars = fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[1, 0]), fig.add_subplot(grid[:, 1])
    for ax, (i, j, label) in ((side, (0, 2, "z [m]")), (top, (0, 1, "y [m]"))):
        ax.scatter(pos[:, i], pos[:, j], s=0.3, c="0.8", rasterized=True)
        for s in result["sensors"]:
            xyz = s.get("snapped_position") or red.node_positions[red.points[s["name"]]].tolist()
            ax.plot(xyz[i], xyz[j], "o", color="tab:red", ms=7)
            ax.annotate(s["channel"], (xyz[i], xyz[j]), fontsize=7, xytext=(3, 3), textcoords="offset points")
        ax.set_xlabel("x [m] (aft)"), ax.set_ylabel(label), ax.set_aspect("equal")
    side.set_title(f"{len(result['sensors'])} sensors, {result['candidates']} candidates ({result['axes']})")
    labels = [f"seed set {k}" for k in result["seed_sets_bound_global_change_pct"]] + ["placed"]
    values = list(result["seed_sets_bound_global_change_pct"].values()) + [result["bound_global_change_pct"]]
    colors = ["0.6"] * (len(labels) - 1) + ["tab:red"]
    if result.get("loop_global_change_pct") is not None:
        labels.append("placed, in the loop")
        values.append(result["loop_global_change_pct"])
        colors.append("tab:orange")
    bars.barh(labels, values, color=colors)
    for k, v in enumerate(values):
        bars.annotate(f"{v:.1f} %", (v, k), xytext=(3, 0), textcoords="offset points", va="center", fontsize=8)
    bars.set_xlabel("global RMS change [%]\nforce-limited bound; loop: measured")
    bars.axvline(0, color="k", lw=0.5)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
