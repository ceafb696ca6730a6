"""Fuselage FE model and Craig-Bampton reduction (coarse preset, reduced once per session)."""
from __future__ import annotations

import re

import numpy as np
import pytest

from davi.model import craig_bampton as cb
from davi.model import fuselage as fz
from davi.model.params_base import ParameterError
from davi.model.paths import data_dir

TARGET_MASS = 7900.0  # kg, fuselage FE mass (aircraft minus MGB/rotor, engines, suspension units)
SENSORS = ["pilot_seat", "copilot_seat", "pilot_feet", "copilot_feet", "frame6_right", "frame6_left",
           "nose_right", "nose_left", "tail_rotor"] + [f"deck_{i}" for i in range(1, 9)]


@pytest.fixture(scope="session")
def cache(session_cache):
    return session_cache


@pytest.fixture(scope="session")
def check(red, cache):
    return cb.craig_bampton_check(red, f_max_hz=40.0, cache_dir=cache, log=lambda msg: None)


def test_coarse_preset_overrides_default(params):
    default = fz.load_fuselage_params()
    assert params.mesh_size > default.mesh_size
    assert params.cockpit == default.cockpit  # same physics, coarser mesh


def test_mass_and_centre_of_mass(red, params):
    assert red.mass == pytest.approx(TARGET_MASS, rel=0.02)
    assert red.mass == pytest.approx(params.mass, rel=0.005)  # mesh volume = CAD volume (planar walls, order 2)
    x, y, z = red.center_of_mass
    assert 3.5 < x < 6.0 and abs(y) < 0.02 and 0.3 < z < 1.5  # in the cabin, on the symmetry plane
    assert np.all(np.linalg.eigvalsh(red.inertia) > 0)


def test_named_points_exist_and_snap_close(red, params):
    expected = SENSORS + list(fz.PADS)
    assert sorted(red.points) == sorted(expected)
    for name in expected:
        assert 0 <= red.points[name] < red.n_nodes
        assert red.snap_distance[name] < 0.5 * params.mesh_size, name
    pos = red.node_positions
    for name in ("pilot_seat", "copilot_seat", "pilot_feet", "copilot_feet", "nose_right", "nose_left"):
        assert pos[red.points[name], 0] < fz.NOSE_END  # in the cockpit
    for i in range(1, 9):  # odd numbers on the right (y > 0)
        assert np.sign(pos[red.points[f"deck_{i}"], 1]) == (1 if i % 2 else -1)
    assert pos[red.points["tail_rotor"], 0] > fz.TAIL_X


def test_six_disjoint_pad_interfaces(red):
    assert list(red.interfaces) == list(fz.PADS)
    all_nodes = np.concatenate(list(red.interfaces.values()))
    assert len(all_nodes) == len(np.unique(all_nodes))  # disjoint
    for name, nodes in red.interfaces.items():
        assert len(nodes) >= 4
        assert np.allclose(red.node_positions[nodes, 2], fz.ROOF_Z + fz.PAD_HEIGHT, atol=1e-9)
        x, y, side = fz.PADS[name]
        assert np.all(np.abs(red.node_positions[nodes, :2] - [x, y]) <= side / 2 + 1e-9)
        assert red.points[name] in nodes
        assert red.interface_weights[name].sum() == pytest.approx(1.0)


def test_surface_faces_cover_the_pads(red):
    faces = red.surface_faces
    assert faces.ndim == 2 and faces.shape[1] == 3 and faces.max() < red.n_nodes
    assert set(red.interfaces["fitting_FR"]) <= set(np.unique(faces))


def test_craig_bampton_matches_full_fe_below_40hz(check):
    assert len(check["full_hz"]) >= 5
    assert check["max_rel_error"] < 0.01  # 1 %
    assert np.all(np.array(check["reduced_hz"]) >= np.array(check["full_hz"]) * (1 - 1e-6))  # CB is an upper bound


def test_rigid_body_modes_and_first_elastic(check):
    rigid = np.array(check["rigid_hz"])
    assert len(rigid) == 6 and np.all(rigid < 0.01)  # six rigid-body modes, all far below the elastic ones
    assert check["first_full_elastic_hz"] > 4.0
    assert 5.0 <= check["full_hz"][0] <= 10.0  # tail-boom bending
    assert check["boom_energy_fraction"][0] > 0.4


def test_nose_dominated_mode_near_17hz(red, check):
    nose = red.zone_nodes("cockpit", "cockpit_joint")
    lumped = np.asarray(red.fem.GetMassMatrix()[0::3, 0::3].sum(axis=0)).ravel()
    nose_mass_share = lumped[nose].sum() / lumped.sum()
    assert 0.1 < nose_mass_share < 0.2
    f = np.array(check["reduced_hz"])
    fraction = np.array(check["nose_energy_fraction"])
    nose_dominated = (fraction > 3 * nose_mass_share) & (f >= 15.0) & (f <= 19.0)
    assert nose_dominated.any(), list(zip(f.round(2), fraction.round(2)))


def test_second_call_hits_cache(red, params, cache, check):
    messages = []
    again = cb.reduce_fuselage(params, cache_dir=cache, log=messages.append)
    assert not any("meshing" in m for m in messages)
    assert again.cache_key == red.cache_key
    np.testing.assert_array_equal(again.modes, red.modes)
    np.testing.assert_array_equal(again.node_positions, red.node_positions)
    np.testing.assert_array_equal(again.surface_faces, red.surface_faces)
    assert again.points == red.points
    for name in fz.PADS:
        np.testing.assert_array_equal(again.interfaces[name], red.interfaces[name])
    assert (again.fem.GetStiffnessMatrix() != red.fem.GetStiffnessMatrix()).nnz == 0
    assert cb.craig_bampton_check(again, cache_dir=cache, log=messages.append) == check
    assert not any("eigenvalues" in m for m in messages)


def test_cache_key_changes_with_parameters(params):
    assert cb.cache_key(params) != cb.cache_key(fz.with_changes(params, boom__youngs_modulus=2e10))
    assert cb.cache_key(params) == cb.cache_key(fz.load_fuselage_params(preset="coarse"))


# --- bad parameter files ---------------------------------------------------------------------
def _write_variant(tmp_path, pattern: str, replacement: str):
    text = (data_dir() / "fuselage.toml").read_text()
    new, n = re.subn(pattern, replacement, text, count=1, flags=re.M)
    assert n == 1, pattern
    path = tmp_path / "fuselage.toml"
    path.write_text(new)
    return path


@pytest.mark.parametrize("pattern, replacement, key", [
    (r"^damping_ratio = .*$", "damping_ratio = 0.02\nmesh_sise = 0.3", "fuselage.mesh_sise"),    # unknown key
    (r"^n_eigen_modes = .*$", "", "fuselage.n_eigen_modes"),                                      # missing key
    (r"^mesh_order = .*$", 'mesh_order = "two"', "fuselage.mesh_order"),                         # wrong type
    (r"^n_eigen_modes = .*$", "n_eigen_modes = 40.0", "fuselage.n_eigen_modes"),                  # float for int
    (r"^mass_nonstructural = .*$", "mass_nonstructural = -700.0", "fuselage.cockpit.mass_nonstructural"),  # negative mass/density
    (r"^damping_ratio = .*$", "damping_ratio = 1.0", "fuselage.damping_ratio"),                  # damping 1.0
    (r"^mesh_size = .*$", "mesh_size = 1.5", "fuselage.mesh_size"),                              # degenerate mesh
    (r"^mesh_size = .*$", "mesh_size = 0.01", "fuselage.mesh_size"),                             # far too many nodes
    (r"^boom_wall_thickness = .*$", "boom_wall_thickness = 0.2", "boom_wall_thickness"),       # cross-field check
])
def test_bad_parameters_name_file_and_key(tmp_path, pattern, replacement, key):
    path = _write_variant(tmp_path, pattern, replacement)
    with pytest.raises(ParameterError) as err:
        fz.load_fuselage_params(path)
    assert str(path) in str(err.value) and key in str(err.value)


def test_missing_file_and_unknown_preset(tmp_path):
    with pytest.raises(ParameterError, match="not found"):
        fz.load_fuselage_params(tmp_path / "nope.toml")
    with pytest.raises(ParameterError, match="presets"):
        fz.load_fuselage_params(preset="no_such_preset")
