"""Test-only small synthetic study folder: a box fuselage scene and SimulationResult files of a sweep."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import trimesh

from davi.model.results import SimulationResult

SENSORS = {"pilot_seat": (1.0, -0.4, 0.5), "copilot_seat": (1.0, 0.4, 0.5), "deck_1": (4.0, 0.0, 0.0),
           "fitting_FR": (5.0, 0.5, 2.0), "fitting_FL": (5.0, -0.5, 2.0),
           "fitting_RR": (6.0, 0.5, 2.0), "fitting_RL": (6.0, -0.5, 2.0), "tail_rotor": (11.5, 0.0, 1.5)}
ACTUATORS = ["FR", "FL", "RR", "RL"]
N = 6   # coordinates


def write_scene(path: Path) -> Path:
    """Scene-file arrays the figures read: fuselage vertices/faces/C, sensor names and positions."""
    mesh = trimesh.creation.box(extents=(12.0, 2.0, 2.0))
    mesh = mesh.subdivide().subdivide()
    verts = np.asarray(mesh.vertices) + (6.0, 0.0, 1.0)
    c = np.zeros((len(verts), 3, N))
    c[:, 2, 0] = 1.0
    for k in range(1, N):
        c[:, 2 - k % 2, k] = np.sin(k * np.pi * verts[:, 0] / 12.0)
    np.savez(path, fuselage_vertices=verts, fuselage_faces=np.asarray(mesh.faces, np.int32),
             fuselage_C=c.reshape(-1, N).astype(np.float32), sensor_names=np.array(list(SENSORS)),
             sensor_positions=np.array(list(SENSORS.values())))
    return path


def sweep_result(label: str, gain: float, channels: list[str], duration: float = 2.0, dt: float = 5e-4,
                 seed: int = 0) -> SimulationResult:
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration + dt / 2, dt)
    f = 15.0 + 4.0 * t / duration
    phase = 2 * np.pi * np.cumsum(f) * dt
    q = gain * 1e-3 * np.sin(phase[:, None] + rng.uniform(0, 2 * np.pi, N))
    qdd = -(2 * np.pi * f[:, None]) ** 2 * q
    acc = (gain * rng.uniform(0.05, 0.5, (len(SENSORS), 3)))[None] * np.sin(phase)[:, None, None]
    force = (1.0 - gain) * 30.0 * np.sin(phase[:, None] + np.arange(4))
    z4 = np.zeros((len(t), 4))
    weights = np.repeat((1.0 - gain) * np.linspace(0, 1, len(t))[:, None], 8, axis=1)
    return SimulationResult(
        time=t, sensor_names=list(SENSORS), sensor_acc=acc, actuator_names=ACTUATORS, actuator_force=force,
        actuator_velocity=z4, strut_force=z4, current=force / 38.8, voltage=force / 38.8 * 1.4, power=z4,
        hub_load=np.zeros((len(t), 6)), frequency_hz=f, phase=phase, error_sensor_names=channels,
        error_signals=acc[:, :len(channels), 2] if channels else np.zeros((len(t), 0)),
        q=q.astype(np.float32), qdd_second_moment=qdd.T @ qdd / len(t), controller_time=t,
        controller_state=weights if channels else np.zeros((0, 0)),
        meta={"label": label, "preset": "synthetic", "status": "completed", "controller_id": label[-1:],
              "controller_label": "test set"})


def write_study(folder: Path) -> dict:
    """passive, controller 1 (two seats) and controller 5 (struts) saved compact, plus their study dict."""
    folder.mkdir(parents=True, exist_ok=True)
    runs = {"passive": (1.0, []), "controller_1": (0.6, ["pilot_seat:z", "copilot_seat:z"]),
            "controller_5": (0.8, ["strut_FR", "strut_FL", "strut_RR", "strut_RL"])}
    study = {"preset": "synthetic", "zones": {"cockpit": ["pilot_seat", "copilot_seat"], "cabin": ["deck_1"],
                                               "global": list(SENSORS)},
             "load_case": {"sweep_hz": [15.0, 19.0], "duration_s": 2.0, "hub_amplitudes": [0, 0, 8000.0, 0, 0, 0]},
             "controllers": {"passive": {"status": "completed"}}}
    for k, (label, (gain, channels)) in enumerate(runs.items()):
        sweep_result(label, gain, channels, seed=k).save(folder / f"{label}.npz")
        if channels:
            study["controllers"][label.split("_")[1]] = {"label": "test set", "error_sensors": channels,
                                                        "status": "completed"}
    (folder / "study.json").write_text(json.dumps(study))
    return study
