"""Placement and robustness studies in the viewer: the chosen error sensors on the model, the spread.

``davi-view --results DIR`` looks for ``placement.json`` in DIR or its parent (``davi-simulate
placement --out P`` writes P/placement.json and runs the chosen set as a study in P/loop) and
for ``robustness.json`` (and its robustness.png) in DIR. The chosen sensors are marked at their
rest positions (mesh sensors: the surface node they snap to); a "Studies" folder lists the
figures.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

PLACED_COLOR = (230, 0, 200)


def study_zones(path: Path) -> dict | None:
    """The zones of a study.json ({zone: [accelerometer names]}), None without a valid one."""
    try:
        zones = json.loads(path.read_text()).get("zones")
    except (OSError, ValueError, AttributeError):
        return None
    if not isinstance(zones, dict) or not all(isinstance(v, list) and all(isinstance(n, str) for n in v)
                                              for v in zones.values()):
        return None
    return zones or None


def load_studies(folder) -> tuple[dict, list[str]]:
    """({"placement": dict, "robustness": dict, "robustness_png": Path, "zones": dict} found, problems);
    "zones" are the study's (study.json), for the zone figures of the RMS maps."""
    out, problems = {}, []
    if folder is None:
        return out, problems
    folder = Path(folder)
    zones = study_zones(folder / "study.json") if (folder / "study.json").is_file() else None
    if zones:
        out["zones"] = zones
    for name, places in (("placement", (folder, folder.parent)), ("robustness", (folder,))):
        for place in places:
            path = place / f"{name}.json"
            if not path.is_file():
                continue
            try:
                data = json.loads(path.read_text())
                required = (("sensors", "bound_global_change_pct") if name == "placement"
                            else ("samples", "controllers"))
                missing = [k for k in required if k not in data]
                if missing:
                    raise ValueError(f"missing key {missing[0]!r}")
                out[name] = data
                if name == "robustness" and (place / "robustness.png").is_file():
                    out["robustness_png"] = place / "robustness.png"
            except (OSError, ValueError) as exc:
                problems.append(f"{path}: not a davi {name} summary ({exc})")
            break
    return out, problems


def placed_positions(placement: dict, scene) -> tuple[list[str], np.ndarray]:
    """(channels, rest positions (k, 3)) of the chosen sensors that the scene can place."""
    names, pos = [], []
    sensor_names = list(scene.sensor_names)
    for s in placement["sensors"]:
        if "snapped_position" in s:
            names.append(s["channel"]), pos.append(s["snapped_position"])
        elif s.get("name") in sensor_names:
            names.append(s["channel"]), pos.append(scene.sensor_positions[sensor_names.index(s["name"])])
    return names, np.asarray(pos, dtype=float).reshape(-1, 3)


def add_placed_sensors(server, placement: dict, scene, size: float) -> list:
    """A point cloud and labels of the chosen sensors; returns the handles."""
    names, pos = placed_positions(placement, scene)
    if not len(names):
        return []
    handles = [server.scene.add_point_cloud("/aircraft/placed_sensors", points=pos.astype(np.float32),
                                            colors=np.tile(np.array(PLACED_COLOR, np.uint8), (len(pos), 1)),
                                            point_size=2.5 * size, point_shape="circle", precision="float32",
                                            point_shading="flat")]
    handles += [server.scene.add_label(f"/aircraft/placed_labels/{i}", f"placed {n}", position=p + [0, 0, 3 * size],
                                       font_screen_scale=0.8, anchor="bottom-center")
                for i, (n, p) in enumerate(zip(names, pos))]
    return handles


def _fmt(v) -> str:
    return "—" if v is None else f"{v:+.1f}"


def studies_markdown(studies: dict) -> str:
    """The placement and robustness figures as markdown."""
    parts = []
    p = studies.get("placement")
    if p:
        seeds = ", ".join(f"{k}: {_fmt(v)} %" for k, v in p.get("seed_sets_bound_global_change_pct", {}).items())
        parts.append(f"**Placement** ({p.get('count', len(p['sensors']))} sensors, {p.get('candidates', '?')} "
                     f"candidates): {', '.join(s['channel'] for s in p['sensors'])}  \n"
                     f"bound {_fmt(p['bound_global_change_pct'])} % global (seed sets {seeds}); "
                     f"in the loop {_fmt(p.get('loop_global_change_pct'))} %")
    r = studies.get("robustness")
    if r:
        rows = ["| controller | diverged | global p5 / p50 / p95 [%] | force p50 / p95 [N] | worse than passive "
                "| phase error of Ŝ p50 / max [deg] |", "|---|---|---|---|---|---|"]
        pct = lambda x: "—" if x is None else f"{100 * x:.0f} %"
        for cid, e in r["controllers"].items():
            g, f, ph = e["global_change_pct"], e["max_force_n"], e.get("path_phase_error_deg")
            phase = "—" if not ph or ph.get("p50") is None else f"{ph['p50']:.0f} / {ph['max']:.0f}"
            rows.append(f"| {cid} | {pct(e.get('diverged_fraction'))} | {_fmt(g['p5'])} / "
                        f"{_fmt(g['p50'])} / {_fmt(g['p95'])} | {_fmt(f['p50'])} / {_fmt(f['p95'])} | "
                        f"{pct(e.get('worse_than_passive_fraction'))} | {phase} |")
        parts.append(f"**Robustness**, {r['samples']} perturbed aircraft, nominal Ŝ:\n\n" + "\n".join(rows))
    return "\n\n".join(parts)


def studies_panel(gui, studies: dict) -> None:
    """The "Studies" folder (nothing without a study)."""
    if not ("placement" in studies or "robustness" in studies):
        return
    with gui.add_folder("Studies (placement, robustness)", expand_by_default=True):
        gui.add_markdown(studies_markdown(studies))
        png = studies.get("robustness_png")
        if png is not None:
            import matplotlib.image as mpimg
            img = mpimg.imread(str(png))
            gui.add_image((255 * img[..., :3]).astype(np.uint8) if img.dtype != np.uint8 else img[..., :3],
                          label="robustness distributions")
