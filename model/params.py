"""Parameter sets of the plant, one frozen dataclass per subsystem, gathered in :class:`Scenario`.

Values come from ``data/*.toml`` (see the comments there for sources); a preset
(``data/presets/<name>.toml``) overrides some of them. Frame: x aft (nose at 0), y right, z up.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

from .fuselage import FuselageParams
from .params_base import (ParameterError, apply_layers, flag, from_table, integer, merge, pairs, positive, preset_files,
                          quantity, read_toml, text, to_table, vector)

PLANT_FILES = ("fuselage.toml", "suspension.toml", "flight.toml", "loads.toml", "actuator.toml", "solver.toml")
CONTROL_FILE = "control.toml"   # the controllers' tables: an override file's are read by the controllers' loader
LOAD_FACTOR_RANGE = (0.0, 4.0)
RUN_TABLES = ("faults", "events", "noise")   # a run's faults, events and noise: model/faults.py reads them
PRESETS = ("default", "coarse")


@dataclass(frozen=True)
class GearboxParams:
    """Main gearbox and rotor hub (one rigid body each, joined by a stiff 6x6 spring)."""
    axis_x: float = quantity("m", 0.0, 20.0, doc="station of the rotor axis")
    mgb_mass: float = positive("kg", "main gearbox mass (plausible: up to 10 t)", hi=1e4)
    mgb_inertia: tuple = vector("kg m^2", 3, 1e-3, 1e5, doc="principal inertias about the MGB centre of mass (x, y, z)")
    mgb_cg_height: float = positive("m", "height of the MGB centre of mass above the fitting pads")
    mgb_size: tuple = vector("m", 3, 0.05, 5.0, doc="drawing box of the MGB (x, y, z)")
    hub_mass: float = positive("kg", "rotor hub plus blades (lumped) mass (plausible: up to 10 t)", hi=1e4)
    hub_inertia: tuple = vector("kg m^2", 3, 1e-3, 1e5, doc="principal inertias of hub plus blades")
    hub_height: float = positive("m", "height of the hub centre (load point) above the fitting pads")
    hub_body: bool = flag("the hub and mast are their own rigid body on the MGB, joined by the mast spring (false: lumped)")
    mast_stiffness: tuple = vector("N/m | N m/rad", 2, 1e5, 1e12, doc="mast spring at the mast foot (top of the MGB box): translational, rotational")


@dataclass(frozen=True)
class SaribParams:
    """One SARIB/DAVI unit (the four are identical, mirrored around the rotor axis).

    The flapper arm hinges on the fitting pad (point P) about the tangential axis; the strut
    joins the arm at distance ``strut_arm`` = a from P to the MGB above it; the bob mass sits
    at R a from P; the leaf spring joins arm and MGB at P and resists the arm rotation with
    ``k_theta`` chosen so that the isolated unit's anti-resonance is ``antiresonance_hz``.
    """
    antiresonance_hz: float = quantity("Hz", 1.0, 100.0, doc="tuning target of the isolated unit")
    strut_arm: float = positive("m", "a: pivot to strut attachment along the arm", hi=2.0)
    lever_ratio: float = quantity("-", 1.0, 20.0, lo_open=True, doc="R: pivot-to-bob over pivot-to-strut distance (> 1)")
    bob_mass: float = positive("kg", "bob (flapper) mass incl. voice-coil magnet (plausible: up to 200 kg)", hi=200.0)
    arm_mass: float = positive("kg", "flapper arm mass (uniform bar from P to the bob; plausible: up to 200 kg)", hi=200.0)
    strut_length: float = positive("m", "vertical strut length from arm to MGB attachment", hi=3.0)
    strut_stiffness: float = quantity("N/m", 1e5, 1e10, doc="k_b: strut axial stiffness (plausible: [1e5, 1e10] N/m)")
    strut_shear_ratio: float = quantity("-", 0.0, 1.0, doc="single-spring strut (strut_bodies = false): lateral stiffness / axial")
    fitting_stiffness: tuple = vector("N/m | N m/rad", 2, 1e3, 1e11, doc="k_f: fitting translational, rotational (not about the hinge)")
    hinge_stiffness: float = quantity("N m/rad", 0.0, 1e9, doc="fitting rotational stiffness about the hinge axis (ideal hinge: 0)")
    leaf_translation_stiffness: tuple = vector("N/m", 2, 0.0, 1e10, doc="leaf spring: horizontal, vertical")
    leaf_rotation_stiffness: float = quantity("N m/rad", 0.0, 1e9, doc="leaf spring rotational stiffness about the non-hinge axes")
    joint_damping_ratio: float = quantity("-", 0.0, 1.0, hi_open=True, doc="stiffness-proportional damping of every joint, as a ratio at antiresonance_hz")
    tuning_load_factor: float = quantity("-", *LOAD_FACTOR_RANGE, doc="load factor n at which the isolated unit, preloaded, sits at antiresonance_hz (0: unloaded closed form)")
    strut_bodies: bool = flag("each strut is a rigid body with a rod-end joint at both ends (false: one axial spring)")
    strut_mass: float = positive("kg", "strut rigid-body mass (plausible: up to 50 kg)", hi=50.0)
    rod_end_torsion_stiffness: float = positive("N m/rad", "rod-end (elastomeric bearing) stiffness about each rotation axis", hi=1e6)
    stop_clearance_m: float = positive("m", "arm stop clearance at the bob, +/- along the coil axis from the 1 g installed position", hi=0.2)
    stop_stiffness: float = positive("N/m", "elastomer stop stiffness at the bob (plausible: up to 1e9 N/m)", hi=1e9)
    stop_damping: float = quantity("N s/m", 0.0, 1e6, doc="elastomer stop damping at the bob")


@dataclass(frozen=True)
class EngineParams:
    """The two engines: each mounted on its fuselage pad, coupled to the MGB by the drive shaft."""
    mass: float = positive("kg", "engine mass (RTM322 class; plausible: up to 2 t)", hi=2000.0)
    inertia: tuple = vector("kg m^2", 3, 1e-3, 1e4, doc="principal inertias")
    cg_height: float = positive("m", "centre of mass height above the mount pad")
    size: tuple = vector("m", 3, 0.05, 5.0, doc="drawing box (x, y, z)")
    mount_stiffness: tuple = vector("N/m | N m/rad", 2, 1e3, 1e10, doc="engine mount translational, rotational")
    shaft_stiffness: tuple = vector("N/m | N m/rad", 2, 0.0, 1e10, doc="drive-shaft coupling to the MGB: translational, rotational")
    damping_ratio: float = quantity("-", 0.0, 1.0, hi_open=True, doc="stiffness-proportional damping ratio at damping_reference_hz")
    damping_reference_hz: float = quantity("Hz", 0.1, 200.0, doc="frequency at which mounts and coupling have damping_ratio")


@dataclass(frozen=True)
class FlightParams:
    """Flight condition: load factor n (1 = level flight or hover, 2.5 = pull-up).

    Gravity n g acts on every mass and the trimmed rotor thrust n g m_total at the hub, a follower
    load along the line from the hub through the aircraft's centre of mass (model/equilibrium.py).
    """
    load_factor: float = quantity("-", *LOAD_FACTOR_RANGE, doc="n: thrust / weight; 0 is the unloaded aircraft")


@dataclass(frozen=True)
class RotorLoadParams:
    """Hub loads of the seed's eq. (12): harmonics i·bΩ of six components (Fx Fy Fz Mx My Mz)."""
    case: str = text(("sweep", "tone", "profile"), "sweep: bΩ from sweep_start_hz to sweep_end_hz over duration; "
                     "tone: fixed; profile: speed_profile")
    tone_hz: float = quantity("Hz", 1.0, 40.0, doc="bΩ of the tone case, [1, 40] Hz (the band where the reduced fuselage is checked against the full FE)")
    sweep_start_hz: float = quantity("Hz", 1.0, 40.0, doc="bΩ at t = 0 of the sweep")
    sweep_end_hz: float = quantity("Hz", 1.0, 40.0, doc="bΩ at t = duration of the sweep")
    speed_profile: tuple = pairs(("s", "Hz"), (0.0, 1.0), (600.0, 40.0),
                                 "[time, bΩ] points of the profile case, bΩ piecewise linear, held past the last")
    duration: float = positive("s", "the load case's duration (a sweep's rate follows from it; a profile's "
                               "defaults to its last time)", hi=600.0)
    ramp_time: float = quantity("s", 0.0, 60.0, doc="(1 - cos) fade-in of the load, avoids a free-flight drift")
    amplitudes: tuple = vector("N | N m", 6, -1e6, 1e6, doc="harmonic 1 (bΩ): Fx Fy Fz Mx My Mz amplitudes")
    phases_deg: tuple = vector("deg", 6, -360.0, 360.0, doc="harmonic 1 phases φ of eq. (12)")
    amplitudes_2: tuple = vector("N | N m", 6, -1e6, 1e6, doc="harmonic 2 (2bΩ) amplitudes")
    phases_2_deg: tuple = vector("deg", 6, -360.0, 360.0, doc="harmonic 2 phases")

    def check(self):
        times = [t for t, _ in self.speed_profile]
        bad = [i for i in range(1, len(times)) if times[i] <= times[i - 1]]
        if bad:
            i = bad[0]
            return (f"speed_profile times must increase: point {i} at t = {times[i]:g} s follows t = "
                    f"{times[i - 1]:g} s (allowed: t[{i}] > {times[i - 1]:g} s)")
        if self.ramp_time >= self.duration:
            return f"ramp_time = {self.ramp_time} must be shorter than duration = {self.duration}"
        return None


@dataclass(frozen=True)
class ActuatorParams:
    """Voice-coil actuator between bob mass and MGB, seed eq. (11) and Table 3."""
    force_constant: float = positive("N/A", "K_f")
    back_emf_constant: float = positive("V s/m", "K_s (equals K_f in SI for an ideal coil)")
    resistance: float = positive("ohm", "R")
    inductance: float = quantity("H", 0.0, 1.0, doc="L_a")
    supply_voltage_v: float = positive("V", "amplifier supply: |R I + L dI/dt + K_s v| cannot exceed it", hi=1e4)
    current_limit_a: float = positive("A", "amplifier current limit |I|", hi=1e3)
    current_loop_bandwidth_hz: float = positive("Hz", "current loop: first-order lag from commanded to delivered current", hi=1e5)
    amplifier_limits: bool = flag("apply supply_voltage_v and current_limit_a (false: an unlimited current source behind the loop's lag)")
    stroke_m: float = positive("m", "coil stroke, +/- along the coil axis from the 1 g installed position", hi=0.5)


@dataclass(frozen=True)
class SolverParams:
    """Exudyn generalized-alpha time integration."""
    step_size: float = quantity("s", 1e-5, 0.01, doc="time step h")
    spectral_radius: float = quantity("-", 0.0, 1.0, doc="generalized-alpha spectral radius at infinity")
    newton_tolerance: float = quantity("-", 1e-12, 1e-2, doc="relative Newton tolerance")
    newton_absolute_tolerance: float = quantity("N", 1e-14, 1.0, doc="residual below which a step has converged")
    modified_newton: bool = flag("re-use the Jacobian between steps (linear-ish system: fast)")
    fast_module: bool = flag("load Exudyn's AVX2 build (EXUDYN_MODULE=fast equivalent)")
    store_every: int = integer(1, 1000, "keep every n-th step in the result")
    progress: bool = flag("show a progress bar on the console")
    prewarp_hz: float = quantity("Hz", 0.0, 1000.0, doc="frequency at which the trapezoidal rule (spectral_radius "
                                 "= 1) is made exact by a time warp (0: none)")

    def check(self):
        if self.prewarp_hz > 0.0 and self.spectral_radius != 1.0:
            return (f"prewarp_hz = {self.prewarp_hz:g} needs the trapezoidal rule: spectral_radius = 1 "
                    f"(got {self.spectral_radius:g}; or prewarp_hz = 0)")
        if self.prewarp_hz * self.step_size >= 0.5:
            return (f"prewarp_hz = {self.prewarp_hz:g} must stay below the step's Nyquist frequency: allowed "
                    f"[0, {0.5 / self.step_size:g}) Hz at step_size = {self.step_size:g} s")
        return None

    def time_warp(self) -> float:
        """h'/h: Exudyn integrates with the step h' = 2 tan(w0 h/2) / w0 (w0 = 2 pi prewarp_hz) while each
        step stands for the physical time h. The trapezoidal rule's sampled steady state at w is the
        continuous one at (2/h') tan(w h/2), so this warp makes it exact at w0 (1.0 without pre-warp)."""
        x = math.pi * self.prewarp_hz * self.step_size
        return math.tan(x) / x if x > 0.0 else 1.0


@dataclass(frozen=True)
class Scenario:
    fuselage: FuselageParams
    gearbox: GearboxParams
    sarib: SaribParams
    engines: EngineParams
    flight: FlightParams
    rotor_load: RotorLoadParams
    actuator: ActuatorParams
    solver: SolverParams
    preset: str = "default"

    def key(self, *parts: str) -> str:
        """Hash of the plant parameters (not the load or solver) for caches."""
        plant = {k: to_table(getattr(self, k)) for k in ("fuselage", "gearbox", "sarib", "engines", "flight")}
        text_ = json.dumps([plant, parts], sort_keys=True)
        return hashlib.sha256(text_.encode()).hexdigest()[:16]


def _plant_table(data: Path) -> tuple[dict, dict]:
    table, origin = {}, {}
    for name in PLANT_FILES:
        part = read_toml(data / name)
        for k in part:
            if k in table:
                raise ParameterError(f"{data / name}: table [{k}] is also defined in {origin[k]}")
            origin[k] = data / name
        table.update(part)
    return table, origin


def load_scenario(preset: str = "default", overrides: Path | str | None = None,
                  data: Path | str | None = None, load_factor: float | None = None) -> Scenario:
    """Load the default parameter set, apply ``preset``, an ``overrides`` TOML file, then ``load_factor``
    (the ``--load-factor`` option, checked against the range of ``[flight] load_factor``).

    Raises :class:`ParameterError` naming the file, the key and the allowed range.
    """
    from .paths import data_dir
    data = Path(data) if data is not None else data_dir()
    if preset not in PRESETS:
        raise ParameterError(f"preset {preset!r} is not one of {list(PRESETS)}")
    table, origin = _plant_table(data)
    layers = preset_files(preset, data) + ([Path(overrides)] if overrides else [])
    table, origin = apply_layers(table, origin, layers, skip=control_tables(data) + RUN_TABLES)
    _profile_duration_default(table, layers)
    if load_factor is not None:
        table = merge(table, {"flight": {"load_factor": load_factor}})
        origin["flight"] = "--load-factor"
    fields = {f.name: f for f in dataclasses.fields(Scenario) if f.name != "preset"}
    missing = [k for k in fields if k not in table]
    if missing:
        raise ParameterError(f"{data}: table [{missing[0]}] is missing (files: {', '.join(PLANT_FILES)})")
    values = {k: from_table(_type_of(k), table[k], origin[k], f"{k}.") for k in fields}
    return Scenario(**values, preset=preset)


def control_tables(data: Path) -> tuple:
    """The tables of the controllers' file (``data/control.toml``, and its named ``[controllers.NAME]``):
    an override file may set them too; the controllers' loader reads them."""
    return (*read_toml(Path(data) / CONTROL_FILE), "controllers")


def _profile_duration_default(table: dict, layers) -> None:
    """A file that gives a speed_profile but no duration (the last one to set either) runs the profile to
    its last time."""
    profile_wins = False
    for path in layers:
        load = read_toml(path).get("rotor_load")
        if isinstance(load, dict) and ("duration" in load or "speed_profile" in load):
            profile_wins = "duration" not in load
    points = table.get("rotor_load", {}).get("speed_profile")
    if profile_wins and isinstance(points, list) and points and isinstance(points[-1], list) and points[-1] \
            and isinstance(points[-1][0], (int, float)) and points[-1][0] > 0:
        table["rotor_load"]["duration"] = float(points[-1][0])


def add_load_factor_option(parser) -> None:
    """``--load-factor N`` on an argparse parser (default: ``[flight] load_factor`` of the data files)."""
    from .cli_args import field_type
    lo, hi = LOAD_FACTOR_RANGE
    parser.add_argument("--load-factor", type=field_type(FlightParams, "load_factor", "--load-factor"),
                        default=None, metavar="N",
                        help=f"load factor n in [{lo:g}, {hi:g}] (thrust / weight; 1 = level flight, 0 = unloaded); "
                             "default: [flight] load_factor")


def _type_of(name: str):
    return {"fuselage": FuselageParams, "gearbox": GearboxParams, "sarib": SaribParams,
            "engines": EngineParams, "flight": FlightParams, "rotor_load": RotorLoadParams, "actuator": ActuatorParams,
            "solver": SolverParams}[name]
