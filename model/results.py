"""One result type per run, saved as NPZ (arrays) with its JSON metadata inside, written atomically.

The file format ("davi-result-1") is the contract with the viewer (viewer/artifacts.py):
``time`` (T,), ``q`` (T, n) float32 coordinate displacements, ``qdd_second_moment`` (n, n),
``actuator_force`` (T, 4) [N], ``actuator_names``, ``error_signals`` (T, E), ``error_sensor_names``,
``sensor_acc`` (T, Ns, 3) [m/s²], ``sensor_names``, plus ``strut_force`` (T, 4) [N],
``actuator_velocity`` (T, 4) [m/s], ``current`` / ``voltage`` / ``power`` (T, 4), ``hub_load``
(T, 6), ``frequency_hz`` (T,), ``phase`` (T,), ``meta`` (JSON string).
"""
from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

FORMAT = "davi-result-1"


@dataclass
class SimulationResult:
    time: np.ndarray                 # (T,) [s]
    sensor_names: list               # Ns accelerometer names
    sensor_acc: np.ndarray           # (T, Ns, 3) global accelerations [m/s²]
    actuator_names: list             # ("FR", "FL", "RR", "RL")
    actuator_force: np.ndarray       # (T, 4) [N], + pushes the bob up and the MGB down
    actuator_velocity: np.ndarray    # (T, 4) [m/s] bob minus MGB bracket, vertical
    strut_force: np.ndarray          # (T, 4) axial strut force [N] (tension +)
    current: np.ndarray              # (T, 4) [A]
    voltage: np.ndarray              # (T, 4) [V]
    power: np.ndarray                # (T, 4) [W]
    hub_load: np.ndarray             # (T, 6) [N, N m]
    frequency_hz: np.ndarray         # (T,) bΩ
    phase: np.ndarray                # (T,) rotor reference phase [rad]
    error_sensor_names: list         # E controller channels ([] when passive)
    error_signals: np.ndarray        # (T, E)
    q: np.ndarray                    # (T, n) float32 ODE2 coordinate displacements
    qdd_second_moment: np.ndarray    # (n, n) mean of q̈ q̈ᵀ over the run
    controller_time: np.ndarray = field(default_factory=lambda: np.zeros(0))     # (K,) [s]
    controller_state: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  # (K, m), e.g. FXLMS weights
    meta: dict = field(default_factory=dict)  # label, preset, mesh_hash, status, wall time, ...

    @property
    def completed(self) -> bool:
        return self.meta.get("status", "completed") == "completed"

    def sensor(self, name: str) -> np.ndarray:
        """(T, 3) acceleration of one named point."""
        return self.sensor_acc[:, self.sensor_names.index(name)]

    def save(self, path: str | Path) -> Path:
        """Write ``path`` (.npz) atomically: a temporary file in the same folder, then rename."""
        path = Path(path).with_suffix(".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "meta":
                arrays["meta"] = np.array(json.dumps(value))
            elif isinstance(value, list):
                arrays[f.name] = np.array(value, dtype=str)
            else:
                arrays[f.name] = value
        arrays["format"] = np.array(FORMAT)
        from .cache import write_atomic      # unique temporary name, removed if interrupted
        return write_atomic(path, lambda fh: np.savez(fh, allow_pickle=False, **arrays))

    @classmethod
    def load(cls, path: str | Path) -> "SimulationResult":
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                if str(z["format"]) != FORMAT:
                    raise ValueError(f"{path}: format {str(z['format'])!r}, expected {FORMAT!r}")
                values = {}
                for f in fields(cls):
                    a = z[f.name]
                    values[f.name] = (json.loads(str(a)) if f.name == "meta"
                                      else [str(s) for s in a] if a.dtype.kind == "U" else a)
        except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            raise ValueError(f"{path}: not a readable davi result ({exc})") from None
        return cls(**values)
