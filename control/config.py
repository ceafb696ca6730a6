"""Controller configurations of the study (``data/control.toml``), loaded by the typed loader."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from davi.model.params_base import (ParameterError, flag, from_table, integer, integers, names, positive, quantity,
                                    read_toml, text, vector)

LOAD_HARMONICS = (1, 2)     # harmonics of bΩ the hub load model has (davi.model.loads.HARMONICS)

CONTROLLER_IDS = ("1", "2", "3", "4", "5", "6")     # the seed's study: tables [controller_1] .. [controller_6]
NAME_CHARS = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-")

ALGORITHMS = ("estimator", "observer", "fxlms")


@dataclass(frozen=True)
class ZoneParams:
    cockpit: tuple = names("cockpit points (seats and feet)", 1)
    cabin: tuple = names("cabin points (deck and frame 6)", 1)


@dataclass(frozen=True)
class FxlmsParams:
    normalized: bool = flag("normalised step (divide by the filtered-reference power)")
    time_constant_periods: float = positive("periods", "convergence time constant of a SISO loop with exact estimate")
    leak: float = quantity("-", 0.0, 1.0, lo_open=True, doc="alpha of eq. (31)")
    force_limit: float = positive("N", "actuator amplitude limit")
    switch_on_time: float = quantity("s", 0.0, None, doc="controller off before this time")
    band_hz: tuple = vector("Hz", 2, 0.1, 500.0, doc="band of the tabulated secondary path")
    band_points: int = integer(2, 100000, "points of the secondary-path table")
    harmonics: tuple = integers(1, 2, "harmonics of bΩ controlled, one set of weights each (1: bΩ, 2: 2bΩ)")
    reference: str = text(("tachometer", "exact"), "the controller's rotor phase: estimated from tachometer pulses, "
                          "or the exact one (studies of the control law alone)")
    sample_rate_hz: float = quantity("Hz", 10.0, 1e6, doc="controller sample rate (a whole multiple of the "
                                     "integration step's period), zero-order hold on the outputs")
    computation_delay_samples: int = integer(0, 100, "controller periods between reading an error and its output")
    path_error_gain_db: float = quantity("dB", -40.0, 40.0, doc="gain error g of the controller's Ŝ = 10^(g/20) e^(jφ) S")
    path_error_phase_deg: float = quantity("deg", -180.0, 180.0, doc="phase error φ of Ŝ (phasor convention of the loads)")
    algorithm: str = text(ALGORITHMS, "control law: the hub-load estimator on the model's time responses "
                          "(control/load_estimator.py), the quasi-static hub-load observer (control/observer.py) or the seed's "
                          "FXLMS (control/fxlms.py); a controller table's own key algorithm overrides it")
    observer_time_constant_periods: float = positive("periods", "observer: 1 / gain of the hub-load update per "
                                                     "period of bΩ")
    observer_slow_time_constant_periods: float = positive("periods", "observer: the slowest update (1 / gain) the "
                                                          "gain is lowered to while the error exceeds the disturbance")
    observer_start_gain: float = quantity("-", 0.0, 1.0, doc="observer: gain floor of the hub-load update of a "
                                          "controller started with the run (from rest); 0 or <= 1 / time constant: none")
    observer_start_periods: float = positive("periods", "observer: e-folding of that floor's relaxation to "
                                             "1 / observer_time_constant_periods", hi=1e4)
    observer_source_reg: float = quantity("-", 0.0, 1.0, doc="observer: regularisation of the hub-load update, "
                                          "relative to tr(PᴴP) / 6")
    observer_effort_reg: float = quantity("-", 0.0, 1.0, doc="observer: effort weight β relative to tr(ŜᴴŜ) / R")
    observer_transient_model: bool = flag("observer: subtract the modelled ringing of the plant's modes after each "
                                          "command change (control/transient.py) from the demodulated error")

    estimator_memory_periods: float = positive("periods", "estimator: memory of the least-squares hub-load "
                                               "estimate (exponential weight, periods of bΩ)", hi=1e4)
    estimator_band_hz: float = quantity("Hz", 0.0, 50.0, doc="estimator: bandwidth of its band-pass at h x bΩ "
                                        "on the error and the model's channels (0: none)")
    estimator_gain: float = quantity("-", 0.0, 1.0, lo_open=True, doc="estimator: relaxation of the estimate "
                                     "towards the least-squares fit per period of bΩ (1: the fit itself)")
    estimator_start_gain: float = quantity("-", 0.0, 1.0, lo_open=True, doc="estimator: relaxation at the start of "
                                           "a controller started with the run (plant at rest), relaxing to estimator_gain")
    estimator_start_periods: float = positive("periods", "estimator: e-folding of that start gain's relaxation", hi=1e4)
    estimator_update_samples: int = integer(1, 10000, "estimator: controller samples between updates of the "
                                            "estimate and the command")
    estimator_source_reg: float = quantity("-", 0.0, 1.0, doc="estimator: regularisation of the estimate towards "
                                           "the previous one, relative to the mean information per parameter")
    estimator_effort_reg: float = quantity("-", 0.0, 1.0, doc="estimator: effort weight β relative to tr(ŜᴴŜ) / R")

    def check(self):
        if self.estimator_start_gain < self.estimator_gain:
            return (f"estimator_start_gain = {self.estimator_start_gain:g} must be >= estimator_gain = "
                    f"{self.estimator_gain:g} (allowed range: [estimator_gain, 1])")
        if self.band_hz[1] <= self.band_hz[0]:
            return f"band_hz = {list(self.band_hz)} must be increasing"
        h = list(self.harmonics)
        if h != sorted(set(h)):
            return f"harmonics = {h} must be increasing without repeats, e.g. [1] or [1, 2]"
        nyquist = 0.5 * self.sample_rate_hz
        if max(h) * self.band_hz[1] >= nyquist:
            return (f"harmonic {max(h)} of band_hz {list(self.band_hz)} reaches {max(h) * self.band_hz[1]:g} Hz, "
                    f"at or above the controller's Nyquist frequency sample_rate_hz / 2 = {nyquist:g} Hz")
        return None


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
    fxlms: FxlmsParams
    tachometer: TachometerParams
    controllers: dict     # id -> ControllerConfig
    algorithms: dict = None   # id -> the controller table's own ``algorithm`` (absent: [fxlms] algorithm)
    sensors: dict = dataclasses.field(default_factory=dict)   # id -> {placed sensor: (x, y, z) [m]}


def load_control(path: str | Path | None = None) -> ControlParams:
    """Read ``data/control.toml`` (or ``path``); errors name the file, key and allowed range.

    Controllers: ``[controller_1]`` .. ``[controller_6]`` (the seed's study, ids "1"-"6") and any
    number of named ones, ``[controllers.NAME]`` (letters, digits, ``_``, ``-``), with the same keys
    and an optional ``[controllers.NAME.sensors]`` table of placed accelerometers, name = [x, y, z]
    [m] (snapped to the nearest fuselage surface node of the reduced body, no re-mesh; see
    control/placement_sensors.py). ``davi-simulate placement`` writes such a file.
    """
    from davi.model.paths import data_dir
    path = Path(path) if path is not None else data_dir() / "control.toml"
    table = read_toml(path)
    required = {"zones", "fxlms", "tachometer"} | {f"controller_{i}" for i in CONTROLLER_IDS}
    unknown = sorted(set(table) - required - {"controllers"})
    if unknown:
        raise ParameterError(f"{path}: unknown table [{unknown[0]}] (allowed: {', '.join(sorted(required))}, "
                             "controllers.NAME)")
    for key in required:
        if key not in table:
            raise ParameterError(f"{path}: table [{key}] is missing")
    overrides = pop_algorithm_overrides(table, path)
    controllers = {i: from_table(ControllerConfig, table[f"controller_{i}"], path, f"controller_{i}.")
                   for i in CONTROLLER_IDS}
    named = table.get("controllers", {})
    if not isinstance(named, dict):
        raise ParameterError(f"{path}: controllers must be a table of [controllers.NAME] tables")
    sensors = {}
    for name, entry in named.items():
        if isinstance(entry, dict):
            entry = dict(entry)
            overrides |= {name: v for v in pop_algorithm_overrides({f"controllers.{name}": entry}, path).values()}
        controllers[_checked_name(path, name)], sensors[name] = _named_controller(path, name, entry)
    return ControlParams(
        algorithms=overrides,
        zones=from_table(ZoneParams, table["zones"], path, "zones."),
        fxlms=from_table(FxlmsParams, table["fxlms"], path, "fxlms."),
        tachometer=from_table(TachometerParams, table["tachometer"], path, "tachometer."),
        controllers=controllers, sensors={k: v for k, v in sensors.items() if v})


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


def pop_algorithm_overrides(table: dict, path) -> dict:
    """Remove and check the optional key ``algorithm`` of every controller table: {table name: value}."""
    out = {}
    for name, sub in table.items():
        if name.startswith("controller") and isinstance(sub, dict) and "algorithm" in sub:
            value = sub.pop("algorithm")
            if value not in ALGORITHMS:
                raise ParameterError(f"{path}: {name}.algorithm = {value!r} is not one of {', '.join(ALGORITHMS)}")
            out[name] = value
    return out


def controller_algorithm(params: ControlParams, controller_id) -> str:
    """The control law of controller ``controller_id``: its table's ``algorithm``, else ``[fxlms] algorithm``."""
    own = (params.algorithms or {})
    key = str(controller_id)
    for name in (f"controller_{key}", key):
        if name in own:
            return own[name]
    return params.fxlms.algorithm


def controller_sensors(params: ControlParams, controller_id) -> dict:
    """The placed accelerometers of a controller (name -> (x, y, z) [m]); empty for the seed's ones."""
    return dict(params.sensors.get(str(controller_id), {}))
