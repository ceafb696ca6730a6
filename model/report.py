"""The ``davi-model modes`` report: modes, anti-resonance, notch, Craig-Bampton and linear-vs-nonlinear."""
from __future__ import annotations

import time

import numpy as np

from .build import Plant
from .checks import linear_vs_nonlinear, transmissibility
from .linear import LinearPlant
from .modes import describe, eigen
from .unit_rig import isolated_unit_antiresonance

REPORT_MAX_HZ = 60.0
CHECK_SENSORS = ("pilot_seat", "deck_3", "frame6_right", "fitting_FR", "tail_rotor")
BAND_HZ = (14.0, 20.0)


def modes_report(plant: Plant, lp: LinearPlant, nonlinear: bool = True, log=print) -> dict:
    """All figures of the report as a JSON-ready dict (keys as in the issue, plus details)."""
    from .craig_bampton import craig_bampton_check
    timings = {}
    t0 = time.perf_counter()
    modes = eigen(lp)
    timings["eigen_s"] = time.perf_counter() - t0
    below = [i for i, f in enumerate(modes.frequencies_hz) if f < REPORT_MAX_HZ]
    freq = np.linspace(*BAND_HZ, 601)
    tr = transmissibility(lp, freq)
    log("checking Craig-Bampton against the full FE model")
    cb = craig_bampton_check(plant.reduced)
    out = {
        "transmissibility_curve": {k: tr[k].tolist() for k in ("freq_hz", "transmissibility", "cabin_accelerance",
                                                               "global_accelerance")},
        "preset": plant.scenario.preset, "n_coordinates": lp.n, "mesh_hash": lp.mesh_hash,
        "frequencies_hz": modes.frequencies_hz.tolist(),
        "n_rigid_body_modes": int(np.sum(np.abs(modes.frequencies_hz) < 0.5)),
        "mode_descriptions": {str(i): describe(plant, lp, modes, i) for i in below},
        "symmetry": {"M_rel_asymmetry": modes.asymmetry_m, "K_rel_asymmetry": modes.asymmetry_k},
        "antiresonance_hz": {k: v for k, v in isolated_unit_antiresonance(plant.scenario).items()
                             if k in ("analytic", "model")},
        "leaf_spring_k_theta": plant.k_theta,
        "passive_notch_hz": {"transmitted_force": tr["notch_hz"], "cabin_accelerance": tr["cabin_notch_hz"],
                             "min_transmissibility": float(tr["transmissibility"].min())},
        "cb_max_rel_error": cb["max_rel_error"],
        "craig_bampton": cb,
        "timings": timings,
    }
    if nonlinear:
        log("linear vs nonlinear: passive 17 Hz tone, 5 s")
        out["linear_vs_nonlinear"] = linear_vs_nonlinear(plant, lp, list(CHECK_SENSORS), progress=True)
    return out


def format_report(r: dict) -> str:
    """Readable text of :func:`modes_report`."""
    lines = [f"davi-model modes ({r['preset']} preset, {r['n_coordinates']} coordinates)", "",
             f"Eigenfrequencies below {REPORT_MAX_HZ:.0f} Hz ({r['n_rigid_body_modes']} rigid-body modes):"]
    for i, text in r["mode_descriptions"].items():
        lines.append(f"  {int(i) + 1:3d}  {r['frequencies_hz'][int(i)]:8.3f} Hz  {text}")
    a = r["antiresonance_hz"]
    n = r["passive_notch_hz"]
    lines += ["", f"Isolated SARIB unit anti-resonance: analytic {a['analytic']:.4f} Hz, Exudyn rig {a['model']:.4f} Hz "
                  f"(k_theta = {r['leaf_spring_k_theta']:.4g} N m/rad)",
              f"Full passive model, hub Fz -> fuselage: transmitted-force notch {n['transmitted_force']:.3f} Hz "
              f"(|T| = {n['min_transmissibility']:.3g}), cabin accelerance minimum {n['cabin_accelerance']:.3f} Hz",
              f"Symmetry: |M - M^T|/|M| = {r['symmetry']['M_rel_asymmetry']:.2e}, "
              f"|K - K^T|/|K| = {r['symmetry']['K_rel_asymmetry']:.2e}"]
    cb = r["craig_bampton"]
    lines += ["", f"Craig-Bampton vs full FE free-free, below 40 Hz: max rel. error {r['cb_max_rel_error']:.2e}"]
    for f_full, f_red in zip(cb["full_hz"], cb["reduced_hz"]):
        lines.append(f"  full {f_full:8.3f} Hz   reduced {f_red:8.3f} Hz   {100 * (f_red / f_full - 1):+.3f} %")
    if "linear_vs_nonlinear" in r:
        c = r["linear_vs_nonlinear"]
        lines += ["", f"Linear vs nonlinear steady state at {c['frequency_hz']:g} Hz (vertical acceleration):"]
        for name, an, al, e, p in zip(c["sensors"], c["nonlinear_amplitude"], c["linear_amplitude"],
                                      c["amplitude_rel_error"], c["phase_error_deg"]):
            lines.append(f"  {name:14s} nonlinear {an:9.4f}  linear {al:9.4f} m/s^2   {100 * e:.3f} %  {p:.3f} deg")
        lines.append(f"  max: {100 * c['max_amplitude_rel_error']:.3f} %, {c['max_phase_error_deg']:.3f} deg")
    return "\n".join(lines)


def plot_transmissibility(r: dict, path) -> None:
    """PNG of the passive transmissibility and cabin accelerance over the band, notch and unit tuning marked."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    c = r["transmissibility_curve"]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    a1.semilogy(c["freq_hz"], c["transmissibility"], lw=1.2)
    a1.set_ylabel("|sum of fitting forces| / |hub Fz|")
    a2.semilogy(c["freq_hz"], c["cabin_accelerance"], lw=1.2, label="cabin (RMS over points)")
    a2.semilogy(c["freq_hz"], c["global_accelerance"], lw=1.2, label="all accelerometers")
    a2.set_ylabel("accelerance [m/s² per N]")
    a2.set_xlabel("hub force frequency [Hz]")
    a2.legend(fontsize=8)
    for ax in (a1, a2):
        ax.axvline(r["antiresonance_hz"]["model"], color="k", ls="--", lw=0.8, label="isolated unit anti-resonance")
        ax.axvspan(15.0, 19.0, color="0.9", zorder=0)
        ax.grid(alpha=0.3, which="both")
    a1.set_title(f"passive suspension, {r['preset']} preset: notch at {r['passive_notch_hz']['transmitted_force']:.2f} Hz")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
