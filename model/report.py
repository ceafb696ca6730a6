"""The ``davi-model modes`` report: modes, anti-resonance, notch, Craig-Bampton and linear-vs-nonlinear."""
from __future__ import annotations

import time

import numpy as np

from .build import Plant
from .checks import linear_vs_nonlinear, transmissibility
from .linear import LinearPlant
from .modes import RIGID_HZ, describe, eigen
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
    cb = craig_bampton_check(plant.reduced, log=log)
    out = {
        "transmissibility_curve": {k: tr[k].tolist() for k in ("freq_hz", "transmissibility", "cabin_accelerance",
                                                               "global_accelerance")},
        "preset": plant.scenario.preset, "n_coordinates": lp.n, "mesh_hash": lp.mesh_hash,
        "frequencies_hz": modes.frequencies_hz.tolist(),
        "n_rigid_body_modes": int(np.sum(np.abs(modes.frequencies_hz) < RIGID_HZ)),
        "mode_descriptions": {str(i): describe(plant, lp, modes, i) for i in below},
        "symmetry": {"M_rel_asymmetry": modes.asymmetry_m, "K_rel_asymmetry": modes.asymmetry_k,
                     "symmetrisation_rel_error": modes.symmetrisation_rel_error},
        "growth_rate_per_s": modes.growth_rate_per_s,
        "antiresonance_hz": {k: v for k, v in isolated_unit_antiresonance(
            plant.scenario, plant.k_theta, plant.scenario.flight.load_factor).items() if k in ("analytic", "model")},
        "load_factor": plant.scenario.flight.load_factor,
        "leaf_spring_k_theta": plant.k_theta,
        "passive_notch_hz": {"transmitted_force": tr["notch_hz"], "cabin_accelerance": tr["cabin_notch_hz"],
                             "min_transmissibility": float(tr["transmissibility"].min())},
        "cb_max_rel_error": cb["max_rel_error"],
        "sweep_band_hz": [plant.scenario.rotor_load.sweep_start_hz, plant.scenario.rotor_load.sweep_end_hz],
        "craig_bampton": cb,
        "timings": timings,
    }
    if nonlinear:
        log("linear vs nonlinear: passive 17 Hz tone, 5 s")
        out["linear_vs_nonlinear"] = linear_vs_nonlinear(plant, lp, list(CHECK_SENSORS), progress=True)
    return out


def _frequency(f: float) -> str:
    """Eigenfrequency [Hz] to 3 decimals; a rigid-body mode (|f| < RIGID_HZ, numerically +-0.00x) is 0 Hz."""
    return f"{0.0 if abs(f) < RIGID_HZ else f:8.3f}"


def format_report(r: dict) -> str:
    """Readable text of :func:`modes_report`: aligned tables with headers, errors in %, phases in deg."""
    n_rigid = r["n_rigid_body_modes"]
    lines = [f"davi-model modes ({r['preset']} preset, {r['n_coordinates']} coordinates, load factor "
             f"{r.get('load_factor', 0.0):g})", "",
             f"Eigenfrequencies below {REPORT_MAX_HZ:.0f} Hz ({n_rigid} rigid-body modes of the free aircraft, "
             "shown as 0 Hz);",
             "'kinetic energy' gives the bodies' shares of the mode's kinetic energy",
             f"  {'mode':>4s}  {'f [Hz]':>8s}  description"]
    for i, text in r["mode_descriptions"].items():
        lines.append(f"  {int(i) + 1:4d}  {_frequency(r['frequencies_hz'][int(i)])}  {text}")
    a = r["antiresonance_hz"]
    n = r["passive_notch_hz"]
    lines += ["", f"Isolated SARIB unit anti-resonance at this preload: closed form {a['analytic']:.3f} Hz, Exudyn rig {a['model']:.3f} Hz "
                  f"(difference {1000 * (a['model'] - a['analytic']):+.1f} mHz; leaf-spring k_theta = {r['leaf_spring_k_theta']:.4g} N m/rad)",
              f"Full passive model, hub Fz -> fuselage: transmitted-force notch {n['transmitted_force']:.3f} Hz "
              f"(|T| = {n['min_transmissibility']:.3g}), cabin accelerance minimum {n['cabin_accelerance']:.3f} Hz",
              f"Symmetry: |M - M^T|/|M| = {r['symmetry']['M_rel_asymmetry']:.2e}, "
              f"|K - K^T|/|K| = {r['symmetry']['K_rel_asymmetry']:.2e} (general vs symmetrised eigenproblem: "
              f"{r['symmetry']['symmetrisation_rel_error']:.2e} relative at most on the elastic modes)",
              f"Stability: largest Re of the first-order system's eigenvalues {r['growth_rate_per_s']:+.2e} 1/s "
              f"(> 0: a mode that grows)"]
    cb = r["craig_bampton"]
    lines += ["", f"Craig-Bampton vs full FE, free-free elastic modes below {cb.get('f_max_hz', 40.0):g} Hz "
                  f"(max error {100 * r['cb_max_rel_error']:.3f} %)",
              f"  {'full FE [Hz]':>12s}  {'reduced [Hz]':>12s}  {'error [%]':>9s}"]
    for f_full, f_red in zip(cb["full_hz"], cb["reduced_hz"]):
        lines.append(f"  {f_full:12.3f}  {f_red:12.3f}  {100 * (f_red / f_full - 1):+9.3f}")
    if "linear_vs_nonlinear" in r:
        c = r["linear_vs_nonlinear"]
        lines += ["", f"Linear vs nonlinear (Exudyn) steady state, passive {c['frequency_hz']:g} Hz tone, "
                      "vertical acceleration amplitude",
                  f"  {'sensor':14s}  {'nonlinear [m/s^2]':>17s}  {'linear [m/s^2]':>14s}  "
                  f"{'amplitude error [%]':>19s}  {'phase error [deg]':>17s}"]
        for name, an, al, e, p in zip(c["sensors"], c["nonlinear_amplitude"], c["linear_amplitude"],
                                      c["amplitude_rel_error"], c["phase_error_deg"]):
            lines.append(f"  {name:14s}  {an:17.4f}  {al:14.4f}  {100 * e:19.3f}  {p:17.3f}")
        lines.append(f"  {'max':14s}  {'':17s}  {'':14s}  {100 * c['max_amplitude_rel_error']:19.3f}  "
                     f"{c['max_phase_error_deg']:17.3f}")
    return "\n".join(lines)


def plot_transmissibility(r: dict, path) -> None:
    """Write the PNG of :func:`transmissibility_figure` to ``path``."""
    import matplotlib.pyplot as plt
    fig = transmissibility_figure(r)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def transmissibility_figure(r: dict):
    """Passive transmissibility and accelerance over the band, notch, unit tuning and sweep band marked."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    c = r["transmissibility_curve"]
    lo, hi = r.get("sweep_band_hz", (15.0, 19.0))
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 7.5), sharex=True)
    a1.semilogy(c["freq_hz"], c["transmissibility"], lw=1.4, color="#1f77b4", label="transmitted force / hub force")
    a1.set_ylabel("|sum of fitting forces| / |hub Fz| [-]")
    a2.semilogy(c["freq_hz"], c["cabin_accelerance"], lw=1.4, color="#d62728", label="cabin (RMS over its points)")
    a2.semilogy(c["freq_hz"], c["global_accelerance"], lw=1.4, color="#2ca02c", ls="--",
                label="all accelerometers (RMS)")
    a2.set_ylabel("accelerance [m/s² per N of hub Fz]")
    a2.set_xlabel("hub force frequency [Hz]")
    notch = r["passive_notch_hz"]["transmitted_force"]
    for ax in (a1, a2):
        ax.axvspan(lo, hi, color="0.88", zorder=0, label=f"bΩ sweep band of the study, {lo:g}-{hi:g} Hz")
        ax.axvline(r["antiresonance_hz"]["model"], color="k", ls="--", lw=0.9,
                   label=f"isolated unit anti-resonance {r['antiresonance_hz']['model']:.2f} Hz")
        ax.grid(alpha=0.3, which="both")
    a1.axvline(notch, color="#1f77b4", ls=":", lw=1.2, label=f"transmitted-force notch {notch:.2f} Hz")
    a1.legend(fontsize=8, loc="upper right")
    a2.legend(fontsize=8, loc="upper right")
    a1.set_title(f"Passive suspension, {r['preset']} preset: response to a unit vertical hub force", fontsize=11)
    fig.tight_layout()
    return fig
