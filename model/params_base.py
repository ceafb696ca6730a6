"""Typed parameter fields and the one TOML loader every parameter set goes through.

A parameter dataclass declares each field with :func:`quantity` (a number with unit and
allowed range), :func:`integer`, :func:`flag`, :func:`text` or :func:`vector` (fixed-length
list of numbers). :func:`from_table` turns a TOML table into the dataclass and rejects unknown
keys, missing keys, wrong types and out-of-range values with an error that names the file,
the dotted key and the allowed range. Nested dataclass fields are nested TOML tables.
"""
from __future__ import annotations

import dataclasses
import functools
import math
import tomllib
from pathlib import Path
from typing import Any, get_type_hints


class ParameterError(ValueError):
    """A parameter file is not valid; the message names file, key and allowed range."""


def _meta(kind: str, unit: str, lo, hi, lo_open: bool, hi_open: bool, doc: str, length=None, choices=None):
    return {"kind": kind, "unit": unit, "lo": lo, "hi": hi, "lo_open": lo_open,
            "hi_open": hi_open, "doc": doc, "length": length, "choices": choices}


def quantity(unit: str, lo: float | None = None, hi: float | None = None, *,
             lo_open: bool = False, hi_open: bool = False, doc: str = ""):
    """A real number in SI ``unit`` within [lo, hi] (open ends where ``lo_open``/``hi_open``)."""
    return dataclasses.field(metadata=_meta("float", unit, lo, hi, lo_open, hi_open, doc))


def positive(unit: str, doc: str = "", hi: float | None = None):
    """A real number > 0 (masses, stiffnesses, lengths)."""
    return quantity(unit, 0.0, hi, lo_open=True, doc=doc)


def integer(lo: int | None = None, hi: int | None = None, doc: str = ""):
    return dataclasses.field(metadata=_meta("int", "-", lo, hi, False, False, doc))


def flag(doc: str = ""):
    return dataclasses.field(metadata=_meta("bool", "-", None, None, False, False, doc))


def text(choices: tuple[str, ...] | None = None, doc: str = ""):
    return dataclasses.field(metadata=_meta("str", "-", None, None, False, False, doc, choices=choices))


def names(doc: str = "", min_length: int = 0):
    """A list of strings (e.g. sensor names); stored as a tuple."""
    return dataclasses.field(metadata=_meta("strlist", "-", min_length, None, False, False, doc))


def vector(unit: str, length: int, lo: float | None = None, hi: float | None = None, doc: str = ""):
    """A list of ``length`` real numbers, each within [lo, hi]; stored as a tuple."""
    return dataclasses.field(metadata=_meta("vector", unit, lo, hi, False, False, doc, length=length))


def integers(lo: int, hi: int, doc: str = "", min_length: int = 1):
    """A list of at least ``min_length`` integers, each within [lo, hi]; stored as a tuple."""
    return dataclasses.field(metadata={**_meta("ints", "-", lo, hi, False, False, doc), "length": min_length})


def pairs(units: tuple, lo: tuple, hi: tuple, doc: str = "", min_length: int = 1):
    """A list of [a, b] rows (e.g. a profile's [time, value] points), column k within [lo[k], hi[k]]."""
    return dataclasses.field(metadata={**_meta("pairs", " | ".join(units), lo, hi, False, False, doc),
                                       "units": units, "length": min_length})


def range_text(m: dict) -> str:
    lo, hi = m["lo"], m["hi"]
    left = "(" if (lo is None or m["lo_open"]) else "["
    right = ")" if (hi is None or m["hi_open"]) else "]"
    lo_s = "-inf" if lo is None else f"{lo:g}"
    hi_s = "inf" if hi is None else f"{hi:g}"
    unit = "" if m["unit"] == "-" else f" {m['unit']}"
    return f"{left}{lo_s}, {hi_s}{right}{unit}"


def _check_range(x: float, m: dict, where: str) -> None:
    lo, hi = m["lo"], m["hi"]
    bad = (not math.isfinite(x)
           or (lo is not None and (x < lo or (m["lo_open"] and x == lo)))
           or (hi is not None and (x > hi or (m["hi_open"] and x == hi))))
    if bad:
        raise ParameterError(f"{where} = {x!r} is outside the allowed range {range_text(m)}")


def check_value(value: Any, m: dict, where: str):
    """``value`` converted and checked against field metadata ``m`` (a command-line option goes
    through the same checks as a TOML key); ParameterError naming ``where`` otherwise."""
    return _convert(value, m, where)


def _convert(value: Any, m: dict, where: str):
    kind = m["kind"]
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f"{where} must be a number in {range_text(m)}, got {type(value).__name__} {value!r}")
        _check_range(float(value), m, where)
        return float(value)
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParameterError(f"{where} must be an integer in {range_text(m)}, got {type(value).__name__} {value!r}")
        _check_range(value, m, where)
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise ParameterError(f"{where} must be true or false, got {value!r}")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise ParameterError(f"{where} must be a string, got {value!r}")
        if m["choices"] and value not in m["choices"]:
            raise ParameterError(f"{where} = {value!r} is not one of {list(m['choices'])}")
        return value
    if kind == "strlist":
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise ParameterError(f"{where} must be a list of strings, got {value!r}")
        if len(value) < m["lo"]:
            raise ParameterError(f"{where} must name at least {m['lo']} entries, got {value!r}")
        return tuple(value)
    if kind == "vector":
        n = m["length"]
        if not isinstance(value, list) or len(value) != n:
            raise ParameterError(f"{where} must be a list of {n} numbers, got {value!r}")
        return tuple(_convert(v, {**m, "kind": "float"}, f"{where}[{i}]") for i, v in enumerate(value))
    if kind == "ints":
        if not isinstance(value, list) or len(value) < m["length"]:
            raise ParameterError(f"{where} must be a list of at least {m['length']} integers in "
                                 f"{range_text(m)}, got {value!r}")
        return tuple(_convert(v, {**m, "kind": "int"}, f"{where}[{i}]") for i, v in enumerate(value))
    if kind == "pairs":
        if not isinstance(value, list) or len(value) < m["length"] or not all(
                isinstance(r, list) and len(r) == 2 for r in value):
            raise ParameterError(f"{where} must be a list of at least {m['length']} [{', '.join(m['units'])}] "
                                 f"pairs, got {value!r}")
        return tuple(tuple(_convert(x, {**m, "kind": "float", "unit": m["units"][k], "lo": m["lo"][k],
                                        "hi": m["hi"][k]}, f"{where}[{i}][{k}]") for k, x in enumerate(r))
                     for i, r in enumerate(value))
    raise AssertionError(kind)


@functools.lru_cache(maxsize=None)
def _schema(cls) -> tuple[dict, dict]:
    """(type hints, {name: field}) of dataclass ``cls``, resolved once per class (typing's resolution
    of the annotations costs more than reading the table)."""
    return get_type_hints(cls), {f.name: f for f in dataclasses.fields(cls)}


def from_table(cls, table: dict, file: str | Path, prefix: str = ""):
    """Build dataclass ``cls`` from a TOML ``table``; errors name ``file`` and the dotted key."""
    if not isinstance(table, dict):
        raise ParameterError(f"{file}: [{prefix.rstrip('.')}] must be a table")
    hints, fields = _schema(cls)
    unknown = sorted(set(table) - set(fields))
    if unknown:
        raise ParameterError(f"{file}: unknown key {prefix}{unknown[0]} (allowed keys in "
                             f"[{prefix.rstrip('.') or 'top level'}]: {', '.join(fields)})")
    values = {}
    for name, f in fields.items():
        where = f"{file}: {prefix}{name}"
        if name not in table:
            raise ParameterError(f"{where} is missing" + (f" ({range_text(f.metadata)})" if f.metadata else ""))
        typ = hints[name]
        if dataclasses.is_dataclass(typ):
            values[name] = from_table(typ, table[name], file, f"{prefix}{name}.")
        else:
            values[name] = _convert(table[name], f.metadata, where)
    obj = cls(**values)
    check = getattr(obj, "check", None)
    if check is not None:
        problem = check()
        if problem:
            raise ParameterError(f"{file}: [{prefix.rstrip('.') or 'top level'}] {problem}")
    return obj


def read_toml(path: str | Path) -> dict:
    """The TOML table of ``path``; a ParameterError naming the file when it is missing, a folder,
    unreadable, not UTF-8 or not valid TOML."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ParameterError(f"{path}: parameter file not found") from None
    except IsADirectoryError:
        raise ParameterError(f"{path}: is a folder, expected a TOML parameter file") from None
    except PermissionError:
        raise ParameterError(f"{path}: parameter file not readable (permissions)") from None
    except UnicodeDecodeError as exc:
        raise ParameterError(f"{path}: not a UTF-8 text file (byte {exc.start}: {exc.reason})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{path}: not valid TOML ({exc})") from None
    except OSError as exc:
        raise ParameterError(f"{path}: cannot read the parameter file ({exc.strerror})") from None


def merge(base: dict, override: dict) -> dict:
    """Deep-merge ``override`` into a copy of ``base`` (tables merge, values replace)."""
    out = dict(base)
    for k, v in override.items():
        out[k] = merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def preset_files(preset: str, data: Path) -> list[Path]:
    """The override files of ``preset``: none for "default", else ``data/presets/<preset>.toml``."""
    if preset == "default":
        return []
    path = Path(data) / "presets" / f"{preset}.toml"
    if not path.is_file():
        known = sorted(p.stem for p in (Path(data) / "presets").glob("*.toml"))
        raise ParameterError(f"preset {preset!r} is not one of {['default', *known]} ({path} does not exist)")
    return [path]


def apply_layers(table: dict, origin: dict, files, only: str | None = None, skip=()) -> tuple[dict, dict]:
    """Merge each TOML file of ``files`` into ``table`` in order (a preset, then an override file):
    its tables must exist in ``table`` or be one of ``skip`` (another loader's, left out here);
    ``origin`` (table -> file) records the last file per table. With ``only``, just that table of
    each file is used."""
    for path in files:
        part = {k: v for k, v in read_toml(path).items() if k not in skip}
        if only is not None:
            part = {only: part[only]} if only in part else {}
        for k in part:
            if k not in table:
                raise ParameterError(f"{path}: unknown table [{k}] (allowed: {', '.join([*table, *skip])})")
            origin[k] = path
        table = merge(table, part)
    return table, origin


def to_table(obj) -> dict:
    """Inverse of :func:`from_table` (for JSON metadata and hashing)."""
    out = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        out[f.name] = to_table(v) if dataclasses.is_dataclass(v) else (list(v) if isinstance(v, tuple) else v)
    return out
