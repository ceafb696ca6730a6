"""Controller configurations of the study (``data/control.toml``), loaded by the typed loader."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from davi.model.params_base import (ParameterError, flag, from_table, integer, names, positive, quantity,
                                    read_toml, text, vector)

CONTROLLER_IDS = ("1", "2", "3", "4", "5", "6")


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

    def check(self):
        if self.band_hz[1] <= self.band_hz[0]:
            return f"band_hz = {list(self.band_hz)} must be increasing"
        return None


@dataclass(frozen=True)
class ControllerConfig:
    label: str = text(doc="short name")
    channels: tuple = names("error channels (see data/control.toml)", 1)
    mu_scale: float = positive("-", "multiplies the step size of the [fxlms] table")


@dataclass(frozen=True)
class ControlParams:
    zones: ZoneParams
    fxlms: FxlmsParams
    controllers: dict     # id -> ControllerConfig


def load_control(path: str | Path | None = None) -> ControlParams:
    """Read ``data/control.toml`` (or ``path``); errors name the file, key and allowed range."""
    from davi.model.paths import data_dir
    path = Path(path) if path is not None else data_dir() / "control.toml"
    table = read_toml(path)
    allowed = {"zones", "fxlms"} | {f"controller_{i}" for i in CONTROLLER_IDS}
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ParameterError(f"{path}: unknown table [{unknown[0]}] (allowed: {', '.join(sorted(allowed))})")
    for key in allowed:
        if key not in table:
            raise ParameterError(f"{path}: table [{key}] is missing")
    return ControlParams(
        zones=from_table(ZoneParams, table["zones"], path, "zones."),
        fxlms=from_table(FxlmsParams, table["fxlms"], path, "fxlms."),
        controllers={i: from_table(ControllerConfig, table[f"controller_{i}"], path, f"controller_{i}.")
                     for i in CONTROLLER_IDS})


def controller_config(params: ControlParams, controller_id) -> ControllerConfig:
    """The configuration of controller ``controller_id`` (1-6) with a clear error otherwise."""
    key = str(controller_id)
    if key not in params.controllers:
        raise ParameterError(f"unknown controller {controller_id!r}: choose one of {', '.join(CONTROLLER_IDS)}")
    return params.controllers[key]
