"""One result type per run, saved as NPZ (arrays) with its JSON metadata inside, written atomically.

The file format ("davi-result-1") is the contract with the viewer (viewer/artifacts.py):
time (T,), q (T, n) float32 coordinate displacements, qdd_second_moment (n, n),
actuator_force (T, 4) [N], actuator_names, error_signals (T, E), error_sensor_names,
sensor_acc (T, Ns, 3) [m/s²], sensor_names, plus strut_force (T, 4) [N],
actuator_velocity (T, 4) [m/s], current / voltage / power (T, 4), hub_load (T, 6),
frequency_hz (T,), phase (T,), controller_time / controller_state, meta (JSON string), and
the run statistics "stat.<kind>.<field>" (kind abs_max | mean | mean_square, per channel).

Two ways of storing a run (meta "store"):

- "full": every solver step (h = 1 ms by default), float64 (q float32), uncompressed.
- "compact" (default): every time history, q included, kept at every k-th step so that the
  stored rate is COMPACT_RATE_HZ (250 Hz at h = 1 ms: every 4th step), plain samples (no
  filtering), float32, uncompressed (deflate saved 9 % of the size for 15 times the writing
  time of a linear-engine run's file). What the tables need is exact all the same: the
  statistics are computed from every step before thinning, and qdd_second_moment (float64)
  is the mean over every step.
"""
from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

FORMAT = "davi-result-1"
STORES = ("compact", "full")
COMPACT_RATE_HZ = 250.0
# time histories (first axis = time) and the ones with statistics
HISTORIES = ("time", "sensor_acc", "actuator_force", "actuator_velocity", "strut_force", "current", "voltage",
             "power", "hub_load", "frequency_hz", "phase", "error_signals", "q")
STAT_FIELDS = ("sensor_acc", "actuator_force", "actuator_velocity", "strut_force", "current", "voltage", "power",
               "hub_load", "error_signals")
STAT_KINDS = ("abs_max", "mean", "mean_square")
FLOAT64_IN_COMPACT = ("time", "phase", "qdd_second_moment")   # time stamps and the exact second moment


def history_statistics(res: "SimulationResult") -> dict[str, np.ndarray]:
    """{"<kind>.<field>": per-channel statistic over every stored step} (NaN for an empty run)."""
    out = {}
    for name in STAT_FIELDS:
        a = np.asarray(getattr(res, name), dtype=float)
        if len(a) == 0:
            for kind in STAT_KINDS:
                out[f"{kind}.{name}"] = np.full(a.shape[1:], np.nan)
            continue
        out[f"abs_max.{name}"] = np.max(np.abs(a), axis=0)
        out[f"mean.{name}"] = np.mean(a, axis=0)
        out[f"mean_square.{name}"] = np.mean(a * a, axis=0)
    return out


def thinning_step(time: np.ndarray, rate_hz: float = COMPACT_RATE_HZ) -> int:
    """k such that every k-th sample of the uniform ``time`` is stored at about ``rate_hz`` (at least)."""
    if len(time) < 2:
        return 1
    return max(1, int(np.floor(1.0 / (rate_hz * float(time[1] - time[0])) + 1e-9)))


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
    qdd_second_moment: np.ndarray    # (n, n) mean of q̈ q̈ᵀ over every step of the run
    controller_time: np.ndarray = field(default_factory=lambda: np.zeros(0))     # (K,) [s]
    controller_state: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  # (K, m), e.g. FXLMS weights
    meta: dict = field(default_factory=dict)  # label, preset, mesh_hash, status, wall time, store, ...
    stats: dict | None = None        # history_statistics over every step (None: computed from the arrays)

    @property
    def completed(self) -> bool:
        return self.meta.get("status", "completed") == "completed"

    def sensor(self, name: str) -> np.ndarray:
        """(T, 3) acceleration of one named point."""
        return self.sensor_acc[:, self.sensor_names.index(name)]

    def stat(self, kind: str, name: str) -> np.ndarray:
        """Statistic ``kind`` (abs_max | mean | mean_square) of history ``name`` over every solver step,
        per channel: exact also for a compact file, whose histories are thinned."""
        if self.stats is None:
            self.stats = history_statistics(self)
        return self.stats[f"{kind}.{name}"]

    def save(self, path: str | Path, store: str = "compact") -> Path:
        """Write ``path`` (.npz) atomically (a temporary file in the same folder, then rename),
        ``store`` = "compact" (thinned, float32, compressed) or "full" (every step)."""
        if store not in STORES:
            raise ValueError(f"store {store!r}: use one of {', '.join(STORES)}")
        path = Path(path).with_suffix(".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        k = thinning_step(self.time) if store == "compact" else 1
        meta = dict(self.meta, store=store,
                    stored_step_s=float(k * (self.time[1] - self.time[0])) if len(self.time) > 1 else None)
        arrays = {f"stat.{key}": value for key, value in (self.stats or history_statistics(self)).items()}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "stats":
                continue
            if f.name == "meta":
                arrays["meta"] = np.array(json.dumps(meta))
            elif isinstance(value, list):
                arrays[f.name] = np.array(value, dtype=str)
            else:
                value = np.asarray(value)
                if f.name in HISTORIES or f.name in ("controller_time", "controller_state"):
                    value = value[::k]
                if store == "compact" and value.dtype.kind == "f" and f.name not in FLOAT64_IN_COMPACT:
                    value = value.astype(np.float32)
                arrays[f.name] = value
        arrays["format"] = np.array(FORMAT)
        from .cache import write_atomic      # unique temporary name, removed if interrupted
        return write_atomic(path, lambda fh: np.savez(fh, allow_pickle=False, **arrays))

    @classmethod
    def load(cls, path: str | Path) -> "SimulationResult":
        """Read a result file; float arrays come back as float64 (q as float32)."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                if str(z["format"]) != FORMAT:
                    raise ValueError(f"{path}: format {str(z['format'])!r}, expected {FORMAT!r}")
                values = {}
                for f in fields(cls):
                    if f.name == "stats":
                        continue
                    a = z[f.name]
                    values[f.name] = (json.loads(str(a)) if f.name == "meta"
                                      else [str(s) for s in a] if a.dtype.kind == "U"
                                      else a.astype(np.float32 if f.name == "q" else float) if a.dtype.kind == "f"
                                      else a)
                stats = {k[5:]: z[k].astype(float) for k in z.files if k.startswith("stat.")}
        except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            raise ValueError(f"{path}: not a readable davi result ({exc})") from None
        return cls(**values, stats=stats or None)
