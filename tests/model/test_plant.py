"""The assembled plant (coarse preset): linearisation, maps, notch, linear vs nonlinear, stopping."""
import dataclasses

import numpy as np
import pytest

from davi.model.step_logic import ControllerBase
from davi.model.checks import fit_harmonic, linear_vs_nonlinear, transmissibility
from davi.model.linear import accelerance, frequency_response
from davi.model.modes import eigen, zone_participation
from davi.model.simulate import SimulationError, simulate


def test_loaded_plant_six_rigid_modes(coarse_linear):
    """At 1 g (the default) K carries the follower thrust's and the preloads' unsymmetric stiffness
    (the unloaded K is symmetric: tests/model/test_flight.py); the general eigenproblem still has
    exactly six modes below 1 Hz, and symmetrising moves no elastic mode by more than 0.1 % (measured 2e-4)."""
    m = eigen(coarse_linear)
    assert m.asymmetry_m < 1e-10
    assert m.symmetrisation_rel_error < 1e-3
    assert np.sum(np.abs(m.frequencies_hz) < 1.0) == 6
    rigid = np.abs(m.frequencies_hz) < 0.5
    assert rigid.sum() == 6
    assert np.all(m.frequencies_hz[~rigid] > 1.0)       # every elastic mode positive, none spurious-soft
    assert np.all(np.linalg.eigvalsh(0.5 * (coarse_linear.M + coarse_linear.M.T)) > 0)


def test_nose_mode_between_15_and_19_hz(coarse_linear):
    m = eigen(coarse_linear)
    band = [i for i, f in enumerate(m.frequencies_hz) if 15.0 <= f <= 19.0]
    assert max(zone_participation(coarse_linear, m, i, "nose") for i in band) > 1.0


def _numeric_rows(plant, read, eps=1e-7):
    """(3, n) central differences of a position read from Exudyn about the equilibrium (Current configuration)."""
    exu, sd = plant.exu, plant.mbs.systemData
    q0 = np.asarray(plant.equilibrium.q0)
    rows = np.zeros((3, len(q0)))
    for j in range(len(q0)):
        for sign in (1, -1):
            q = q0.copy()
            q[j] += sign * eps
            sd.SetODE2Coordinates(q.tolist(), configuration=exu.ConfigurationType.Current)
            rows[:, j] += sign * np.asarray(read()) / (2 * eps)
    sd.SetODE2Coordinates(q0.tolist(), configuration=exu.ConfigurationType.Current)
    return rows


def test_output_maps_match_exudyn_positions(coarse_plant, coarse_linear):
    """Analytic point maps (rigid bodies and FFRF mesh nodes) against Exudyn's own position outputs,
    about the loaded equilibrium (the arms turned by ~2.7°)."""
    exu, mbs, red = coarse_plant.exu, coarse_plant.mbs, coarse_plant.reduced
    pos, cur = exu.OutputVariableType.Position, exu.ConfigurationType.Current
    for name in ("pilot_seat", "tail_rotor", "fitting_RL"):
        i = coarse_linear.sensor_names.index(name)
        num = _numeric_rows(coarse_plant, lambda: mbs.GetObjectOutputSuperElement(
            coarse_plant.fuselage.body, pos, red.points[name], configuration=cur))
        assert np.allclose(num, coarse_linear.C_acc[3 * i:3 * i + 3], atol=1e-5), name
    u = coarse_plant.units[2]
    from davi.model.linear import CoordinateMap
    local = u.geometry.bob - u.geometry.com
    num = _numeric_rows(coarse_plant, lambda: mbs.GetObjectOutputBody(u.body, pos, list(local), configuration=cur))
    assert np.allclose(num, CoordinateMap(coarse_plant).rigid_rows(u.node, u.geometry.bob), atol=1e-6)


def test_passive_notch_between_16_and_18_hz(coarse_linear):
    tr = transmissibility(coarse_linear, np.linspace(14.0, 20.0, 601))
    assert 16.0 < tr["notch_hz"] < 18.0
    assert tr["transmissibility"].min() < 0.1 * tr["transmissibility"][[0, -1]].min()
    assert 16.0 < tr["cabin_notch_hz"] < 18.0


def test_linear_vs_nonlinear_at_17_hz(coarse_plant, coarse_linear, coarse_tone_17):
    sensors = ["pilot_seat", "deck_3", "frame6_right", "fitting_FR", "tail_rotor", "nose_left"]
    r = linear_vs_nonlinear(coarse_plant, coarse_linear, sensors, res=coarse_tone_17)
    assert r["max_amplitude_rel_error"] < 0.02
    assert r["max_phase_error_deg"] < 2.0


def test_strut_force_and_actuator_stroke_signs(coarse_plant, coarse_linear, coarse_tone_17):
    """Stored strut force (tension +) and actuator relative velocity against the linear maps."""
    lp, res = coarse_linear, coarse_tone_17
    keep = res.time >= res.time[-1] - 1.5
    load = coarse_plant.scenario.rotor_load
    phasor = np.array(load.amplitudes) * np.exp(-1j * np.radians(load.phases_deg))
    q = frequency_response(lp, np.array([17.0]), lp.B_hub)[0] @ phasor
    w = 2 * np.pi * 17.0
    strut_lin = (lp.strut_stiffness + 1j * w * lp.strut_damping) * (lp.C_strut @ q)
    strut = fit_harmonic(res.time[keep], res.strut_force[keep], 17.0)
    assert np.allclose(strut, strut_lin, rtol=0.03)
    vel = fit_harmonic(res.time[keep], res.actuator_velocity[keep], 17.0)
    assert np.allclose(vel, 1j * w * (lp.C_act @ q), rtol=0.03)


def test_actuator_input_matches_nonlinear(coarse_plant, coarse_linear):
    """A 100 N actuator tone (no hub load) against the linear B_act accelerance."""
    class Shaker(ControllerBase):
        channels = []
        def update(self, t, phase, f, signals):
            env = min(t / 0.5, 1.0)
            return np.array([100.0 * env * np.cos(2 * np.pi * 17.0 * t), 0.0, 0.0, 0.0])
    s = coarse_plant.scenario
    quiet = dataclasses.replace(s.rotor_load, amplitudes=(0.0,) * 6, case="tone", duration=3.0)
    plant = dataclasses.replace(coarse_plant, scenario=dataclasses.replace(s, rotor_load=quiet))
    res = simulate(plant, Shaker(), duration=3.0, progress=False)
    keep = res.time >= 1.5
    i = res.sensor_names.index("pilot_seat")
    got = fit_harmonic(res.time[keep], res.sensor_acc[keep, i, 2], 17.0)
    row = coarse_linear.C_acc[[3 * coarse_linear.sensor_names.index("pilot_seat") + 2]]
    want = 100.0 * accelerance(coarse_linear, np.array([17.0]), coarse_linear.B_act[:, :1], row)[0, 0, 0]
    assert abs(got / want - 1) < 0.02
    assert np.allclose(res.actuator_force[keep, 1:], 0.0)


def test_runaway_controller_stops_with_message_and_partial_result(coarse_plant):
    class Runaway(ControllerBase):
        channels = ["pilot_seat"]
        def update(self, t, phase, f, signals):
            return np.full(4, 1e3 * np.exp(60 * t))
    s = coarse_plant.scenario          # the amplifier's limits would hold the force: take them off
    unlimited = dataclasses.replace(coarse_plant, scenario=dataclasses.replace(
        s, actuator=dataclasses.replace(s.actuator, amplifier_limits=False)))
    with pytest.raises(SimulationError) as err:
        simulate(unlimited, Runaway(), duration=1.0, progress=False)
    msg = str(err.value)
    assert "out of bounds" in msg and "simulated time reached" in msg
    part = err.value.partial
    assert 0.0 < err.value.t_reached < 1.0
    assert part.meta["status"].startswith("stopped")
    assert len(part.time) > 10 and np.all(np.isfinite(part.sensor_acc[:-5]))


def test_controller_exception_stops_cleanly(coarse_plant):
    class Broken(ControllerBase):
        channels = ["deck_1:x"]
        def update(self, t, phase, f, signals):
            if t > 0.01:
                raise RuntimeError("sensor bus lost")
            return np.zeros(4)
    with pytest.raises(SimulationError, match=r"controller stopped at t = 0\.01.*sensor bus lost"):
        simulate(coarse_plant, Broken(), duration=0.2, progress=False)


def test_unknown_channel_is_rejected(coarse_plant):
    class Bad(ControllerBase):
        channels = ["cabin_ceiling"]
        def update(self, *a):
            return np.zeros(4)
    with pytest.raises(ValueError, match="unknown sensor channel 'cabin_ceiling'"):
        simulate(coarse_plant, Bad(), duration=0.1, progress=False)


def test_controller_with_wrong_output_shape_is_stopped(coarse_plant):
    class TwoForces(ControllerBase):
        channels = ["pilot_seat"]
        def update(self, t, phase, f, signals):
            return np.zeros(2)
    with pytest.raises(SimulationError, match=r"update\(\) must return 4 finite actuator forces"):
        simulate(coarse_plant, TwoForces(), duration=0.05, progress=False)


def test_fuselage_modal_damping_is_two_percent_on_every_free_free_mode(coarse_plant):
    """Seed eqs. 4-6 on the fuselage: the Exudyn-linearised free body has ξ = damping_ratio on each elastic mode."""
    import scipy.linalg as sla
    from davi.model.fuselage_body import add_fuselage
    exu = coarse_plant.exu
    mbs = exu.SystemContainer().AddSystem()
    ratio = coarse_plant.scenario.fuselage.damping_ratio
    add_fuselage(mbs, exu, coarse_plant.reduced, ratio, log=lambda m: None)
    mbs.Assemble()
    m, k, d = (np.asarray(x) for x in mbs.ComputeLinearizedSystem())
    n = len(m)
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(m, k), -np.linalg.solve(m, d)]])
    lam = sla.eigvals(a)
    lam = lam[lam.imag > 2 * np.pi * 1.0]                       # elastic modes above 1 Hz
    zeta = -lam.real / np.abs(lam)
    assert len(zeta) == n - 6
    assert np.allclose(zeta, ratio, atol=1e-6)
