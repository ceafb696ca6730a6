"""Text tables (the seed's Tables 4-6) of a study, and its figures (control/study_figures.py) written."""
from __future__ import annotations

from pathlib import Path

ZONES = ("cockpit", "cabin", "global")
ACTUATORS = ("FR", "FL", "RR", "RL")


def _controllers(study: dict):
    return [(k, v) for k, v in study["controllers"].items() if k != "passive"]


def format_tables(study: dict) -> str:
    rms = study["controllers"]["passive"]["rms_m_s2"]
    lines = ["", "Table 4: RMS acceleration change vs passive [%] (in brackets: the optimal harmonic bound from the "
             "linearised plant under the controller's force limit and effort weight / unconstrained); worst 0.5 s "
             "window vs passive [dB]",
             "  passive RMS [m/s^2]: " + ", ".join(f"{z} {rms[z]:.4f}" for z in ZONES),
             f"  {'controller':28s}" + "".join(f"{z:>27s}" for z in ZONES) + "".join(f"{z[:6]:>8s}" for z in ZONES)]
    for k, v in _controllers(study):
        cells = "".join(f"{v['rms_change_pct'][z]:+8.1f} ({v['optimal_rms_change_pct'][z]:+6.1f} /"
                        f"{v['unconstrained_optimal_rms_change_pct'][z]:+6.1f})" for z in ZONES)
        worst = v.get("worst_window_change_db", {})
        cells += "".join(f"{worst[z]:+8.1f}" if worst.get(z) is not None else f"{'-':>8s}" for z in ZONES)
        lines.append(f"  {k + ' ' + v['label']:28s}{cells}" + ("" if v["status"] == "completed" else f"  [{v['status']}]"))
    for title, keys in (("Table 5: maximum force [N] | command power R I_max^2 [W]", ("max_force_n", "power_w")),
                        ("Table 6: voltage [V] | current [A] (peaks)", ("voltage_v", "current_a"))):
        lines += ["", title, f"  {'controller':28s}" + "".join(f"{a:>8s}" for a in ACTUATORS) + " |"
                  + "".join(f"{a:>8s}" for a in ACTUATORS)]
        for k, v in _controllers(study):
            left = "".join(f"{v[keys[0]][a]:8.2f}" for a in ACTUATORS)
            right = "".join(f"{v[keys[1]][a]:8.2f}" for a in ACTUATORS)
            lines.append(f"  {k + ' ' + v['label']:28s}{left} |{right}")
    lines += hardware_lines(study)
    lines.append(f"\nstudy wall time {study.get('wall_time_s', float('nan')):.1f} s")
    return "\n".join(lines)


def hardware_lines(study: dict) -> list[str]:
    """Amplifier saturation, stop contacts and peak travel per run (issue 8's statistics), and warnings."""
    runs = [(k, v) for k, v in study["controllers"].items() if "peak_stroke_m" in v]
    if not runs:
        return []
    lines = ["", "Hardware: saturation [% of steps] | stop contacts | peak travel from the 1 g position [mm]",
             f"  {'run':28s}" + "".join(f"{a:>7s}" for a in ACTUATORS) + " |" + "".join(f"{a:>5s}" for a in ACTUATORS)
             + " |" + "".join(f"{a:>7s}" for a in ACTUATORS)]
    for k, v in runs:
        label = k if k == "passive" else f"{k} {v.get('label', '')}"
        lines.append(f"  {label:28s}" + "".join(f"{100 * v['saturation_fraction'][a]:7.2f}" for a in ACTUATORS) + " |"
                     + "".join(f"{v['stop_hits'][a]:5d}" for a in ACTUATORS) + " |"
                     + "".join(f"{1e3 * v['peak_stroke_m'][a]:7.2f}" for a in ACTUATORS))
        lines += [f"    warning: {w}" for w in v.get("warnings", [])]
    return lines


def _scene(preset: str, params=None) -> Path:
    import sys
    from davi.model.params import load_scenario
    from davi.model.scene import ensure_scene
    return ensure_scene(load_scenario(preset, params), log=lambda m: print(m, file=sys.stderr, flush=True))


def prepare_figures(preset: str, params=None) -> None:
    """The figures' work that needs no result (the scene, matplotlib, the skins), done ahead."""
    from davi.control.study_figures import prepare
    prepare(_scene(preset, params))


def figures(out: Path, study: dict, preset: str, params=None, log=print, results: dict | None = None) -> list[Path]:
    """Write the study's figures; ``results``: the runs' results by label (read from ``out`` when not given)."""
    from davi.control.study_figures import rms_maps
    from davi.control.time_histories import time_histories
    paths = [rms_maps(out, study, _scene(preset, params), results), time_histories(out, study, results)]
    for p in paths:
        log(f"wrote {p}")
    return paths
