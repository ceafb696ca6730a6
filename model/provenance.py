"""What made a result: the code (``code_version``) and the parameters (``parameters_hash``,
``plant_hash``), recorded in every result file and in study.json."""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import subprocess
from importlib import metadata
from pathlib import Path

from .params_base import to_table

# the tables that make the plant (what the viewer's scene is built from): fuselage, suspension,
# actuator and, where the parameter set has one, the flight state
PLANT_TABLES = ("fuselage", "gearbox", "sarib", "engines", "actuator", "flight")


def _digest(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:16]


def plant_table(scenario) -> dict:
    """The plant's parameter tables of ``scenario`` (see ``PLANT_TABLES``)."""
    names = {f.name for f in dataclasses.fields(scenario)}
    return {k: to_table(getattr(scenario, k)) for k in PLANT_TABLES if k in names}


def plant_hash(scenario) -> str:
    """Hash of the plant (fuselage, suspension, actuator, flight state): results with the same
    plant hash can be drawn on the same scene."""
    return _digest(plant_table(scenario))


def parameters_hash(scenario, control=None) -> str:
    """Hash of every parameter of the run: the whole scenario and, when given, the control set."""
    tables = to_table(scenario)
    if control is not None:
        tables["control"] = to_table(control) if dataclasses.is_dataclass(control) else control
    return _digest(tables)


def _git(folder: Path, *args: str) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(folder), *args], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout if out.returncode == 0 else None


@functools.lru_cache(maxsize=1)
def code_version() -> dict:
    """``{"package": version, "git_commit": sha or None, "git_dirty": bool or None}``: the commit
    and dirty flag where the package runs from a git work tree (an editable install)."""
    try:
        version = metadata.version("davi")
    except metadata.PackageNotFoundError:
        version = "unknown"
    here = Path(__file__).resolve().parent
    commit = _git(here, "rev-parse", "HEAD")
    status = _git(here, "status", "--porcelain", "--untracked-files=no") if commit else None
    return {"package": version, "git_commit": commit.strip() if commit else None,
            "git_dirty": bool(status.strip()) if status is not None else None}


def record_provenance(meta: dict, scenario, control=None) -> dict:
    """Add ``code_version``, ``parameters_hash`` and ``plant_hash`` to a result's metadata."""
    meta.update(code_version=code_version(), parameters_hash=parameters_hash(scenario, control),
                plant_hash=plant_hash(scenario))
    return meta
