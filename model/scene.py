"""The viewer's scene artifact ("davi-scene-1", contract in viewer/artifacts.py): rest geometry of
every part plus linear maps C from the ODE2 coordinates, the modes and the passive transmissibility."""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .provenance import plant_hash

if TYPE_CHECKING:            # the model's modules (scipy among their imports) only where a scene is built
    from .build import Plant
    from .linear import LinearPlant

FORMAT = "davi-scene-1"
SCENE_MAX_HZ = 80.0
_BOX_FACES = np.array([[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
                       [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]])


def box(center, size, frame=np.eye(3)) -> np.ndarray:
    """(8, 3) corners of a box; corner i has +half-size along axis k where bit k of i is set."""
    half = 0.5 * np.asarray(size, dtype=float)
    signs = np.array([[(i >> k) & 1 for k in range(3)] for i in range(8)]) * 2 - 1
    return np.asarray(center) + (signs * half) @ np.asarray(frame).T


def _bodies(plant: Plant):
    """(name, colour, node, corners) of every rigid body's drawing box."""
    s = plant.scenario
    g, out = s.gearbox, []
    z_pad = plant.units[0].geometry.pivot[2]
    out.append(("gearbox", (150, 150, 160), plant.gearbox_node,
                box([g.axis_x, 0, z_pad + g.mgb_cg_height], g.mgb_size)))
    out.append(("rotor hub", (90, 90, 100), plant.hub_node, box(plant.hub_point, [0.6, 0.6, 0.35])))
    out.append(("mast", (120, 120, 130), plant.hub_node,
                box((plant.hub_point + [g.axis_x, 0, z_pad + g.mgb_cg_height + 0.5 * g.mgb_size[2]]) / 2,
                    [0.2, 0.2, plant.hub_point[2] - z_pad - g.mgb_cg_height - 0.5 * g.mgb_size[2]])))
    for u in plant.units:
        geo, length = u.geometry, s.sarib.lever_ratio * s.sarib.strut_arm
        out.append((f"arm {u.name}", (200, 120, 40), u.node,
                    box(geo.pivot + 0.5 * length * geo.e_r, [length, 0.06, 0.06], geo.frame)))
        side = (s.sarib.bob_mass / 7800.0) ** (1 / 3)
        out.append((f"bob {u.name}", (220, 60, 40), u.node, box(geo.bob, [side] * 3, geo.frame)))
    for side, (_, node, com) in plant.engines.items():
        out.append((f"engine {side}", (60, 110, 200), node, box(com, s.engines.size)))
    return out


def _lines(plant: Plant):
    """(name, (point, node_or_None), (point, node_or_None)); None: fuselage pad (mesh marker)."""
    out = []
    for u in plant.units:
        g = u.geometry
        out.append((f"strut {u.name}", (g.strut_point, u.node), (g.strut_top, plant.gearbox_node)))
        out.append((f"leaf spring {u.name}", (g.pivot, u.node), (g.pivot - 0.3 * g.e_r, plant.gearbox_node)))
        out.append((f"actuator {u.name}", (g.bob, u.node), (g.bob + np.array([0, 0, 0.3]), plant.gearbox_node)))
    for side, (_, node, com) in plant.engines.items():
        out.append((f"drive shaft {side}", (com, node), (com, plant.gearbox_node)))
    return out


def scene_arrays(plant: Plant, lp: LinearPlant) -> dict:
    """All arrays of the scene file."""
    from .checks import transmissibility
    from .linear import CoordinateMap
    from .modes import RIGID_HZ, describe, eigen, sensor_zone
    cmap, red = CoordinateMap(plant), plant.reduced
    verts = np.unique(red.surface_faces)
    remap = np.full(len(red.node_positions), -1, dtype=np.int64)
    remap[verts] = np.arange(len(verts))
    bodies = _bodies(plant)
    b_vert = np.vstack([c for *_, c in bodies])
    b_c = np.vstack([cmap.rigid_rows(node, p) for _, _, node, c in bodies for p in c])
    b_faces = np.vstack([_BOX_FACES + 8 * i for i in range(len(bodies))])
    lines = _lines(plant)
    l_pts = np.array([[a[0], b[0]] for _, a, b in lines])
    l_c = np.vstack([cmap.rigid_rows(end[1], end[0]) for _, a, b in lines for end in (a, b)])
    modes = eigen(lp)
    keep = np.where(modes.frequencies_hz < SCENE_MAX_HZ)[0]
    tr = transmissibility(lp, np.linspace(10.0, 25.0, 301))
    from .unit_rig import isolated_unit_antiresonance
    return {
        "format": np.array(FORMAT), "mesh_hash": np.array(red.cache_key),
        "plant_hash": np.array(plant_hash(plant.scenario)),
        "fuselage_vertices": red.node_positions[verts], "fuselage_faces": remap[red.surface_faces].astype(np.int32),
        "fuselage_C": cmap.fuselage_rows(verts).astype(np.float32),
        "body_vertices": b_vert, "body_faces": b_faces.astype(np.int32), "body_C": b_c.astype(np.float32),
        "body_part": np.repeat(np.arange(len(bodies)), 12).astype(np.int32),
        "body_names": np.array([b[0] for b in bodies]), "body_colors": np.array([b[1] for b in bodies], dtype=np.uint8),
        "line_points": l_pts, "line_C": l_c.astype(np.float32), "line_names": np.array([x[0] for x in lines]),
        "sensor_names": np.array(lp.sensor_names),
        "sensor_positions": red.node_positions[[red.points[k] for k in lp.sensor_names]],
        "sensor_C": lp.C_acc.astype(np.float32), "sensor_zones": np.array([sensor_zone(n) for n in lp.sensor_names]),
        "frequencies_hz": np.maximum(modes.frequencies_hz[keep], 0.0), "mode_shapes": modes.shapes[:, keep],
        "mode_descriptions": np.array([describe(plant, lp, modes, i) if modes.frequencies_hz[i] >= RIGID_HZ
                                       else "rigid-body mode" for i in keep]),
        "tf_freq_hz": tr["freq_hz"], "tf_transmissibility": tr["transmissibility"],
        "tf_accelerance": tr["cabin_accelerance"],
        "antiresonance_hz": np.array(isolated_unit_antiresonance(plant.scenario, plant.k_theta,
                                                                 plant.scenario.flight.load_factor)["model"]),
    }


def write_scene(plant: Plant, lp: LinearPlant, path: str | Path) -> Path:
    """Write the scene NPZ atomically (unique temporary name, removed if interrupted)."""
    from .cache import write_atomic
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = scene_arrays(plant, lp)
    return write_atomic(path, lambda fh: np.savez(fh, allow_pickle=False, **arrays))


def ensure_scene(scenario, log=print) -> Path:
    """The cached scene of ``scenario``, built (plant, linearisation, modes) when missing or damaged.

    Keyed (model/cache.py) on the plant parameters (:func:`provenance.plant_table`), the sources
    this module depends on (build, linear, modes, checks, ... but not the cache plumbing) and the
    library versions, so an edit to the model rebuilds the scene instead of reusing stale maps.
    """
    from . import cache
    from .provenance import plant_table

    def compute():
        from .build import build
        from .linear import linearize
        log(f"building the {scenario.preset} plant for the scene")
        plant = build(scenario, log=log)
        return scene_arrays(plant, linearize(plant))
    from .layout import point_targets
    inputs = {"format": FORMAT, "preset": scenario.preset, "plant": plant_table(scenario),
              "points": {k: [list(v[0]), list(v[1])] for k, v in point_targets().items()}}   # snapped after the mesh cache
    return cache.ensure_file("scene", inputs, cache.source_files("davi.model.scene"), compute, log=log)
