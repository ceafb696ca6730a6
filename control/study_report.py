"""Text tables (the seed's Tables 4-6) and PNG figures (Fig. 9 maps, time histories) of a study."""
from __future__ import annotations

from pathlib import Path

import numpy as np

ZONES = ("cockpit", "cabin", "global")
ACTUATORS = ("FR", "FL", "RR", "RL")


def _controllers(study: dict):
    return [(k, v) for k, v in study["controllers"].items() if k != "passive"]


def format_tables(study: dict) -> str:
    rms = study["controllers"]["passive"]["rms_m_s2"]
    lines = ["", "Table 4: RMS acceleration change vs passive [%] (optimal harmonic bound in brackets)",
             "  passive RMS [m/s^2]: " + ", ".join(f"{z} {rms[z]:.4f}" for z in ZONES),
             f"  {'controller':28s}" + "".join(f"{z:>20s}" for z in ZONES)]
    for k, v in _controllers(study):
        cells = "".join(f"{v['rms_change_pct'][z]:+9.2f} ({v['optimal_rms_change_pct'][z]:+7.2f})" for z in ZONES)
        lines.append(f"  {k + ' ' + v['label']:28s}{cells}" + ("" if v["status"] == "completed" else f"  [{v['status']}]"))
    for title, keys in (("Table 5: maximum force [N] | command power R I_max^2 [W]", ("max_force_n", "power_w")),
                        ("Table 6: voltage [V] | current [A] (peaks)", ("voltage_v", "current_a"))):
        lines += ["", title, f"  {'controller':28s}" + "".join(f"{a:>8s}" for a in ACTUATORS) + " |"
                  + "".join(f"{a:>8s}" for a in ACTUATORS)]
        for k, v in _controllers(study):
            left = "".join(f"{v[keys[0]][a]:8.2f}" for a in ACTUATORS)
            right = "".join(f"{v[keys[1]][a]:8.2f}" for a in ACTUATORS)
            lines.append(f"  {k + ' ' + v['label']:28s}{left} |{right}")
    lines.append(f"\nstudy wall time {study.get('wall_time_s', float('nan')):.1f} s")
    return "\n".join(lines)


def _map_axes(ax, verts, values, norm, cmap, title):
    order = np.argsort(verts[:, 2])
    sc = ax.scatter(verts[order, 1], verts[order, 0], c=values[order], s=2, cmap=cmap, norm=norm, linewidths=0)
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("y (width) [m]", fontsize=8)
    ax.set_ylabel("x (length, 0 = nose) [m]", fontsize=8)
    ax.invert_yaxis()
    ax.set_aspect("equal")
    ax.tick_params(labelsize=7)
    return sc


def rms_maps(out: Path, study: dict, scene_file: Path) -> Path:
    """Fig. 9 over every fuselage vertex: RMS |a| (top row) and change vs passive (bottom row)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import Normalize, TwoSlopeNorm
    from davi.control.metrics import vertex_rms
    from davi.model.results import SimulationResult
    with np.load(scene_file) as z:
        verts, c = z["fuselage_vertices"], z["fuselage_C"].astype(float)
    labels = ["passive"] + [f"controller_{k}" for k, _ in _controllers(study)]
    rms = {lab: vertex_rms(c, SimulationResult.load(out / f"{lab}.npz").qdd_second_moment) for lab in labels}
    vmax = max(np.percentile(v, 99.5) for v in rms.values())
    fig, axes = plt.subplots(2, len(labels), figsize=(2.6 * len(labels), 9), squeeze=False)
    for j, lab in enumerate(labels):
        sc = _map_axes(axes[0, j], verts, rms[lab], Normalize(0, vmax), "viridis", lab.replace("_", " "))
        change = 100 * (rms[lab] / rms["passive"] - 1)
        sc2 = _map_axes(axes[1, j], verts, change, TwoSlopeNorm(0, -100, 100), "RdBu_r", "change vs passive")
    fig.colorbar(sc, ax=axes[0].tolist(), label="RMS acceleration [m/s²]", shrink=0.8)
    fig.colorbar(sc2, ax=axes[1].tolist(), label="RMS change [%]", shrink=0.8)
    path = out / "rms_maps.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def moving_rms(t: np.ndarray, y: np.ndarray, window: float) -> np.ndarray:
    """Moving RMS over ``window`` seconds of y (T, ...) along time (uniform steps)."""
    n = max(int(round(window / max(t[1] - t[0], 1e-12))), 1)
    sq = np.cumsum(np.concatenate([np.zeros((1,) + y.shape[1:]), y * y]), axis=0)
    out = np.sqrt(np.maximum(sq[n:] - sq[:-n], 0.0) / n)
    return np.concatenate([np.full((n - 1,) + y.shape[1:], np.nan), out])


def time_histories(out: Path, study: dict) -> Path:
    """Zone RMS envelopes and actuator forces versus time (and bΩ) for every run."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from davi.model.results import SimulationResult
    labels = ["passive"] + [f"controller_{k}" for k, _ in _controllers(study)]
    fig, axes = plt.subplots(len(ZONES) + 1, 1, figsize=(10, 11), sharex=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, lab in enumerate(labels):
        res = SimulationResult.load(out / f"{lab}.npz")
        style = {"lw": 0.9, "color": colors[k % len(colors)], "label": lab.replace("_", " ")}
        for ax, zone in zip(axes, ZONES):
            idx = [res.sensor_names.index(p) for p in study["zones"][zone]]
            level = np.sqrt(np.mean(np.sum(res.sensor_acc[:, idx] ** 2, axis=2), axis=1))
            ax.plot(res.time, moving_rms(res.time, level, 0.25), **style)
            ax.set_ylabel(f"{zone} RMS |a| [m/s²]")
        if lab != "passive":
            axes[-1].plot(res.time, moving_rms(res.time, res.actuator_force, 0.25).max(axis=1) * np.sqrt(2), **style)
    axes[-1].set_ylabel("max actuator force amplitude [N]")
    axes[-1].set_xlabel("time [s] (bΩ sweeps linearly 15 → 19 Hz)")
    axes[0].legend(fontsize=7, ncol=4)
    for ax in axes:
        ax.grid(alpha=0.3)
    path = out / "time_histories.png"
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def figures(out: Path, study: dict, preset: str, params=None, log=print) -> list[Path]:
    from davi.model.params import load_scenario
    from davi.model.scene import ensure_scene
    scene = ensure_scene(load_scenario(preset, params), log=log)
    paths = [rms_maps(out, study, scene), time_histories(out, study)]
    for p in paths:
        log(f"wrote {p}")
    return paths
