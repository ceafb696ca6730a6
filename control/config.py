"""Controller configurations of the study (``data/control.toml``), loaded by the typed loader.

The shipped file is complete; a ``--control`` file and the control tables of a ``--params`` file
are partial overrides layered on it, in that order (any key of any table; each key checked where it
is written). The law's tables come from the registry (control/laws/__init__.py): ``[fxlms]`` (the
shared sampling keys and the FXLMS keys), ``[observer]``, ``[estimator]``; ``[law] algorithm`` names
the law of every controller unless a controller table's own ``algorithm`` key says otherwise. Old
files' keys ``[fxlms] algorithm``, ``observer_*`` and ``estimator_*`` are read as those tables' keys.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from davi.control.laws import ALGORITHMS, LAWS
from davi.control.laws.fxlms.params import FxlmsParams
from davi.model.params_base import (ParameterError, check_value, from_table, integer, merge, names, positive,
                                    quantity, read_toml, text)

CONTROLLER_IDS = ("1", "2", "3", "4", "5", "6")     # the seed's study: tables [controller_1] .. [controller_6]
NAME_CHARS = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-")

__all__ = ["ALGORITHMS", "CONTROLLER_IDS", "ControlParams", "ControllerConfig", "FxlmsParams", "controller_algorithm",
           "controller_config", "controller_sensors", "load_control"]


@dataclass(frozen=True)
class ZoneParams:
    cockpit: tuple = names("cockpit points (seats and feet)", 1)
    cabin: tuple = names("cabin points (deck and frame 6)", 1)


@dataclass(frozen=True)
class LawChoice:
    algorithm: str = text(ALGORITHMS, "the law of every controller: " + "; ".join(
        f"{law.name}: {law.summary}" for law in LAWS.values()) + "; a controller table's own key algorithm overrides it")


@dataclass(frozen=True)
class TachometerParams:
    pulses_per_rev: int = integer(1, 10000, "tachometer pulses per rotor revolution")
    blades: int = integer(1, 12, "blades b: bΩ = b x rotor speed")
    jitter_s: float = quantity("s", 0.0, 1e-2, doc="peak timing jitter of a pulse edge (uniform)")
    resolution_s: float = quantity("s", 0.0, 1e-2, doc="resolution of the capture timer (0: exact)")
    seed: int = integer(0, None, "seed of the jitter (a run is reproducible)")


@dataclass(frozen=True)
class ControllerConfig:
    label: str = text(doc="short name")
    channels: tuple = names("error channels (see data/control.toml)", 1)
    mu_scale: float = positive("-", "multiplies the step size of the [fxlms] table")


@dataclass(frozen=True)
class ControlParams:
    zones: ZoneParams
    fxlms: FxlmsParams          # the shared sampling keys and the FXLMS law's
    tachometer: TachometerParams
    controllers: dict           # id -> ControllerConfig
    algorithm: str              # [law] algorithm: every controller's law unless its table names another
    laws: dict                  # law name -> its parameters ([observer], [estimator], ...; FXLMS's are ``fxlms``)
    algorithms: dict = None     # id -> the controller table's own ``algorithm`` (absent: ``algorithm``)
    sensors: dict = dataclasses.field(default_factory=dict)   # id -> {placed sensor: (x, y, z) [m]}

    def law_params(self, name: str):
        """The parameters of law ``name`` (its table of the registry; the ``[fxlms]`` table's are ``fxlms``)."""
        return self.fxlms if LAWS[name].table == "fxlms" else self.laws[name]


SEED_TABLES = tuple(f"controller_{i}" for i in CONTROLLER_IDS)
# the typed tables: name -> dataclass (the laws' from the registry)
TYPED = {"zones": ZoneParams, "law": LawChoice, "tachometer": TachometerParams,
         **{law.table: law.params for law in LAWS.values()}, **{t: ControllerConfig for t in SEED_TABLES}}
TABLES = (*TYPED, "controllers")       # every table a control file may have


def load_control(path: str | Path | None = None, params: str | Path | None = None,
                 algorithm: str | None = None) -> ControlParams:
    """The shipped ``data/control.toml``, then ``path`` (a ``--control`` file) and the control tables of
    ``params`` (a ``--params`` file; its plant tables are the scenario's) layered on it, then
    ``algorithm`` (``--algorithm``: every controller's law, over the files' global and per-controller
    keys). Errors name the file, key and allowed range.

    Controllers: ``[controller_1]`` .. ``[controller_6]`` (the seed's study, ids "1"-"6") and any
    number of named ones, ``[controllers.NAME]`` (letters, digits, ``_``, ``-``), with the same keys
    and an optional ``[controllers.NAME.sensors]`` table of placed accelerometers, name = [x, y, z]
    [m] (snapped to the nearest fuselage surface node of the reduced body, no re-mesh; see
    control/placement_sensors.py). ``davi-simulate placement`` writes such a file.
    """
    from davi.model.paths import data_dir
    shipped = data_dir() / "control.toml"
    table, origin = {}, {}
    layers = [(shipped, False)] + ([(Path(path), False)] if path is not None else []) \
        + ([(Path(params), True)] if params is not None else [])
    for file, from_params in layers:
        part = read_toml(file)
        if from_params:                          # the plant's tables are the scenario loader's
            part = {k: v for k, v in part.items() if k in TABLES}
        part = _checked_layer(file, _legacy_keys(file, part))
        origin.update({k: file for k in part})
        origin.update({f"controllers.{n}": file for n in part.get("controllers", {})})
        table = merge(table, part)
    for key in TYPED:
        if key not in table:
            raise ParameterError(f"{shipped}: table [{key}] is missing")
    overrides = pop_algorithm_overrides(table, origin)
    if algorithm is not None:
        if algorithm not in ALGORITHMS:
            raise ParameterError(f"--algorithm {algorithm!r}: choose one of {', '.join(ALGORITHMS)}")
        table["law"]["algorithm"], overrides = algorithm, {}
    read = {key: from_table(cls, table[key], origin[key], f"{key}.") for key, cls in TYPED.items()}
    controllers = {i: read[f"controller_{i}"] for i in CONTROLLER_IDS}
    named = table.get("controllers", {})
    sensors = {}
    for name, entry in named.items():
        where = origin[f"controllers.{name}"]
        controllers[_checked_name(where, name)], sensors[name] = _named_controller(where, name, entry)
    return ControlParams(
        zones=read["zones"], fxlms=read["fxlms"], tachometer=read["tachometer"], controllers=controllers,
        algorithm=read["law"].algorithm,
        laws={name: read[law.table] for name, law in LAWS.items() if law.table != "fxlms"},
        algorithms=overrides, sensors={k: v for k, v in sensors.items() if v})


def _legacy_keys(file, part: dict) -> dict:
    """``part`` with the old ``[fxlms]`` keys of the laws (``algorithm``, ``observer_*``, ``estimator_*``)
    as keys of their own tables (checked here, named as written); a key the file also gives in the new
    table keeps that one."""
    fx = part.get("fxlms")
    if not isinstance(fx, dict):
        return part
    part, fx = dict(part), dict(fx)
    moves = [("algorithm", "law", "algorithm", LawChoice)]
    for law in LAWS.values():
        if law.legacy_prefix:
            moves += [(law.legacy_prefix + f.name, law.table, f.name, law.params) for f in dataclasses.fields(law.params)]
    for old, table, new, cls in moves:
        if old in fx:
            meta = {f.name: f.metadata for f in dataclasses.fields(cls)}[new]
            value = check_value(fx.pop(old), meta, f"{file}: fxlms.{old}")
            target = dict(part.get(table, {}))
            target.setdefault(new, list(value) if isinstance(value, tuple) else value)
            part[table] = target
    part["fxlms"] = fx
    return part


def _checked_layer(file, part: dict) -> dict:
    """``part``'s tables and keys known and each value in its range, named with ``file`` (a partial
    layer: missing keys come from the layers below)."""
    for key, sub in part.items():
        if key not in TABLES:
            raise ParameterError(f"{file}: unknown table [{key}] (allowed: {', '.join(TYPED)}, controllers.NAME)")
        if not isinstance(sub, dict):
            raise ParameterError(f"{file}: [{key}] must be a table")
        if key == "controllers":
            continue
        fields = {f.name: f.metadata for f in dataclasses.fields(TYPED[key])}
        for name, value in sub.items():
            if name == "algorithm" and key in SEED_TABLES:
                continue                          # a controller's own law: pop_algorithm_overrides checks it
            if name not in fields:
                raise ParameterError(f"{file}: unknown key {key}.{name} (allowed keys in [{key}]: "
                                     f"{', '.join(fields)})")
            check_value(value, fields[name], f"{file}: {key}.{name}")
    named = part.get("controllers", {})
    for name, entry in named.items():
        if not isinstance(entry, dict):
            raise ParameterError(f"{file}: controllers.{name} must be a table")
    return part


def _checked_name(path, name: str) -> str:
    if name in CONTROLLER_IDS or name == "passive" or not name or set(name) - NAME_CHARS:
        raise ParameterError(f"{path}: [controllers.{name}]: a controller name is letters, digits, '_' or '-', "
                             f"not 'passive' nor one of the seed's ids {', '.join(CONTROLLER_IDS)}")
    return name


def _named_controller(path, name: str, entry) -> tuple[ControllerConfig, dict]:
    """``[controllers.NAME]`` with its optional ``sensors`` table (name -> [x, y, z] m)."""
    prefix = f"controllers.{name}."
    if not isinstance(entry, dict):
        raise ParameterError(f"{path}: {prefix.rstrip('.')} must be a table")
    entry = dict(entry)
    sensors = entry.pop("sensors", {})
    if not isinstance(sensors, dict):
        raise ParameterError(f"{path}: {prefix}sensors must be a table: name = [x, y, z] (m)")
    placed = {}
    for sensor, xyz in sensors.items():
        ok = (isinstance(xyz, list) and len(xyz) == 3 and all(isinstance(v, (int, float)) for v in xyz)
              and all(abs(v) <= 100.0 for v in xyz))
        if not ok or set(sensor) - NAME_CHARS:
            raise ParameterError(f"{path}: {prefix}sensors.{sensor} must be [x, y, z] in m, each within "
                                 "[-100, 100] (a name of letters, digits, '_' or '-')")
        placed[sensor] = tuple(float(v) for v in xyz)
    return from_table(ControllerConfig, entry, path, prefix), placed


def controller_config(params: ControlParams, controller_id) -> ControllerConfig:
    """The configuration of controller ``controller_id`` ("1"-"6" or a name) with a clear error otherwise."""
    key = str(controller_id)
    if key not in params.controllers:
        raise ParameterError(f"unknown controller {controller_id!r}: choose one of {', '.join(params.controllers)} "
                             "(named controllers are [controllers.NAME] tables of the --control file)")
    return params.controllers[key]


def pop_algorithm_overrides(table: dict, origin: dict) -> dict:
    """Remove and check the optional key ``algorithm`` of every controller table (``origin``: table ->
    the file that set it last): {controller id or name: value}."""
    out = {}
    tables = [(f"controller_{i}", table.get(f"controller_{i}"), i) for i in CONTROLLER_IDS]
    tables += [(f"controllers.{n}", sub, n) for n, sub in table.get("controllers", {}).items()]
    for name, sub, key in tables:
        if isinstance(sub, dict) and "algorithm" in sub:
            value = sub.pop("algorithm")
            if value not in ALGORITHMS:
                raise ParameterError(f"{origin[name]}: {name}.algorithm = {value!r} is not one of "
                                     f"{', '.join(ALGORITHMS)}")
            out[key] = value
    return out


def controller_algorithm(params: ControlParams, controller_id) -> str:
    """The control law of controller ``controller_id``: its table's ``algorithm``, else ``[law] algorithm``."""
    return (params.algorithms or {}).get(str(controller_id), params.algorithm)


def controller_sensors(params: ControlParams, controller_id) -> dict:
    """The placed accelerometers of a controller (name -> (x, y, z) [m]); empty for the seed's ones."""
    return dict(params.sensors.get(str(controller_id), {}))
