"""Faults, events and measurement noise of a run: what the ``[noise]`` table (data/sensors.toml, a
``--params`` file may override its keys) and the ``[[faults]]`` and ``[[events]]`` arrays of tables of
the parameter files say, checked, and what they do to the signals the controller reads and to the
forces the coils deliver (the step logic applies them, model/step_logic.py).

- Measurement noise: white, on every channel the controller reads (accelerometers: rms
  ``accelerometer_rms_m_s2``, strut-force channels: ``strut_force_rms_n``). The sample read at the
  time index i = t / h of channel c is drawn from ``numpy.random.default_rng([seed, run seed,
  crc32(c), tag, i // CHUNK])`` (row i % CHUNK of that chunk): the same number whatever path the
  engine takes (single steps, blocks) and whatever other channels the controller reads.
- ``[[faults]] kind = "sensor"``: from ``at_s`` on the channel reads 0 (``mode = "dead"``) or its
  reading gains white noise of ``rms`` (``mode = "noise"``, the channel's unit). The zones' accelerations
  are not changed, and the controller is not told.
- ``[[faults]] kind = "actuator"``: from ``at_s`` on the unit's coil delivers no force (controlled runs).
- ``[[events]] kind = "mass"``: the zone's non-structural mass changes by ``delta_kg`` at ``at_s``
  (model/mass_event.py; an engine that ``supports_plant_change``).

Arrays of tables append across the layered files (the preset's, then ``--params``); an error names an
entry by its place in that order, from 1 (``faults[1].target``: the first ``[[faults]]`` table).
"""
from __future__ import annotations

import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .layout import UNIT_NAMES, ZONES
from .params_base import ParameterError, read_toml

CHUNK = 4096                       # samples per noise draw (any value gives the same numbers per index, see above)
NOISE_KEYS = {"accelerometer_rms_m_s2": "m/s²", "strut_force_rms_n": "N", "seed": "-"}
FAULT_KINDS = ("actuator", "sensor")
EVENT_KINDS = ("mass",)
SENSOR_MODES = ("dead", "noise")
RMS_MAX = {"acc": 100.0, "strut": 1e5}      # m/s², N: a noise beyond these is no sensor's


@dataclass(frozen=True)
class Noise:
    accelerometer_rms_m_s2: float
    strut_force_rms_n: float
    seed: int


@dataclass(frozen=True)
class Fault:
    kind: str                 # "actuator" | "sensor"
    target: str               # unit (FR ..) or channel ("fitting_FR", "pilot_seat:x", "strut_FR")
    at_s: float
    mode: str = "dead"        # sensor: "dead" | "noise"
    rms: float = 0.0          # sensor noise [the channel's unit]

    def record(self) -> dict:
        out = {"kind": self.kind, "target": self.target, "at_s": self.at_s}
        return out if self.kind == "actuator" else {**out, "mode": self.mode, **({"rms": self.rms} if self.mode == "noise" else {})}


@dataclass(frozen=True)
class MassEvent:
    zone: str
    delta_kg: float
    at_s: float
    kind: str = "mass"

    def record(self) -> dict:
        return {"kind": self.kind, "zone": self.zone, "delta_kg": self.delta_kg, "at_s": self.at_s}


@dataclass(frozen=True)
class RunFaults:
    """Everything of this module one run gets: the noise, its faults and events, the run's seed."""
    noise: Noise
    faults: tuple = ()
    events: tuple = ()
    run_seed: int = 0
    where: dict = field(default_factory=dict)     # "faults[i]" / "events[i]" -> the file that gave it

    def without_noise(self) -> "RunFaults":
        return RunFaults(Noise(0.0, 0.0, self.noise.seed), self.faults, self.events, self.run_seed, self.where)


def _number(path, key: str, value, lo: float, hi: float, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not lo <= value <= hi:
        raise ParameterError(f"{path}: {key} = {value!r}: allowed a number in [{lo:g}, {hi:g}] {unit}".rstrip())
    return float(value)


def load_noise(layers=()) -> Noise:
    """The ``[noise]`` table of data/sensors.toml with each ``layers`` file's ``[noise]`` keys over it."""
    from .paths import data_dir
    table, origin = {}, {}
    for path in [data_dir() / "sensors.toml", *layers]:
        part = read_toml(path).get("noise")
        if part is None:
            continue
        if not isinstance(part, dict):
            raise ParameterError(f"{path}: [noise] must be a table (keys {', '.join(NOISE_KEYS)})")
        for k, v in part.items():
            if k not in NOISE_KEYS:
                raise ParameterError(f"{path}: unknown key noise.{k} (allowed keys in [noise]: {', '.join(NOISE_KEYS)})")
            table[k], origin[k] = v, path
    missing = [k for k in NOISE_KEYS if k not in table]
    if missing:
        raise ParameterError(f"{data_dir() / 'sensors.toml'}: noise.{missing[0]} is missing")
    seed = table["seed"]
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2 ** 63:
        raise ParameterError(f"{origin['seed']}: noise.seed = {seed!r}: allowed an integer in [0, 2^63)")
    return Noise(_number(origin["accelerometer_rms_m_s2"], "noise.accelerometer_rms_m_s2",
                         table["accelerometer_rms_m_s2"], 0.0, RMS_MAX["acc"], "m/s²"),
                 _number(origin["strut_force_rms_n"], "noise.strut_force_rms_n", table["strut_force_rms_n"],
                         0.0, RMS_MAX["strut"], "N"), seed)


def _entries(layers, name: str) -> list:
    """(file, index, table) of every ``[[name]]`` entry of the layers, appended in order."""
    out = []
    for path in layers:
        part = read_toml(path).get(name)
        if part is None:
            continue
        if not isinstance(part, list) or not all(isinstance(e, dict) for e in part):
            raise ParameterError(f"{path}: {name} must be an array of tables ([[{name}]])")
        out += [(path, e) for e in part]
    return [(path, i, e) for i, (path, e) in enumerate(out, start=1)]


def _keys(path, where: str, entry: dict, required: tuple, optional: tuple = ()) -> None:
    for k in entry:
        if k not in required + optional:
            raise ParameterError(f"{path}: unknown key {where}.{k} (allowed: {', '.join(required + optional)})")
    for k in required:
        if k not in entry:
            raise ParameterError(f"{path}: {where}.{k} is missing (keys: {', '.join(required + optional)})")


def _choice(path, key: str, value, allowed) -> str:
    if value not in allowed:
        raise ParameterError(f"{path}: {key} = {value!r}: one of {', '.join(map(str, allowed))}")
    return value


def load_faults(layers, duration: float, sensor_names, fuselage, run_seed: int = 0) -> RunFaults:
    """The noise, faults and events of the parameter files ``layers`` (the preset's, then ``--params``),
    checked for a run of ``duration`` [s] on a plant with the accelerometers ``sensor_names`` and the
    ``fuselage`` parameters (a zone's non-structural mass may not become < 0). Errors name the file,
    the key (``faults[1].target``) and the allowed values."""
    from .channels import parse_channel
    layers = [Path(p) for p in layers]
    faults, events, where = [], [], {}
    for path, i, e in _entries(layers, "faults"):
        key = f"faults[{i}]"
        kind = _choice(path, f"{key}.kind", e.get("kind"), FAULT_KINDS)
        if kind == "actuator":
            _keys(path, key, e, ("kind", "target", "at_s"))
            target = _choice(path, f"{key}.target", e["target"], UNIT_NAMES)
            fault = Fault(kind, target, _number(path, f"{key}.at_s", e["at_s"], 0.0, duration, "s"))
        else:
            _keys(path, key, e, ("kind", "target", "at_s"), ("mode", "rms"))
            target = e["target"]
            try:
                channel = parse_channel(target, sensor_names) if isinstance(target, str) else None
            except ParameterError:
                channel = None
            if channel is None:
                raise ParameterError(f"{path}: {key}.target = {target!r}: a channel as the controllers name them: one of "
                                     f"{', '.join(sensor_names)} with optional :x/:y/:z, or strut_FR/FL/RR/RL")
            mode = _choice(path, f"{key}.mode", e.get("mode", "dead"), SENSOR_MODES)
            if mode == "noise" and "rms" not in e:
                raise ParameterError(f"{path}: {key}.rms is missing: mode = \"noise\" needs the noise's rms in the "
                                     "channel's unit")
            if mode == "dead" and "rms" in e:
                raise ParameterError(f"{path}: {key}.rms is given with mode = \"dead\" (allowed only with mode = \"noise\")")
            unit = "N" if channel[0] == "strut" else "m/s²"
            rms = _number(path, f"{key}.rms", e["rms"], 0.0, RMS_MAX[channel[0]], unit) if mode == "noise" else 0.0
            fault = Fault(kind, target, _number(path, f"{key}.at_s", e["at_s"], 0.0, duration, "s"), mode, rms)
        faults.append(fault)
        where[key] = str(path)
    change = {}
    for path, i, e in _entries(layers, "events"):
        key = f"events[{i}]"
        _choice(path, f"{key}.kind", e.get("kind"), EVENT_KINDS)
        _keys(path, key, e, ("kind", "zone", "delta_kg", "at_s"))
        zone = _choice(path, f"{key}.zone", e["zone"], ZONES)
        nsm = fuselage.zone(zone).mass_nonstructural
        change[zone] = change.get(zone, 0.0)
        dm = _number(path, f"{key}.delta_kg", e["delta_kg"], -(nsm + change[zone]), 1e5, "kg "
                     f"(the zone's non-structural mass, {nsm + change[zone]:g} kg before it, stays >= 0)")
        change[zone] += dm
        events.append(MassEvent(zone, dm, _number(path, f"{key}.at_s", e["at_s"], 0.0, duration, "s")))
        where[key] = str(path)
    return RunFaults(load_noise(layers), tuple(faults), tuple(events), run_seed, where)


def check_events_engine(run: RunFaults, engine: str) -> None:
    """A mass event needs an engine that ``supports_plant_change`` (model/engines.py): a ParameterError
    naming the event's key otherwise."""
    from .engines import ENGINES, engine_info
    if run.events and not engine_info(engine).supports_plant_change:
        able = ", ".join(e.name for e in ENGINES.values() if e.supports_plant_change)
        raise ParameterError(f"{run.where['events[1]']}: events[1].kind = \"mass\": the {engine} engine does not change "
                             f"its plant mid-run; use --engine {able}")


def channel_tag(channel: str) -> int:
    """The stable number of a channel in the noise's seed (its name's CRC-32)."""
    return zlib.crc32(channel.encode())


class WhiteNoise:
    """Unit white noise per time index of the channels (module docstring): :meth:`rows`."""

    def __init__(self, seed: tuple, channels, tag: int):
        self.seed, self.tags, self.tag = tuple(seed), [channel_tag(c) for c in channels], tag
        self._chunks: dict = {}

    def _chunk(self, c: int) -> np.ndarray:
        chunk = self._chunks.get(c)
        if chunk is None:
            if len(self._chunks) >= 4:
                self._chunks.pop(next(iter(self._chunks)))
            chunk = np.stack([np.random.default_rng([*self.seed, t, self.tag, c]).standard_normal(CHUNK)
                              for t in self.tags], axis=1) if self.tags else np.zeros((CHUNK, 0))
            self._chunks[c] = chunk
        return chunk

    def rows(self, first: int, count: int) -> np.ndarray:
        """(count, E) the noise of the time indices first .. first + count - 1."""
        out, i = np.empty((count, len(self.tags))), 0
        while i < count:
            c, r = divmod(first + i, CHUNK)
            n = min(count - i, CHUNK - r)
            out[i:i + n] = self._chunk(c)[r:r + n]
            i += n
        return out


class Measurement:
    """What the controller reads of its ``channels``: the true values, with the noise and the sensor
    faults of ``run`` from their time index on (:meth:`read`); ``h`` [s]: the step of the time indices."""

    def __init__(self, run: RunFaults, channels, h: float, sensor_names):
        from .channels import parse_channel
        self.channels = list(channels)
        parsed = [parse_channel(c, sensor_names) for c in self.channels]
        kinds = [p[0] for p in parsed]
        self.rms = np.array([run.noise.strut_force_rms_n if k == "strut" else run.noise.accelerometer_rms_m_s2
                             for k in kinds])
        seed = (run.noise.seed, run.run_seed)
        self.noise = WhiteNoise(seed, self.channels, 0) if self.rms.any() else None
        self.dead: list[tuple[int, int]] = []             # (channel index, first time index)
        self.extra: list[tuple[int, int, float, WhiteNoise]] = []
        self.acting: list = []                            # the faults that act on a read channel
        for n, f in enumerate(run.faults):
            if f.kind != "sensor" or parse_channel(f.target, sensor_names) not in parsed:   # "fitting_FR" is "fitting_FR:z"
                continue
            c, first = parsed.index(parse_channel(f.target, sensor_names)), int(np.ceil(f.at_s / h - 1e-9))
            self.acting.append(f)
            if f.mode == "dead":
                self.dead.append((c, first))
            elif f.rms > 0.0:
                self.extra.append((c, first, f.rms, WhiteNoise(seed, [f.target], 1 + n)))

    @property
    def active(self) -> bool:
        return self.noise is not None or bool(self.dead) or bool(self.extra)

    def table(self, first: int, count: int) -> tuple[np.ndarray, np.ndarray]:
        """What :meth:`read` does to the ``count`` samples of the time indices first .. first + count - 1:
        (the noise added to each (count, E), the row from which each channel reads 0 (E,), ``count``
        for a channel that does not) -- for a loop that adds them itself (a compiled one)."""
        E = len(self.channels)
        noise = self.rms * self.noise.rows(first, count) if self.noise is not None else np.zeros((count, E))
        for c, start, rms, extra in self.extra:
            j = max(start - first, 0)
            if j < count:
                noise[j:, c] += rms * extra.rows(first + j, count - j)[:, 0]
        dead = np.full(E, count, dtype=np.int64)
        for c, start in self.dead:
            dead[c] = min(dead[c], max(start - first, 0))
        return noise, dead

    def read(self, first: int, signals: np.ndarray) -> np.ndarray:
        """The readings (P, E) of the true ``signals`` (P, E) at the time indices first .. first + P - 1
        ((E,) for one sample)."""
        one = signals.ndim == 1
        s = np.array(signals, dtype=float, ndmin=2)
        noise, dead = self.table(first, len(s))
        s += noise
        for c, row in enumerate(dead):
            s[row:, c] = 0.0
        return s[0] if one else s


class CoilFaults:
    """The units whose coil delivers no force, each from a time index on (:meth:`mask`)."""

    def __init__(self, run: RunFaults, unit_names, h: float):
        self.first, self.n_units = {}, len(unit_names)
        self.acting = [f for f in run.faults if f.kind == "actuator"]
        for f in self.acting:
            i = list(unit_names).index(f.target)
            self.first[i] = min(self.first.get(i, 1 << 62), int(np.ceil(f.at_s / h - 1e-9)))

    def table(self, first: int, count: int) -> np.ndarray:
        """(R,) per coil the row of the time indices first .. first + count - 1 from which it delivers no
        force (``count``: it delivers all), as :meth:`apply` takes them."""
        rows = np.full(self.n_units, count, dtype=np.int64)
        for i, start in self.first.items():
            rows[i] = min(count, max(start - first, 0))
        return rows

    def apply(self, first: int, forces: np.ndarray) -> np.ndarray:
        """The delivered ``forces`` (P, R) of the steps ending at the time indices first .. (or (R,))
        with the faulted coils' at 0 from their index on."""
        if not self.first:
            return forces
        f = np.array(forces, dtype=float, ndmin=2)
        for i, start in self.first.items():
            f[max(start - first, 0):, i] = 0.0
        return f[0] if forces.ndim == 1 else f


def acting(run: RunFaults, measurement: Measurement | None, coils: CoilFaults | None, duration: float,
           changes: list) -> dict:
    """``meta["faults"]``, ``meta["events"]`` and ``meta["noise"]`` of a run of ``duration`` [s]: the faults
    that acted (on a channel the controller reads, a coil of a controlled run, before the end) and the
    events (with the engine's record of each plant change, ``changes``: the rigid-body drift)."""
    faults = [f.record() for f in (measurement.acting if measurement is not None else [])
              + (coils.acting if coils is not None else []) if f.at_s < duration]
    events = [{**e.record(), **{k: v for k, v in c.items() if k != "at_s"}}
              for e, c in zip(sorted(run.events, key=lambda e: e.at_s), changes)]
    noise = {"accelerometer_rms_m_s2": run.noise.accelerometer_rms_m_s2, "strut_force_rms_n": run.noise.strut_force_rms_n,
             "seed": [run.noise.seed, run.run_seed], "acting": measurement is not None and measurement.noise is not None}
    return {"faults": faults, "events": events, "noise": noise}
