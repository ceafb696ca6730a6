"""The linear engine (model/engine_linear.py) behind the :class:`~davi.model.engines.Engine` interface:
a run of a Plant (linearised here) or of its cached :class:`~davi.model.linear_model.LinearModel`."""
from __future__ import annotations

from typing import Sequence

import numpy as np

from . import interrupt
from .engine_linear import LinearEngine, Start
from .engine_interface import PlantChange
from .linear_model import LinearModel
from .run_meta import plant_view, run_meta
from .step_logic import StepLogic
from .travel import installed_travel


class LinearRun:
    """``prepared``: a :class:`~davi.model.engine_linear.LinearEngine` of the run's plant and step to
    reuse between runs (its tables and its memo of the hub load's response), or None."""

    def __init__(self, prepared: LinearEngine | None = None):
        self.prepared = prepared

    def engine_of(self, plant) -> LinearEngine:
        if self.prepared is not None:
            return self.prepared
        return plant.engine() if isinstance(plant, LinearModel) else LinearEngine.for_plant(plant)

    def run(self, plant, logic: StepLogic, duration: float, label: str,
            plant_changes: Sequence[PlantChange] = ()) -> dict:
        _, _, q0, facts = plant_view(plant)
        installed = installed_travel(facts.get("installed_travel"))
        with interrupt.deferred():
            engine = self.engine_of(plant)
            out = engine.run(logic, duration) if not plant_changes else \
                self._run_changes(engine, logic, duration, sorted(plant_changes, key=lambda c: c.at_s))
        out["travel"] = out.pop("stroke") + installed.static_offset_m
        for k in ("forces", "z", "x_r"):
            out.pop(k)
        if q0 is not None:                     # the linear engine steps the motion about the equilibrium
            out["q"] = out["q"] + np.asarray(q0, dtype=out["q"].dtype)
        out["meta"] = {**run_meta(plant, label, duration, "linear", out.pop("wall_time_s")), **out["meta"]}
        return out

    @staticmethod
    def _run_changes(engine: LinearEngine, logic: StepLogic, duration: float, changes) -> dict:
        """The run in parts, one per plant (each change's ``plant``: a model.mass_event.ChangedPlant), the
        physical state (q, q̇) and the actuator force carried across each change."""
        h, n = engine.h, engine.lp.n
        ends = [int(round(c.at_s / h)) for c in changes] + [int(round(duration / h))]
        parts, start, rigid = [], Start(0, np.zeros(engine.sys.m, complex), np.zeros(2 * engine.sys.r), np.zeros(4),
                                        final=False), []
        for i, end in enumerate(ends):
            if end > start.first:
                part = engine.run(logic, end * h, start)
                parts.append(part)
                if logic.stop or len(part["time"]) < end - start.first + 1:
                    break
                q, qd = engine.physical_state(part["z"][-1], part["x_r"][-1])
                u0 = part["forces"][-1]
            if i == len(changes):
                break
            rigid.append(rigid_amplitudes(engine.lp, q if parts else np.zeros(n)))
            engine = LinearEngine(changes[i].plant.lp, h, engine.rotation_index)
            z0, x0 = engine.modal_state(q, qd) if parts else (start.z0, start.x0)
            start = Start(end, z0, x0, u0 if parts else np.zeros(4), changes[i].plant.loads, final=i == len(changes) - 1)
        out = joined(parts)
        q_end = out["q"][-1].astype(float)
        out["meta"]["plant_changes"] = [{"at_s": c.at_s, "rigid_at_change": r.tolist(),
                                         "rigid_at_end": rigid_amplitudes(engine.lp, q_end).tolist()}
                                        for c, r in zip(changes, rigid)]
        return out


def rigid_amplitudes(lp, q: np.ndarray) -> np.ndarray:
    """(6,) the rigid-body part of q: translations x, y, z [m] and rotations [rad] (about the centre of
    the plant's rigid motions), by the M-orthogonal projection on them."""
    r = lp.rigid
    return np.linalg.solve(r.T @ lp.M @ r, r.T @ (lp.M @ q))


def joined(parts: list) -> dict:
    """One run's arrays of its parts (each part's first row replaces the last of the one before: at the
    change the plant is the new one); the time-averaged q̈ second moment; warnings and largest rotation."""
    out = dict(parts[0])
    for k in ("time", "sensor_acc", "strut_force", "actuator_velocity", "stroke", "q", "forces", "z", "x_r"):
        out[k] = np.concatenate([p[k][:-1] for p in parts[:-1]] + [parts[-1][k]])
    rows = np.array([len(p["time"]) for p in parts], dtype=float)
    out["qdd_second_moment"] = sum(w * p["qdd_second_moment"] for w, p in zip(rows, parts)) / rows.sum()
    out["wall_time_s"] = sum(p["wall_time_s"] for p in parts)
    meta = dict(parts[0]["meta"])
    meta["warnings"] = [w for p in parts for w in p["meta"]["warnings"]]
    meta["modal_coupling_dropped"] = max(p["meta"]["modal_coupling_dropped"] for p in parts)
    if "max_rotation_rad" in meta:
        meta["max_rotation_rad"] = max(p["meta"]["max_rotation_rad"] for p in parts)
    out["meta"] = meta
    return out
