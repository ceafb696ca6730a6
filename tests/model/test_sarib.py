"""The isolated SARIB unit: analytic anti-resonance, its tuning, and the Exudyn rig."""
import dataclasses
import math

import pytest

from davi.model.params import load_scenario
from davi.model import sarib as sr
from davi.model.unit_rig import isolated_unit_antiresonance


def test_point_mass_limit_is_classical_davi():
    """Massless arm, point bob, k_lv = 0, single-spring strut: ω_a² = k / (m R (R - 1)) with k = k_θ / a²."""
    p = dataclasses.replace(load_scenario().sarib, arm_mass=1e-9, leaf_translation_stiffness=(5e7, 0.0),
                            strut_bodies=False)
    k_theta = 5.0e4
    m, r, a = p.bob_mass, p.lever_ratio, p.strut_arm
    s = sr.bob_side(p)
    # the cube's own inertia m s²/6 adds to m (R a)²: include it in the classical formula as R_eff
    i_p = m * ((r * a) ** 2 + s * s / 6)
    classical = math.sqrt((k_theta / a ** 2) / ((i_p / a ** 2) - m * r)) / (2 * math.pi)
    assert sr.antiresonance_hz(p, k_theta) == pytest.approx(classical, rel=1e-6)
    assert sr.antiresonance_hz(p, k_theta) == pytest.approx(
        math.sqrt((k_theta / a ** 2) / (m * r * (r - 1))) / (2 * math.pi), rel=0.01)


def test_tuning_hits_target_and_is_independent_of_mgb_mass():
    s = load_scenario()
    k = sr.tuned_leaf_stiffness(s.sarib)
    assert sr.antiresonance_hz(s.sarib, k) == pytest.approx(17.0, abs=1e-9)
    heavy = dataclasses.replace(s, gearbox=dataclasses.replace(s.gearbox, mgb_mass=3 * s.gearbox.mgb_mass))
    assert isolated_unit_antiresonance(heavy)["model"] == pytest.approx(17.0, abs=0.01)


def test_strut_body_terms_in_the_closed_form():
    """A strut body adds its lower rod end's torsion to the hinge (sarib.parallel_hinge_stiffness); its mass
    drops out of the zero: the rig stays at 17 Hz with the same k_θ for a 1.7 or a 50 kg strut."""
    s = load_scenario()
    k = sr.tuned_leaf_stiffness(s.sarib)
    spring = dataclasses.replace(s.sarib, strut_bodies=False)
    assert k == pytest.approx(sr.tuned_leaf_stiffness(spring) - s.sarib.rod_end_torsion_stiffness, rel=1e-12)
    heavy = dataclasses.replace(s, sarib=dataclasses.replace(s.sarib, strut_mass=50.0))
    assert isolated_unit_antiresonance(heavy, k)["model"] == pytest.approx(17.0, abs=1e-3)
    # without the rod end's torsion in the closed form the rig would sit 6.6 mHz above it
    assert isolated_unit_antiresonance(s, sr.tuned_leaf_stiffness(spring))["model"] - 17.0 > 0.005


def test_exudyn_rig_matches_analytic_formula():
    """Model within 0.1 Hz of 17.0 Hz and within 1 % of the analytic formula (it agrees to ~1e-5)."""
    r = isolated_unit_antiresonance(load_scenario())
    assert abs(r["model"] - 17.0) < 0.1
    assert r["model"] == pytest.approx(r["analytic"], rel=0.01)
    assert r["model"] == pytest.approx(r["analytic"], rel=1e-4)


def test_vertical_leaf_stiffness_enters_formula():
    """With k_lv > 0 the closed form still matches the Exudyn rig (k_θ re-tuned)."""
    s = load_scenario()
    s2 = dataclasses.replace(s, sarib=dataclasses.replace(s.sarib, leaf_translation_stiffness=(5e7, 2e5),
                                                          antiresonance_hz=16.0))
    r = isolated_unit_antiresonance(s2)
    assert r["model"] == pytest.approx(16.0, rel=1e-4)


def test_unreachable_tuning_is_reported():
    s = load_scenario()
    p = dataclasses.replace(s.sarib, leaf_translation_stiffness=(5e7, 1e9))
    with pytest.raises(ValueError, match="cannot be reached with positive leaf stiffness"):
        sr.tuned_leaf_stiffness(p)
