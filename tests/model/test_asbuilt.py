"""Issue 8 on the coarse plant: the coil as a current source (not a voltage source), the amplifier's
supply and current limits by hand, the stops' energy balance, bad input for stroke and clearance, and
the hub/mast and strut bodies keeping six zero modes with the modes where the estimates put them."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from davi.model import sarib as sr
from davi.model.actuator import CurrentAmplifier
from davi.model.checks import transmissibility
from davi.model.params_base import ParameterError


def test_voltage_source_would_erase_the_notch(coarse_linear, coarse_scenario):
    """Driven as a voltage source (U held, here 0), the coil's back-EMF current K_s v / R makes a damper
    c = K_f K_s / R between bob and MGB: about 1.1 kN s/m, ζ = c / (2 m_bob ω_a) ≈ 0.28 on the bob, and the
    passive notch is gone. The current-mode amplifier holds I = 0 at zero command: no damper, the notch stays."""
    a = coarse_scenario.actuator
    c = a.force_constant * a.back_emf_constant / a.resistance
    assert c == pytest.approx(1075.3, rel=1e-3)
    zeta = c / (2 * coarse_scenario.sarib.bob_mass * 2 * math.pi * coarse_scenario.sarib.antiresonance_hz)
    assert zeta == pytest.approx(0.28, abs=0.005)
    lp = coarse_linear
    shunted = dataclasses.replace(lp, D=lp.D + c * lp.B_act @ lp.C_act)
    f = np.linspace(15.0, 19.0, 161)
    current, voltage = transmissibility(lp, f), transmissibility(shunted, f)
    depth_current = current["transmissibility"].min()
    depth_voltage = voltage["transmissibility"].min()
    assert abs(current["notch_hz"] - 17.0) < 0.1 and depth_current < 0.05
    # the shunt fills the notch: at 17 Hz it passes more than 10x the force
    i17 = np.argmin(np.abs(f - 17.0))
    assert voltage["transmissibility"][i17] > 10 * current["transmissibility"][i17]
    assert depth_voltage > 5 * depth_current


def _amplifier(coarse_scenario, **changes):
    p = dataclasses.replace(coarse_scenario.actuator, **changes)
    return p, CurrentAmplifier(p, coarse_scenario.solver.step_size, 1)


def test_amplifier_unlimited_is_the_first_order_loop(coarse_scenario):
    p, amp = _amplifier(coarse_scenario)
    h, f = coarse_scenario.solver.step_size, 17.0
    t = np.arange(4000) * h
    cmd = 150.0 * np.sin(2 * np.pi * f * t)
    out = np.array([amp.step(np.array([c]), np.array([0.1 * math.cos(2 * math.pi * f * tk)]))[0]
                    for c, tk in zip(cmd, t)])
    assert amp.saturation_fraction()[0] == 0.0
    # steady state: the delivered force is the command through the loop's lag (its z-transform)
    last = slice(2000, None)
    basis = np.column_stack([np.sin(2 * np.pi * f * t[last]), np.cos(2 * np.pi * f * t[last])])
    (s_, c_), *_ = np.linalg.lstsq(basis, out[last], rcond=None)
    measured = (s_ + 1j * c_) / 150.0
    assert measured == pytest.approx(amp.lag(f), abs=2e-4)
    # ... which is the continuous first-order loop 1 / (1 + j f / f_c) to within the half step by which the
    # engines' end-of-step hold leads the current's mean over the step
    continuous = 1.0 / (1.0 + 1j * f / p.current_loop_bandwidth_hz)
    assert abs(amp.lag(f)) == pytest.approx(abs(continuous), abs=1e-3)
    assert 0 < np.angle(amp.lag(f) / continuous, deg=True) <= 180 * f * h


def test_amplifier_supply_limit_by_hand_on_one_cycle(coarse_scenario):
    """Supply 12 V against a 300 N command at 17 Hz and 0.17 m/s of bob velocity: the current falls short,
    and on a cycle every saturated step has R I + L dI/dt + K_s v = ±V_s (by hand), the others follow the loop."""
    p, amp = _amplifier(coarse_scenario, supply_voltage_v=12.0)
    h, f = coarse_scenario.solver.step_size, 17.0
    n = int(round(3 / (f * h)))
    t = np.arange(n) * h
    cmd = 300.0 * np.sin(2 * np.pi * f * t)
    vel = 0.17 * np.cos(2 * np.pi * f * t)
    i_prev, rows = 0.0, []
    for c, v in zip(cmd, vel):
        i_new = amp.step(np.array([c]), np.array([v]))[0] / p.force_constant
        rows.append((i_prev, i_new, c, v))
        i_prev = i_new
    assert amp.saturation_fraction()[0] > 0.05
    cycle = rows[-int(round(1 / (f * h))):]
    a = 1 - math.exp(-2 * math.pi * p.current_loop_bandwidth_hz * h)
    saturated = 0
    for i0, i1, c, v in cycle:
        u = p.resistance * (i0 + i1) / 2 + p.inductance * (i1 - i0) / h + p.back_emf_constant * v
        ideal = i0 + a * (c / p.force_constant - i0)
        if abs(i1 - ideal) > 1e-9:
            saturated += 1
            assert abs(u) == pytest.approx(p.supply_voltage_v, rel=1e-9)
            assert abs(i1) < abs(ideal)             # short of what the loop asks
        else:
            assert abs(u) <= p.supply_voltage_v * (1 + 1e-9)
    assert saturated > 0


def test_amplifier_current_limit(coarse_scenario):
    p, amp = _amplifier(coarse_scenario, current_limit_a=2.0, supply_voltage_v=1e3)
    for _ in range(200):
        force = amp.step(np.array([400.0]), np.array([0.0]))
    assert force[0] == pytest.approx(2.0 * p.force_constant)
    assert amp.saturation_fraction()[0] > 0.9


def test_low_supply_saturates_in_the_loop(coarse_plant):
    """Controller 1 on the coarse sweep (linear engine: the amplifier is the same step logic) with a 3 V supply:
    saturation_fraction > 0 and the result's coil voltage R I + L dI/dt + K_s v stays within the supply."""
    from davi.control.config import load_control
    from davi.control.runs import make_controller
    from davi.model.linear import linearize
    from davi.model.simulate import simulate
    s = coarse_plant.scenario
    low = dataclasses.replace(s, actuator=dataclasses.replace(s.actuator, supply_voltage_v=3.0),
                              rotor_load=dataclasses.replace(s.rotor_load, duration=2.5),
                              solver=dataclasses.replace(s.solver, progress=False))
    plant = dataclasses.replace(coarse_plant, scenario=low)
    lp = linearize(coarse_plant)
    ctrl = make_controller(lp, low, load_control(), "1", switch_on=0.0)
    res = simulate(plant, ctrl, engine="linear", label="low supply")
    sat = res.meta["saturation_fraction"]
    assert set(sat) == {"FR", "FL", "RR", "RL"} and max(sat.values()) > 0.01
    late = res.time > 1.0
    assert np.abs(res.voltage[late]).max() < 1.05 * 3.0
    assert np.abs(res.voltage[late]).max() > 0.9 * 3.0


def test_six_zero_modes_and_the_estimates(coarse_plant, coarse_linear):
    from davi.model.asbuilt import hub_rocking_hz, strut_spin_hz
    from davi.model.modes import eigen, part_slices
    m = eigen(coarse_linear)
    f = m.frequencies_hz
    assert np.sum(np.abs(f) < 1.0) == 6
    parts = part_slices(coarse_plant)
    assert "hub" in parts and "strut FR" in parts
    def share(i, name):
        v = m.shapes[:, i]
        e = {k: float(v[s] @ coarse_linear.M[s, s] @ v[s]) for k, s in parts.items()}
        return e[name] / sum(e.values())
    # the hub's pitch rocking on the mast, relative to the MGB held horizontally by the leaf springs
    estimate = hub_rocking_hz(coarse_plant.scenario)
    rocking = [i for i in range(len(f)) if 0.5 * estimate < f[i] < 1.5 * estimate and share(i, "hub") > 0.3]
    assert rocking and min(abs(f[i] / estimate - 1) for i in rocking) < 0.05
    # the strut spin on its rod ends: a mode near sqrt(2 k_rod / J_axial), not at 0 Hz
    spin = strut_spin_hz(coarse_plant.scenario.sarib)
    spins = [i for i in range(len(f)) if share(i, "strut FR") > 0.5]
    assert spins and min(abs(f[i] / spin - 1) for i in spins) < 0.02


def test_the_unit_stays_tuned_at_1g(coarse_scenario):
    from davi.model.unit_rig import isolated_unit_antiresonance
    from davi.model.tuning import flight_tuned_leaf_stiffness
    k = flight_tuned_leaf_stiffness(coarse_scenario)
    r = isolated_unit_antiresonance(coarse_scenario, k, 1.0)
    assert r["model"] == pytest.approx(17.0, abs=1e-3)
    assert r["analytic"] == pytest.approx(17.0, abs=0.02)     # the closed form, with the pinned strut's k_geo


def test_stop_contact_dissipates_what_its_damping_implies(coarse_scenario):
    """A bob of 20 kg hits an elastomer stop (k, c) at 0.1 m/s: the Kelvin-Voigt contact returns it at
    e v with e = exp(-ζ π / sqrt(1 - ζ²)), ζ = c / (2 sqrt(k m)); without damping it keeps its energy;
    both at the plant's step and integrator (1 ms, trapezoidal: measured 0.732 against e = 0.723) and at
    half the step."""
    from davi.model.asbuilt import stop_rebound
    k, m = 2.0e6, 20.0
    solver = coarse_scenario.solver
    for c in (0.0, 1.3e3):
        zeta = c / (2 * math.sqrt(k * m))
        e = math.exp(-zeta * math.pi / math.sqrt(1 - zeta ** 2))
        for h in (solver.step_size, 0.5 * solver.step_size):
            ratio = stop_rebound(k, c, m, 0.1, h, solver.spectral_radius)
            assert ratio == pytest.approx(e, abs=0.02), (c, h)


def test_bad_stroke_and_clearance(coarse_plant, tmp_path):
    from davi.model.params import load_scenario
    from davi.model.travel import InstalledTravel, check_travel
    info = coarse_plant.installed
    assert np.abs(info.static_offset_m).max() < 1e-9             # 1 g: installed
    assert 0.015 < np.abs(info.unloaded_offset_m).min() and np.abs(info.unloaded_offset_m).max() < 0.03
    with pytest.raises(ParameterError, match=r"actuator.stroke_m = 0.01 m is smaller than the coil's 1 g static offset"):
        check_travel(dataclasses.replace(info, stroke_m=0.01), 1.0)
    closed = dataclasses.replace(info, static_offset_m=1.5 * -info.unloaded_offset_m, clearance_m=0.03)
    with pytest.raises(ParameterError, match=r"sarib.stop_clearance_m = 0.03 m is already closed at the equilibrium "
                                             r"of load factor n = 2.5"):
        check_travel(closed, 2.5)
    for table, key, value in (("actuator", "supply_voltage_v", 0.0), ("actuator", "current_limit_a", -1.0),
                              ("actuator", "current_loop_bandwidth_hz", 0.0), ("actuator", "stroke_m", 0.0),
                              ("sarib", "stop_clearance_m", 0.0), ("sarib", "stop_stiffness", -5.0)):
        path = tmp_path / f"{key}.toml"
        path.write_text(f"[{table}]\n{key} = {value}\n")
        with pytest.raises(ParameterError, match=rf"{table}\.{key}.*\(0, "):
            load_scenario("coarse", path)


def test_stroke_smaller_than_the_offset_fails_before_any_run(coarse_scenario):
    from davi.model.build import build
    s = dataclasses.replace(coarse_scenario, actuator=dataclasses.replace(coarse_scenario.actuator, stroke_m=0.015))
    with pytest.raises(ParameterError, match="actuator.stroke_m"):
        build(s, log=lambda m: None)


def test_the_pullup_case_hits_the_stops_and_the_linear_engine_says_so():
    """data/cases/pullup_stops.toml (2.5 g, 3x hub load): the rear arms strike their stops; Exudyn counts the
    contacts without a warning, the linear engine (no stops) warns that the run is not the aircraft's."""
    from davi.model.build import build
    from davi.model.params import load_scenario
    from davi.model.paths import data_dir
    from davi.model.simulate import simulate
    s = load_scenario("coarse", data_dir() / "cases" / "pullup_stops.toml")
    s = dataclasses.replace(s, solver=dataclasses.replace(s.solver, progress=False))
    plant = build(s, log=lambda m: None)
    offset = plant.installed.static_offset_m
    assert offset[2] == pytest.approx(1.5 * -plant.installed.unloaded_offset_m[2], rel=0.05)   # ~ linear in n
    assert s.sarib.stop_clearance_m - offset.max() < 0.005
    exu = simulate(plant, None, duration=1.2, engine="exudyn", label="pullup")
    lin = simulate(plant, None, duration=1.2, engine="linear", label="pullup")
    assert exu.meta["stop_hits"]["RR"] > 3 and exu.meta["stop_hits"]["FR"] == 0
    assert not any("stops" in w for w in exu.meta["warnings"])
    assert any("stops" in w and "use --engine exudyn" in w for w in lin.meta["warnings"])
    # contact: Exudyn's travel goes past the clearance only by the elastomer's deflection (< 1 mm here)
    assert exu.meta["peak_stroke_m"]["RR"] - s.sarib.stop_clearance_m < 1e-3
