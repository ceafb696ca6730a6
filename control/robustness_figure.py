"""robustness.png: the distributions over the perturbed aircraft of each controller's global change and peak force."""
from __future__ import annotations

from pathlib import Path


def robustness_figure(path: Path, report: dict) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    samples = report["per_sample"]
    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(14, 4))
    for cid in report["controllers"]:
        ch = [s["controllers"][cid]["global_change_pct"] for s in samples]
        fn = [s["controllers"][cid]["max_force_n"] for s in samples]
        ch, fn = [x for x in ch if x is not None], [x for x in fn if x is not None]
        frac = report["controllers"][cid]["diverged_fraction"]
        a1.hist(ch, bins=20, alpha=0.6, label=f"controller {cid} (diverged {100 * frac:.0f} %)")
        a2.hist(fn, bins=20, alpha=0.6, label=f"controller {cid}")
    a3.hist([s["passive_global_rms_m_s2"] for s in samples], bins=20, color="0.5")
    a1.set_xlabel("global RMS change vs passive of the same aircraft [%]")
    a2.set_xlabel("peak actuator force [N]")
    a3.set_xlabel("passive global RMS [m/s²]")
    for ax in (a1, a2, a3):
        ax.set_ylabel("aircraft")
    a1.legend(fontsize=8), a2.legend(fontsize=8)
    a1.set_title(f"{report['samples']} perturbed aircraft, nominal Ŝ")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
