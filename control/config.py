"""Controller configurations of the study (``data/control.toml``), loaded by the typed loader."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from davi.model.params_base import (ParameterError, flag, from_table, integer, integers, names, positive, quantity,
                                    read_toml, text, vector)

LOAD_HARMONICS = (1, 2)     # harmonics of bΩ the hub load model has (davi.model.loads.HARMONICS)

CONTROLLER_IDS = ("1", "2", "3", "4", "5", "6")

ALGORITHMS = ("observer", "fxlms")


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
    algorithm: str = text(ALGORITHMS, "control law: the hub-load observer (control/observer.py) or the seed's "
                          "FXLMS (control/fxlms.py); a controller table's own key algorithm overrides it")
    observer_time_constant_periods: float = positive("periods", "observer: 1 / gain of the hub-load update per "
                                                     "period of bΩ")
    observer_slow_time_constant_periods: float = positive("periods", "observer: the slowest update (1 / gain) the "
                                                          "gain is lowered to while the error exceeds the disturbance")
    observer_source_reg: float = quantity("-", 0.0, 1.0, doc="observer: regularisation of the hub-load update, "
                                          "relative to tr(PᴴP) / 6")
    observer_effort_reg: float = quantity("-", 0.0, 1.0, doc="observer: effort weight β relative to tr(ŜᴴŜ) / R")
    observer_transient_model: bool = flag("observer: subtract the modelled ringing of the plant's modes after each "
                                          "command change (control/transient.py) from the demodulated error")

    def check(self):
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


def load_control(path: str | Path | None = None) -> ControlParams:
    """Read ``data/control.toml`` (or ``path``); errors name the file, key and allowed range."""
    from davi.model.paths import data_dir
    path = Path(path) if path is not None else data_dir() / "control.toml"
    table = read_toml(path)
    allowed = {"zones", "fxlms", "tachometer"} | {f"controller_{i}" for i in CONTROLLER_IDS}
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ParameterError(f"{path}: unknown table [{unknown[0]}] (allowed: {', '.join(sorted(allowed))})")
    for key in allowed:
        if key not in table:
            raise ParameterError(f"{path}: table [{key}] is missing")
    overrides = pop_algorithm_overrides(table, path)
    return ControlParams(
        algorithms=overrides,
        zones=from_table(ZoneParams, table["zones"], path, "zones."),
        fxlms=from_table(FxlmsParams, table["fxlms"], path, "fxlms."),
        tachometer=from_table(TachometerParams, table["tachometer"], path, "tachometer."),
        controllers={i: from_table(ControllerConfig, table[f"controller_{i}"], path, f"controller_{i}.")
                     for i in CONTROLLER_IDS})


def controller_config(params: ControlParams, controller_id) -> ControllerConfig:
    """The configuration of controller ``controller_id`` (1-6) with a clear error otherwise."""
    key = str(controller_id)
    if key not in params.controllers:
        raise ParameterError(f"unknown controller {controller_id!r}: choose one of {', '.join(CONTROLLER_IDS)}")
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
