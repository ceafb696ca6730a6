"""Parameter files: every kind of bad input names the file, the key and the allowed range."""
import shutil
from pathlib import Path

import pytest

from davi.model.params import load_scenario
from davi.model.params_base import ParameterError
from davi.model.paths import data_dir


@pytest.fixture
def data_copy(tmp_path) -> Path:
    dst = tmp_path / "data"
    shutil.copytree(data_dir(), dst, ignore=shutil.ignore_patterns("__pycache__", "*.py"))
    return dst


def _edit(path: Path, old: str, new: str):
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, 1))


def test_default_and_coarse_load():
    s = load_scenario()
    c = load_scenario("coarse")
    assert s.sarib.antiresonance_hz == 17.0
    assert c.fuselage.mesh_size > s.fuselage.mesh_size
    assert s.key() != c.key()


@pytest.mark.parametrize("old,new,expect", [
    ("bob_mass = 18.0", "bob_mass = -18.0", ["suspension.toml", "sarib.bob_mass", "(0, 200] kg"]),
    ("strut_stiffness = 1.5e8", "strut_stiffness = 0.0", ["sarib.strut_stiffness", "[100000, 1e+10] N/m"]),
    ("joint_damping_ratio = 0.01", "joint_damping_ratio = 1.0", ["sarib.joint_damping_ratio", "[0, 1)"]),
    ("bob_mass = 18.0", 'bob_mass = "heavy"', ["sarib.bob_mass", "must be a number"]),
    ("bob_mass = 18.0", "bob_mass = 18.0\nbob_colour = 3", ["unknown key sarib.bob_colour"]),
    ("bob_mass = 18.0 ", "# bob_mass = 18.0 ", ["sarib.bob_mass is missing"]),
    ("mgb_inertia = [150.0, 150.0, 110.0]", "mgb_inertia = [150.0, 150.0]", ["gearbox.mgb_inertia", "list of 3"]),
])
def test_bad_suspension_values(data_copy, old, new, expect):
    _edit(data_copy / "suspension.toml", old, new)
    with pytest.raises(ParameterError) as err:
        load_scenario(data=data_copy)
    for piece in expect:
        assert piece in str(err.value)


def test_bad_enum_and_cross_field(data_copy):
    _edit(data_copy / "loads.toml", 'case = "sweep"', 'case = "chirp"')
    with pytest.raises(ParameterError, match=r"loads.toml: rotor_load.case = 'chirp' is not one of"):
        load_scenario(data=data_copy)
    _edit(data_copy / "loads.toml", 'case = "chirp"', 'case = "sweep"')
    _edit(data_copy / "loads.toml", "ramp_time = 0.3", "ramp_time = 20.0")
    with pytest.raises(ParameterError, match="ramp_time = 20.0 must be shorter than duration"):
        load_scenario(data=data_copy)


def test_override_file_and_unknown_table(tmp_path):
    good = tmp_path / "fast.toml"
    good.write_text("[solver]\nstep_size = 0.0005\n")
    assert load_scenario(overrides=good).solver.step_size == 0.0005
    bad = tmp_path / "bad.toml"
    bad.write_text("[rotor]\nx = 1\n")
    with pytest.raises(ParameterError, match=r"bad.toml: unknown table \[rotor\]"):
        load_scenario(overrides=bad)
    broken = tmp_path / "broken.toml"
    broken.write_text("[solver\n")
    with pytest.raises(ParameterError, match="broken.toml: not valid TOML"):
        load_scenario(overrides=broken)
    with pytest.raises(ParameterError, match="parameter file not found"):
        load_scenario(overrides=tmp_path / "nope.toml")
    with pytest.raises(ParameterError, match="preset 'fine' is not one of"):
        load_scenario("fine")
