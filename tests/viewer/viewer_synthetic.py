"""Test-only generator of synthetic scene and result artifacts (format of davi.viewer.artifacts).

A box "fuselage" 12 x 2 x 2 m (nose at x = 0) with analytic displacement fields
(heave, pitch, vertical/lateral bending, torsion, higher sine fields), a gearbox
and a hub box moving vertically, four struts between them and the roof, and a
handful of sensors. Small enough for fast tests; ``subdivisions=5, n=150`` gives
the ~6k-vertex benchmark case.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import trimesh

LENGTH, WIDTH, HEIGHT = 12.0, 2.0, 2.0
GEARBOX = ((6.0, 0.0, 2.5), (1.2, 1.0, 0.8))
HUB = ((6.0, 0.0, 3.2), (0.5, 0.5, 0.6))
N_RIGID_BODY_COORDS = 2   # columns 0, 1 of the body fields (gearbox, hub vertical)
F_TONE_HZ = 17.0


def fuselage_field(points: np.ndarray, n: int) -> np.ndarray:
    """Displacement map (3N, n) of the fuselage fields at points (N, 3); columns 0, 1 unused."""
    x, y, z = points[:, 0] / LENGTH, points[:, 1], points[:, 2] - 1.0
    fields = np.zeros((len(points), 3, n))
    shapes = {2: (0, 0, 1.0),                       # heave
              3: (z / LENGTH, 0, -(x - 0.5)),       # pitch about mid-length
              4: (0, 0, (2 * x - 1) ** 2 - 1 / 3),  # vertical bending
              5: (0, (2 * x - 1) ** 2 - 1 / 3, 0),  # lateral bending
              6: (0, -z * x, y * x)}                # torsion
    for col, (dx, dy, dz) in shapes.items():
        if col < n:
            fields[:, 0, col], fields[:, 1, col], fields[:, 2, col] = dx, dy, dz
    for col in range(7, n):
        k = col - 5
        fields[:, 2 - col % 2, col] = 0.2 * np.sin(k * np.pi * x) * np.cos(0.5 * k * y)
    return fields.reshape(-1, n)


def box(center, extents, subdivisions: int = 0):
    mesh = trimesh.creation.box(extents=extents)
    for _ in range(subdivisions):
        mesh = mesh.subdivide()
    return np.asarray(mesh.vertices) + np.asarray(center), np.asarray(mesh.faces, np.int32)


def body_field(points: np.ndarray, part: np.ndarray, n: int) -> np.ndarray:
    """Gearbox (part 0) moves with column 0 plus the fuselage heave; hub also with column 1."""
    fields = np.zeros((len(points), 3, n))
    fields[:, 2, 0] = 1.0
    fields[part == 1, 2, 1] = 1.0
    fields[:, 2, 2] = 1.0
    return fields.reshape(-1, n)


def make_scene(subdivisions: int = 2, n: int = 8, n_modes: int = 6, mesh_hash: str = "synthetic-1") -> dict:
    """Arrays of a scene file (see davi.viewer.artifacts) as a dict."""
    fv, ff = box((LENGTH / 2, 0, HEIGHT / 2), (LENGTH, WIDTH, HEIGHT), subdivisions)
    gv, gf = box(*GEARBOX)
    hv, hf = box(*HUB)
    bv = np.concatenate([gv, hv])
    bf = np.concatenate([gf, hf + len(gv)]).astype(np.int32)
    vpart = np.r_[np.zeros(len(gv), int), np.ones(len(hv), int)]
    top = np.array([[5.6, -0.4, 2.1], [5.6, 0.4, 2.1], [6.4, -0.4, 2.1], [6.4, 0.4, 2.1]])
    roof = top * [1, 2.0, 0] + [0, 0, HEIGHT]
    line_C = np.stack([body_field(top, np.zeros(4, int), n).reshape(4, 3, n),
                       fuselage_field(roof, n).reshape(4, 3, n)], axis=1).reshape(-1, n)
    sensors = np.array([[0.5, -0.5, 1.0], [1.5, 0.5, 1.0], [4.0, 0.0, 0.2], [6.0, 0.9, 2.0],
                        [11.5, 0.0, 1.5], [7.5, -0.9, 2.0]])
    freqs = np.array([3.1, 5.4, 8.2, 12.7, 17.0, 21.3, 26.0, 31.0][:n_modes])
    shapes = np.zeros((n, n_modes))
    for k in range(n_modes):
        shapes[(k + 2) % n, k] = 1.0 if k < 5 else 0.5
        shapes[k % n, k] += 0.4
    f = np.linspace(5.0, 30.0, 300)
    k_s, m, R, M = 5.48e6, 40.0, 4.0, 2000.0
    w2 = (2 * np.pi * f) ** 2
    return {
        "format": np.array("davi-scene-1"), "mesh_hash": np.array(mesh_hash),
        "fuselage_vertices": fv, "fuselage_faces": ff,
        "fuselage_C": fuselage_field(fv, n).astype(np.float32),
        "body_vertices": bv, "body_faces": bf,
        "body_C": body_field(bv, vpart, n).astype(np.float32),
        "body_part": np.r_[np.zeros(len(gf)), np.ones(len(hf))].astype(np.int32),
        "body_names": np.array(["gearbox", "hub"]),
        "body_colors": np.array([[200, 120, 40], [60, 60, 200]], np.uint8),
        "line_points": np.stack([top, roof], axis=1), "line_C": line_C.astype(np.float32),
        "line_names": np.array([f"strut {s}" for s in ("FL", "FR", "RL", "RR")]),
        "sensor_names": np.array(["pilot", "copilot", "cabin floor", "fitting FR", "tail", "fitting RL"]),
        "sensor_positions": sensors,
        "sensor_C": fuselage_field(sensors, n).astype(np.float32),
        "sensor_zones": np.array(["cockpit", "cockpit", "cabin", "fitting", "tail", "fitting"]),
        "frequencies_hz": freqs, "mode_shapes": shapes,
        "mode_descriptions": np.array([f"synthetic mode {k + 1}" for k in range(n_modes)]),
        "tf_freq_hz": f,
        "tf_transmissibility": np.abs((k_s - w2 * m * R * (R - 1)) / (k_s - w2 * (M + m * R * R))),
        "tf_accelerance": np.abs(w2 / (k_s - w2 * (M + m * R * R))) * 1e-1,
        "antiresonance_hz": np.array(np.sqrt(k_s / (m * R * (R - 1))) / (2 * np.pi)),
    }


def make_result(scene: dict, label: str, gain: float = 1.0, duration: float = 1.0,
                dt: float = 2e-3, n_err: int = 3, seed: int = 0) -> dict:
    """Arrays of a result file: q(t) = a sin(2 pi 17 t + phase), exact qdd and its second moment."""
    rng = np.random.default_rng(seed)
    n = scene["mode_shapes"].shape[0]
    t = np.arange(0.0, duration, dt)
    amp = gain * 1e-3 * rng.uniform(0.2, 1.0, n)
    phase = rng.uniform(0, 2 * np.pi, n)
    w = 2 * np.pi * F_TONE_HZ
    q = amp * np.sin(w * t[:, None] + phase)
    qdd = -w * w * q
    ns = len(scene["sensor_names"])
    sensor_acc = (scene["sensor_C"].astype(np.float64) @ qdd.T).T.reshape(len(t), ns, 3)
    meta = {"label": label, "mesh_hash": str(scene["mesh_hash"]), "preset": "synthetic",
            "n_coordinates": n}
    return {
        "format": np.array("davi-result-1"), "meta": np.array(json.dumps(meta)),
        "time": t, "q": q.astype(np.float32), "qdd_second_moment": qdd.T @ qdd / len(t),
        "actuator_force": (label != "passive") * 100 * gain * np.sin(w * t[:, None] + np.arange(4)),   # passive: none
        "actuator_names": np.array(["FR", "FL", "RR", "RL"]),
        "error_signals": sensor_acc[:, :n_err, 2].copy(),
        "error_sensor_names": np.array(list(scene["sensor_names"][:n_err]), dtype=str),
        "sensor_acc": sensor_acc, "sensor_names": scene["sensor_names"],
    }, qdd


def save(path: Path, arrays: dict) -> Path:
    path = Path(path)
    np.savez(path, **arrays)
    return path


def write_case(folder: Path, subdivisions: int = 2, n: int = 8) -> tuple[Path, Path]:
    """Scene file plus a results folder with passive and controller 1; returns (scene, results)."""
    folder = Path(folder)
    scene = make_scene(subdivisions, n)
    scene_path = save(folder / "scene_synthetic.npz", scene)
    results = folder / "results"
    results.mkdir(exist_ok=True)
    save(results / "passive.npz", make_result(scene, "passive", 1.0, n_err=0, seed=1)[0])
    save(results / "controller_1.npz", make_result(scene, "controller 1", 0.5, seed=2)[0])
    (results / "study.json").write_text("{}")
    return scene_path, results


def open_case(case) -> tuple:
    """(scene, ResultStore, problems) of a case written by :func:`write_case` (runs read lazily)."""
    from davi.viewer.artifacts import load_scene
    from davi.viewer.results_store import ResultStore, scan_results_dir

    scene = load_scene(case[0])
    headers, problems = scan_results_dir(case[1], scene)
    return scene, ResultStore(headers, scene), problems


def simulation_result(raw: dict, **meta):
    """The davi.model result object of a :func:`make_result` run (to be saved as davi writes it);
    ``meta`` is added to the run's."""
    from davi.model.results import SimulationResult

    n_t = len(raw["time"])
    zeros = np.zeros((n_t, 4))
    return SimulationResult(
        time=raw["time"], sensor_names=[str(s) for s in raw["sensor_names"]], sensor_acc=raw["sensor_acc"],
        actuator_names=["FR", "FL", "RR", "RL"], actuator_force=raw["actuator_force"], actuator_velocity=zeros,
        strut_force=zeros, current=zeros, voltage=zeros, power=zeros, hub_load=np.zeros((n_t, 6)),
        frequency_hz=np.full(n_t, 17.0), phase=np.zeros(n_t),
        error_sensor_names=[str(s) for s in raw["error_sensor_names"]], error_signals=raw["error_signals"],
        q=raw["q"], qdd_second_moment=raw["qdd_second_moment"],
        meta={**json.loads(str(raw["meta"])), "status": "completed", **meta})
