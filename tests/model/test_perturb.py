"""Perturbed aircraft (model/perturb.py, model/perturb_zones.py): the zone matrices on the nominal basis,
the projection against a fresh reduction, the suspension's sensitivities against a rebuild, the ranges' checks."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.linalg as sla

from davi.model import fuselage as fz
from davi.model import perturb as pt
from davi.model import perturb_zones as pz
from davi.model.params_base import ParameterError


@pytest.fixture(scope="module")
def zm(coarse_plant):
    return pz.zone_matrices(coarse_plant.reduced, log=lambda m: None)


@pytest.fixture(scope="module")
def sens(coarse_plant, coarse_linear):
    return pt.sensitivities(coarse_plant)


def test_zone_matrices_add_up_to_the_reduced_body_and_the_plant(zm, sens, coarse_plant, coarse_linear):
    m = sum(zm[f"M_{z}"] for z in fz.ZONES)
    k = sum(zm[f"K_{z}"] for z in fz.ZONES)
    assert np.abs(m - zm["M0"]).max() < 1e-9 * np.abs(zm["M0"]).max()
    assert np.abs(k - zm["K0"]).max() < 1e-9 * np.abs(zm["K0"]).max()
    # the FFRF body's linearised mass at the equilibrium is the projected one, mapped by S
    ix = np.ix_(sens.fus_index, sens.fus_index)
    mapped = sens.S.T @ zm["M0"] @ sens.S
    assert np.abs(coarse_linear.M[ix] - mapped).max() < 2e-3 * np.abs(mapped).max()
    # the build's modal damping is the seed's eqs. (4)-(6) on the same reduced matrices
    from davi.model.fuselage_body import ffrf_interface, modal_damping
    _, d = ffrf_interface(coarse_plant.reduced, sens.damping_ratio, log=lambda m: None)
    assert np.allclose(modal_damping(zm["M0"], zm["K0"], sens.damping_ratio), d, rtol=0, atol=1e-8 * np.abs(d).max())


def test_projection_on_the_nominal_basis_is_close_to_a_fresh_reduction(zm, coarse_plant):
    changes = {"cabin": (-1500.0, 1.1), "boom": (0.0, 0.85), "cockpit_joint": (0.0, 1.15)}
    chk = pz.projection_check(coarse_plant.reduced, zm, changes, log=lambda m: None)
    assert len(chk["fresh_hz"]) >= 8
    assert chk["max_rel_shift"] > 0.05            # the perturbation moves the modes by more than 5 %
    assert chk["max_rel_error"] < 0.005           # the projection follows the fresh reduction within 0.5 %


def _elastic_hz(lp, f_max=30.0):
    """Modes in 3-30 Hz (below: the free aircraft's rigid-body modes on the thrust's and gravity's stiffness,
    which follow the equilibrium the sensitivities leave out)."""
    f = np.sort(np.sqrt(np.abs(sla.eigh(lp.K, lp.M, eigvals_only=True))) / (2 * np.pi))
    return f[(f > 3.0) & (f < f_max)]


@pytest.mark.parametrize("spring, field", [("fitting", "fitting_stiffness"), ("strut", "strut_stiffness")])
def test_suspension_sensitivities_agree_with_a_rebuild(coarse_scenario, coarse_plant, coarse_linear, sens, zm,
                                                       monkeypatch, spring, field):
    """30 % stiffer springs on every unit: the sensitivities (at the same static forces) against a full
    rebuild (new equilibrium and linearisation) at the same leaf tuning (a scatter is a change at fixed tuning)."""
    from davi.model import tuning
    from davi.model.build import build
    from davi.model.linear import linearize
    draw = pt.nominal_draw()
    for u in draw["units"].values():
        u[spring] = 1.3
    perturbed = _elastic_hz(pt.perturbed_plant(coarse_linear, sens, zm, draw))
    s = coarse_scenario
    value = getattr(s.sarib, field)
    value = tuple(1.3 * v for v in value) if isinstance(value, tuple) else 1.3 * value
    monkeypatch.setattr(tuning, "flight_tuned_leaf_stiffness", lambda scenario: coarse_plant.k_theta)
    rebuilt = _elastic_hz(linearize(build(dataclasses.replace(s, sarib=dataclasses.replace(s.sarib, **{field: value})),
                                          log=lambda m: None)))
    nominal = _elastic_hz(coarse_linear)
    shift = np.abs(rebuilt - nominal) / rebuilt
    error = np.abs(perturbed - rebuilt) / rebuilt
    assert shift.max() > 4e-4                                        # the change is visible
    assert error.max() < 0.5 * shift.max() and error.max() < 3e-4     # measured: fitting 0.59 % vs 0.008 %, strut 0.050 % vs 0.018 %


def test_the_nominal_draw_is_the_nominal_plant(coarse_linear, sens, zm):
    same = pt.perturbed_plant(coarse_linear, sens, zm, pt.nominal_draw())
    assert np.array_equal(same.K, coarse_linear.K) and np.array_equal(same.M, coarse_linear.M)


def test_draws_are_reproducible_per_sample(params):
    r = pt.load_ranges(None, params)
    assert pt.draw(r, 3, 7) == pt.draw(r, 3, 7)
    assert pt.draw(r, 3, 7) != pt.draw(r, 3, 8)
    d = pt.draw(r, 0, 0)
    lo, hi = r.unit_relative["leaf"]
    assert all(1 + lo <= u["leaf"] <= 1 + hi for u in d["units"].values())


@pytest.mark.parametrize("edit, message", [
    (("joints", "strut_stiffness", [-1.2, 0.1]), "makes a mass or a stiffness <= 0"),
    (("sarib", "bob_mass", [-1.0, 0.0]), "makes a mass or a stiffness <= 0"),
    (("payload", "delta_kg", [-3000.0, 0.0]), "non-structural mass would be < 0"),
    (("zone_stiffness", "relative", [0.2, 0.1]), "low <= high"),
    (("payload", "zone", "galley"), "payload.zone"),
])
def test_bad_ranges_name_the_file_key_and_range(tmp_path, params, edit, message):
    import tomllib
    from davi.model.paths import data_dir
    table = tomllib.loads((data_dir() / "robustness.toml").read_text())
    table[edit[0]][edit[1]] = edit[2]
    path = tmp_path / "ranges.toml"
    lines = []
    for name, entry in table.items():
        lines.append(f"[{name}]")
        lines += [f"{k} = {v!r}".replace("'", '"') for k, v in entry.items()]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ParameterError, match=message) as err:
        pt.load_ranges(path, params)
    assert str(path) in str(err.value)
