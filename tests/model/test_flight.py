"""Flight conditions (coarse preset): statics by hand, the unloaded reference, tuning in flight,
the loaded linearisation, the equilibrium command and its bad input."""
import dataclasses
import json

import numpy as np
import pytest

from davi.model import sarib as sr
from davi.model.build import build
from davi.model.equilibrium import current_center_of_mass, fuselage_com_map
from davi.model.flight_report import static_figures
from davi.model.linear import linearize
from davi.model.modes import eigen
from davi.model.params import load_scenario
from davi.model.tuning import flight_tuned_leaf_stiffness
from davi.model.unit_rig import STANDARD_GRAVITY, isolated_unit_antiresonance, total_mass

G = STANDARD_GRAVITY


@pytest.fixture(scope="module")
def loaded_figures(coarse_plant, coarse_linear):
    return static_figures(coarse_plant, coarse_linear)


@pytest.fixture(scope="module")
def unloaded_plant(coarse_scenario):
    """n = 0 with the unloaded closed-form tuning: the aircraft as it was before flight conditions."""
    s = dataclasses.replace(coarse_scenario, flight=dataclasses.replace(coarse_scenario.flight, load_factor=0.0),
                            sarib=dataclasses.replace(coarse_scenario.sarib, tuning_load_factor=0.0))
    return build(s, log=lambda m: None)


def test_statics_by_hand(coarse_plant, loaded_figures):
    r, eq = loaded_figures, coarse_plant.equilibrium
    s = coarse_plant.scenario
    n = s.flight.load_factor
    assert n == 1.0
    # thrust = n g m_total; the built plant's mass budget is the parameters' (FE mass incl. non-structural,
    # to the mesh's volume error: the densities come from the CAD volumes, measured 1.3e-5)
    assert r["total_mass_kg"] == pytest.approx(total_mass(s), rel=1e-4)
    assert r["thrust_n"] == pytest.approx(n * G * r["total_mass_kg"], rel=1e-12)
    g, u = s.gearbox, s.sarib
    assert u.strut_bodies
    assert r["suspended_mass_kg"] == pytest.approx(g.mgb_mass + g.hub_mass + 4 * (u.arm_mass + u.bob_mass + u.strut_mass))
    # the four fitting forces into the fuselage add up to (thrust - n g m_suspended) along the thrust line
    total = np.sum([r["fitting_force_on_fuselage_n"][k] for k in ("FR", "FL", "RR", "RL")], axis=0)
    expect = (r["thrust_n"] - n * G * r["suspended_mass_kg"]) * np.asarray(eq.thrust_direction)
    assert np.linalg.norm(total - expect) < 0.005 * np.linalg.norm(expect)
    # moments about the centre of mass balance: in the model itself the temporary support carries a
    # negligible moment (< 2e-5 of thrust x lever), and by hand the thrust line passes within 1 mm of the
    # centre of mass computed from the bodies and the deformed fuselage (measured 0.8 mm over a 2.3 m
    # lever, 0.02 deg of trim: Exudyn applies the fuselage weight's moment on the FFRF frame at its
    # undeformed centre of mass, measured 0.5 mm from the thrust line)
    plant = coarse_plant
    hub = plant.mbs.GetObjectOutputBody(plant.hub_body, plant.exu.OutputVariableType.Position, list(plant.hub_local))
    lever = np.asarray(hub) - current_center_of_mass(plant, fuselage_com_map(plant), deformed=True)
    assert np.linalg.norm(np.cross(lever, eq.thrust_direction)) < 1e-3
    assert np.abs(eq.support_reaction[3:]).max() < 2e-5 * r["thrust_n"] * np.linalg.norm(lever)
    assert np.abs(eq.support_reaction[:3]).max() < 2e-5 * r["thrust_n"]
    # symmetric struts carry equal loads; the rear ones more (the centre of mass is aft of the rotor axis)
    f = r["strut_axial_force_n"]
    assert f["FR"] == pytest.approx(f["FL"], rel=1e-3) and f["RR"] == pytest.approx(f["RL"], rel=1e-3)
    assert f["RR"] > f["FR"] > 0
    assert 2.0 < r["trim_angle_deg"] < 8.0            # forward tilt: CoM ~0.2 m aft, ~2.7 m below the hub
    assert all(v < 0 for v in r["arm_rotation_deg"].values())     # the struts lift the arms: bobs rise


def test_unloaded_reproduces_the_reference(unloaded_plant):
    p = unloaded_plant
    assert p.equilibrium.load_factor == 0.0 and not np.any(p.equilibrium.q0)
    assert p.k_theta == sr.tuned_leaf_stiffness(p.scenario.sarib)
    for load in tuple(p.flight.gravity) + (p.flight.thrust,):
        assert not np.any(p.mbs.GetLoadParameter(load, "loadVector"))
    lp = linearize(p)
    m = eigen(lp)
    assert m.asymmetry_k < 1e-6                         # symmetric without preload and follower load
    m_ref, k_ref, _ = (np.asarray(x) for x in p.mbs.ComputeLinearizedSystem())
    assert np.array_equal(lp.M, m_ref)
    # K: central differences with the rigid motions exact, against Exudyn's forward-difference Jacobian
    # (its truncation on the 1e10 N/m joints, ~2e-8 of the largest entry here)
    assert np.abs(lp.K - k_ref).max() < 1e-7 * np.abs(k_ref).max()
    assert np.abs(lp.K @ lp.rigid).max() < 1e-9 * np.abs(k_ref).max()       # unloaded: the rigid motions are free
    assert isolated_unit_antiresonance(p.scenario)["model"] == pytest.approx(17.0, abs=1e-3)


def test_tuned_unit_in_flight_and_the_geometric_term(coarse_scenario):
    s = coarse_scenario
    k1 = flight_tuned_leaf_stiffness(s)
    assert abs(isolated_unit_antiresonance(s, k1, 1.0)["model"] - s.sarib.antiresonance_hz) < 0.05
    # geometric term of the preload with the unloaded tuning: measured on the Exudyn rig, and the
    # closed form (sarib.geometric_stiffness) accounts for most of it
    k0 = sr.tuned_leaf_stiffness(s.sarib)
    base = isolated_unit_antiresonance(s, k0, 0.0)["model"]
    # (the pinned strut bodies: +0.011 Hz at 1 g, +0.070 Hz at 2.5 g; a single-spring strut with its 1.5 MN/m
    # shear gave +0.026 / +0.157 Hz)
    for n, lo, hi in ((1.0, 0.005, 0.05), (2.5, 0.04, 0.25)):
        r = isolated_unit_antiresonance(s, k0, n)
        shift = r["model"] - base
        assert lo < shift < hi
        assert r["analytic"] - 17.0 == pytest.approx(shift, rel=0.2)
    assert k1 < k0                                      # the preload stiffens, so the leaf is softer


def test_loaded_linearisation_six_modes_below_1_hz(coarse_linear):
    m = eigen(coarse_linear)
    assert np.sum(np.abs(m.frequencies_hz) < 1.0) == 6
    assert m.asymmetry_k > 1e-7                         # the follower thrust is in K ...
    assert m.symmetrisation_rel_error < 1e-3            # ... and symmetrising the elastic shapes is harmless


def test_equilibrium_is_cached_and_a_damaged_entry_is_recomputed(coarse_plant):
    from davi.model import cache
    from davi.model.equilibrium import cache_entry
    from davi.model.paths import cache_dir
    name, inputs, sources = cache_entry(coarse_plant)
    key, _ = cache.entry_key(name, inputs, sources)
    entry = cache.Entry(cache_dir(), name, key)
    assert entry.arrays.exists()
    entry.arrays.write_bytes(b"not an npz")
    messages = []
    again = build(coarse_plant.scenario, log=messages.append)
    assert any("rebuilding" in m for m in messages)
    assert sum("equilibrium at n = 1" in m for m in messages) == 1       # one static solve per miss
    assert np.allclose(again.equilibrium.q0, coarse_plant.equilibrium.q0, atol=1e-9)
    messages.clear()
    cached = build(coarse_plant.scenario, log=messages.append)
    assert not any("equilibrium at n" in m for m in messages)            # loaded, not solved
    assert np.array_equal(cached.equilibrium.q0, again.equilibrium.q0)


def test_equilibrium_command_json_keys(tmp_path, capsys):
    from davi.model.cli import main
    out, png = tmp_path / "sweep.json", tmp_path / "sweep.png"
    assert main(["equilibrium", "--preset", "coarse", "--sweep", "0,1", "--json", str(out), "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    assert "notch" in text and "anti-res." in text
    rows = json.loads(out.read_text())["sweep"]
    assert [r["load_factor"] for r in rows] == [0.0, 1.0]
    keys = {"load_factor", "total_mass_kg", "thrust_n", "trim_angle_deg", "suspended_mass_kg",
            "fitting_force_on_fuselage_n", "strut_axial_force_n", "arm_rotation_deg", "mgb_displacement_m",
            "antiresonance_hz", "notch_hz"}
    for r in rows:
        assert keys <= set(r)
        assert set(r["fitting_force_on_fuselage_n"]) == {"FR", "FL", "RR", "RL"}
        assert len(r["mgb_displacement_m"]) == 3
    assert rows[0]["thrust_n"] == 0.0 and rows[1]["thrust_n"] > 9e4
    assert png.stat().st_size > 10_000


@pytest.mark.parametrize("value", ["4.5", "-0.1"])
def test_load_factor_out_of_range(value, capsys):
    from davi.model.cli import main
    with pytest.raises(SystemExit) as exc:            # argparse: checked before any work
        main(["equilibrium", "--preset", "coarse", "--load-factor", value])
    assert exc.value.code == 2
    assert f"--load-factor = {float(value)!r} is outside the allowed range [0, 4]" in capsys.readouterr().err


def test_load_factor_key_out_of_range(tmp_path):
    from davi.model.params_base import ParameterError
    bad = tmp_path / "bad.toml"
    bad.write_text("[flight]\nload_factor = 5.0\n")
    with pytest.raises(ParameterError, match=r"bad.toml: flight.load_factor = 5.0 is outside the allowed range \[0, 4\]"):
        load_scenario("coarse", bad)


def test_static_solve_that_does_not_converge_stops_with_a_message(tmp_path, capsys, monkeypatch):
    from davi.model import static_solve
    from davi.model.cli import main
    monkeypatch.setattr(static_solve, "ABSOLUTE_TOLERANCE", 0.0)
    monkeypatch.setattr(static_solve, "RELATIVE_TOLERANCE", 0.0)
    other = tmp_path / "other.toml"
    other.write_text("[sarib]\nbob_mass = 18.5\n")          # no cache entry for it
    out = tmp_path / "eq.json"
    assert main(["equilibrium", "--preset", "coarse", "--params", str(other), "--json", str(out)]) == 2
    err = capsys.readouterr().err
    assert "did not converge" in err and "n = 1" in err and "residual" in err and "Newton iterations" in err
    assert "Traceback" not in err and not out.exists()
