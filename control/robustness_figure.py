"""robustness.png: the distributions over the perturbed aircraft and what the runaways are.

Top: each controller's global change (in dB of the passive RMS of the same aircraft), its peak
actuator force and the passive RMS, the runaways (control/robustness_metrics.py) stacked in a darker
shade of its colour. Bottom: the global change against the phase error of the nominal Ŝ (the law's margin
dashed), against the averaged loop's growth along the run, and the phase error against the cabin's
mass change; runaways as filled markers edged in red, a darker shade of the controller's colour.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

MARKERS = "osD^v<>p"


def _db(change_pct):
    return None if change_pct is None else 20.0 * np.log10(max(1.0 + change_pct / 100.0, 1e-6))


def robustness_figure(path: Path, report: dict, growth_np: float | None = None) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from davi.control.robustness_metrics import runaway_parts
    samples = report["per_sample"]
    fig, axes = plt.subplots(2, 3, figsize=(15, 8.5))
    (a1, a2, a3), (b1, b2, b3) = axes
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    margins = set()
    for k, cid in enumerate(report["controllers"]):
        col, mk = colors[k % len(colors)], MARKERS[k % len(MARKERS)]
        dark = tuple(0.45 * np.asarray(matplotlib.colors.to_rgb(col)))       # the runaways: a darker shade
        rows = []
        for s in samples:
            e = s["controllers"][cid]
            path_fig = e.get("path") or {}
            rows.append((runaway_parts(e)["diverged"], _db(e["global_change_pct"]), e["max_force_n"],
                         path_fig.get("phase_error_deg"), path_fig.get("growth_np"), s["draw"]["zones"].get("cabin", [0.0])[0]))
            if "margin_deg" in path_fig:
                margins.add(round(path_fig["margin_deg"], 6))
        frac = report["controllers"][cid]["diverged_fraction"] or 0.0
        for ax, col_i in ((a1, 1), (a2, 2)):
            ok = [r[col_i] for r in rows if r[col_i] is not None and not r[0]]
            bad = [r[col_i] for r in rows if r[col_i] is not None and r[0]]
            ax.hist([ok, bad], bins=25, stacked=True, alpha=0.6, color=[col, dark],
                    label=[f"controller {cid}", f"controller {cid}: runaways ({100 * frac:.0f} %)"])
        for ax, xi, yi in ((b1, 3, 1), (b2, 4, 1), (b3, 5, 3)):
            for bad in (False, True):
                pts = [(r[xi], r[yi]) for r in rows if r[0] == bad and r[xi] is not None and r[yi] is not None]
                if pts:
                    x, y = zip(*pts)
                    ax.scatter(x, y, s=22 if bad else 14, marker=mk, alpha=0.8,
                               facecolors=dark if bad else "none", edgecolors="red" if bad else col,
                               label=f"controller {cid}{': runaway' if bad else ''}")
    a3.hist([s["passive_global_rms_m_s2"] for s in samples], bins=25, color="0.5")
    if len(margins) == 1:                 # one margin for every sample (FXLMS: 90°; the observer's varies)
        margin = margins.pop()
        b1.axvline(margin, ls="--", color="k", lw=1, label=f"margin {margin:g}°")
        b3.axhline(margin, ls="--", color="k", lw=1)
    if growth_np is not None:
        b2.axvline(growth_np, ls="--", color="k", lw=1, label=f"{growth_np:g} Np")
    for ax in (b1, b2):
        ax.axhline(0.0, color="0.6", lw=0.8)
    b2.set_xscale("symlog", linthresh=0.1)
    b2.set_xlim(left=0.0)
    a1.set_xlabel("global RMS, controlled vs passive of the same aircraft [dB]")
    a2.set_xlabel("peak actuator force [N]")
    a3.set_xlabel("passive global RMS [m/s²]")
    b1.set_xlabel("phase error of the nominal Ŝ, largest over the swept band [deg]")
    b2.set_xlabel("largest growth of the averaged loop along the run [Np] (linear below 0.1)")
    b3.set_xlabel("cabin mass change (payload + fuel) [kg]")
    b1.set_ylabel("global RMS change [dB]"), b2.set_ylabel("global RMS change [dB]")
    b3.set_ylabel("phase error [deg]")
    for ax in (a1, a2, a3):
        ax.set_ylabel("aircraft")
    for ax in (a1, a2, b1, b2):
        ax.legend(fontsize=7)
    a1.set_title(f"{report['samples']} perturbed aircraft, nominal Ŝ")
    b1.set_title("runaways against the stability margin")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
