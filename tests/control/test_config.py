"""Controller configurations (data/control.toml) and channel expansion: validation only, no Exudyn.

Every bad file is the shipped one with a single edit, so each test checks exactly one rule;
errors must name the file and the dotted key (model/params_base.py: unknown keys and out-of-range
values are rejected with the file, the key and the allowed range).
"""
import dataclasses
import re
from pathlib import Path

import pytest

from davi.control.config import CONTROLLER_IDS, ControllerConfig, controller_config, load_control
from davi.control.laws.common.secondary_path import expand_channels
from davi.model.params_base import ParameterError
from davi.model.paths import data_dir

SHIPPED = data_dir() / "control.toml"
SENSORS = ("pilot_seat", "copilot_seat", "deck_1", "fitting_FR")   # a stand-in list of accelerometer names


def edited(tmp_path, old: str, new: str, count: int = 1):
    """The shipped control.toml with the first ``count`` occurrences of ``old`` replaced by ``new``."""
    text = SHIPPED.read_text()
    assert old in text, f"test setup: {old!r} not in {SHIPPED}"
    path = tmp_path / "control.toml"
    path.write_text(text.replace(old, new, count))
    return path


def test_shipped_file_loads():
    c = load_control()
    assert set(c.controllers) == set(CONTROLLER_IDS)
    assert all(isinstance(v, ControllerConfig) and v.channels and v.mu_scale > 0 for v in c.controllers.values())
    assert c.fxlms.band_hz[0] < c.fxlms.band_hz[1]
    assert 0.0 < c.fxlms.leak <= 1.0
    assert c.controllers["1"].channels == ("pilot_seat", "copilot_seat")
    assert c.controllers["5"].channels == ("strut_FR", "strut_FL", "strut_RR", "strut_RL")
    assert c.controllers["6"].channels == ("*",)
    assert load_control(SHIPPED) == c      # explicit path = default path


@pytest.mark.parametrize("old, new, pattern", [
    # an unknown table is rejected with the list of allowed ones
    ("[controller_6]", "[controller_7]", r"unknown table \[controller_7\].*allowed: .*controller_6"),
    # a missing table: [controller_6] renamed away is both unknown and missing; drop it instead (below)
    ("normalized = true", "normalized = true\nstep_rule = \"nlms\"", r"unknown key fxlms\.step_rule"),
    ("mu_scale = 1.0", "mu_scale = 0.0", r"controller_1\.mu_scale = 0\.0 is outside the allowed range \(0, inf\)"),
    ("mu_scale = 1.0", "mu_scale = -2.0", r"controller_1\.mu_scale = -2\.0 is outside the allowed range"),
    ("leak = 0.999999", "leak = 1.5", r"fxlms\.leak = 1\.5 is outside the allowed range \(0, 1\]"),
    ("leak = 0.999999", "leak = 0.0", r"fxlms\.leak = 0\.0 is outside the allowed range \(0, 1\]"),
    ('channels = ["pilot_seat", "copilot_seat"]', "channels = []", r"controller_1\.channels must name at least 1"),
    ('channels = ["pilot_seat", "copilot_seat"]', 'channels = "pilot_seat"', r"controller_1\.channels must be a list"),
    ("band_hz = [14.0, 20.0]", "band_hz = [20.0, 14.0]", r"\[fxlms\] band_hz = \[20\.0, 14\.0\] must be increasing"),
    ("band_hz = [14.0, 20.0]", "band_hz = [14.0]", r"fxlms\.band_hz must be a list of 2 numbers"),
    ("band_points = 241", "band_points = 1", r"fxlms\.band_points = 1 is outside the allowed range \[2, 100000\]"),
    ("time_constant_periods = 16.0", "time_constant_periods = -1.0", r"fxlms\.time_constant_periods = -1\.0"),
    ("force_limit = 400.0", "force_limit = \"big\"", r"fxlms\.force_limit must be a number"),
    # operating conditions: harmonics, reference, sampling, path error, tachometer
    ("harmonics = [1]", "harmonics = [1, 3]", r"fxlms\.harmonics\[1\] = 3 is outside the allowed range \[1, 2\]"),
    ("harmonics = [1]", "harmonics = [2, 1]", r"harmonics = \[2, 1\] must be increasing without repeats"),
    ("harmonics = [1]", "harmonics = []", r"fxlms\.harmonics must be a list of at least 1 integers in \[1, 2\]"),
    ('reference = "tachometer"', 'reference = "gps"', r"fxlms\.reference = 'gps' is not one of \['tachometer', 'exact'\]"),
    ("sample_rate_hz = 1000.0", "sample_rate_hz = 30.0", r"harmonic 1 of band_hz \[14\.0, 20\.0\] reaches 20 Hz, at or "
                                                         r"above the controller's Nyquist frequency"),
    ("path_error_phase_deg = 0.0", "path_error_phase_deg = 200.0",
     r"fxlms\.path_error_phase_deg = 200\.0 is outside the allowed range \[-180, 180\] deg"),
    ("pulses_per_rev = 4", "pulses_per_rev = 0", r"tachometer\.pulses_per_rev = 0 is outside the allowed range \[1, 10000\]"),
    ("jitter_s = 1e-5", "jitter_s = -1e-5", r"tachometer\.jitter_s = -1e-05 is outside the allowed range \[0, 0\.01\] s"),
])
def test_bad_file_names_file_and_key(tmp_path, old, new, pattern):
    path = edited(tmp_path, old, new)
    with pytest.raises(ParameterError, match=pattern) as err:
        load_control(path)
    assert str(path) in str(err.value)


def test_a_partial_file_overrides_only_what_it_says(tmp_path):
    """A --control file without [controller_6] or fxlms.switch_on_time takes them from the shipped one."""
    text = SHIPPED.read_text()
    path = tmp_path / "control.toml"
    path.write_text(text[:text.index("[controller_6]")].replace("switch_on_time = 0.0", ""))
    assert load_control(path) == load_control()
    path.write_text('[controller_5]\nlabel = "struts"\n\n[fxlms]\nswitch_on_time = 2.0\n\n[estimator]\ngain = 0.3\n')
    c, shipped = load_control(path), load_control()
    assert c.controllers["5"] == dataclasses.replace(shipped.controllers["5"], label="struts")
    assert c.fxlms == dataclasses.replace(shipped.fxlms, switch_on_time=2.0)
    assert c.law_params("estimator") == dataclasses.replace(shipped.law_params("estimator"), gain=0.3)
    assert {k: v for k, v in c.controllers.items() if k != "5"} == \
        {k: v for k, v in shipped.controllers.items() if k != "5"}


@pytest.mark.parametrize("text, pattern", [
    ("[fxlms]\nleak = 2.0\n", r"fxlms\.leak = 2\.0 is outside the allowed range \(0, 1\]"),
    ("[fxlms]\nstep_rule = 1\n", r"unknown key fxlms\.step_rule \(allowed keys in \[fxlms\]"),
    ("[estimator]\ngain = 1.5\n", r"estimator\.gain = 1\.5 is outside the allowed range \(0, 1\]"),
    ("[estimator]\ngain = 0.2\nstart_gain = 0.1\n", r"\[estimator\] start_gain = 0\.1 must be >= gain = 0\.2"),
    ("[observer]\neffort_reg = 2.0\n", r"observer\.effort_reg = 2\.0 is outside the allowed range"),
    ("[law]\nalgorithm = \"pid\"\n", r"law\.algorithm = 'pid' is not one of \['estimator', 'observer', 'fxlms', 'selftuning'\]"),
    ("[controller_7]\nlabel = \"x\"\n", r"unknown table \[controller_7\] \(allowed: .*controller_6"),
    # the laws' keys of [fxlms] in older files: read as their tables' keys, errors name them as written
    ("[fxlms]\nestimator_gain = 1.5\n", r"fxlms\.estimator_gain = 1\.5 is outside the allowed range"),
    ("[fxlms]\nobserver_start_gain = 1.5\n", r"fxlms\.observer_start_gain = 1\.5 is outside the allowed range"),
    ("[fxlms]\nestimator_update_samples = 0\n", r"fxlms\.estimator_update_samples = 0 is outside"),
    ("[fxlms]\nalgorithm = \"lms\"\n", r"fxlms\.algorithm = 'lms' is not one of"),
])
def test_a_partial_file_keeps_the_file_key_and_range_errors(tmp_path, text, pattern):
    path = tmp_path / "partial.toml"
    path.write_text(text)
    with pytest.raises(ParameterError, match=pattern) as err:
        load_control(path)
    assert str(path) in str(err.value)


def test_an_old_copy_of_control_toml_loads_as_the_shipped_one():
    """control.toml as the commit before the law tables (its [fxlms] algorithm, observer_* and
    estimator_* keys; what placement's OUT/control.toml of then holds): the same configuration."""
    old = Path(__file__).with_name("control_b5aad04.toml")
    assert "estimator_gain" in old.read_text() and "[estimator]" not in old.read_text()
    assert load_control(old) == load_control()


def test_the_laws_keys_of_fxlms_map_to_their_tables(tmp_path):
    path = tmp_path / "old.toml"
    path.write_text('[fxlms]\nalgorithm = "observer"\nobserver_time_constant_periods = 6.0\nestimator_gain = 0.3\n'
                    '\n[estimator]\nmemory_periods = 4.0\n')
    c = load_control(path)
    assert c.algorithm == "observer" and c.law_params("observer").time_constant_periods == 6.0
    assert c.law_params("estimator").gain == 0.3 and c.law_params("estimator").memory_periods == 4.0


def test_params_file_control_tables_and_the_algorithm_flag(tmp_path):
    """A --params file sets control keys too (its plant tables are the scenario's); --algorithm
    sets every controller's law over the files' global and per-controller keys."""
    from davi.control.config import controller_algorithm
    from davi.model.params import load_scenario
    params = tmp_path / "params.toml"
    params.write_text('[fxlms]\nalgorithm = "fxlms"\nforce_limit = 300.0\n\n[flight]\nload_factor = 1.0\n'
                      '\n[controller_3]\nalgorithm = "observer"\n')
    load_scenario("coarse", params)                    # the plant loader leaves the control tables alone
    c = load_control(None, params)
    assert c.algorithm == "fxlms" and c.fxlms.force_limit == 300.0
    assert controller_algorithm(c, "1") == "fxlms" and controller_algorithm(c, "3") == "observer"
    over = load_control(None, params, "estimator")
    assert all(controller_algorithm(over, cid) == "estimator" for cid in over.controllers)
    assert over.fxlms.force_limit == 300.0
    with pytest.raises(ParameterError, match=r"--algorithm 'pid': choose one of estimator, observer, fxlms"):
        load_control(None, None, "pid")
    params.write_text("[fxlmss]\nleak = 1.0\n")
    with pytest.raises(ParameterError, match=r"unknown table \[fxlmss\] \(allowed: .*fxlms.*estimator"):
        load_scenario("coarse", params)


def test_the_registry_builds_every_law():
    """Each law of the registry: a parameter dataclass read from its own table, a build, a name the
    algorithm keys and --algorithm accept."""
    from davi.control.config import ALGORITHMS
    from davi.control.laws import LAWS
    c = load_control()
    assert set(ALGORITHMS) == set(LAWS) == {"fxlms", "observer", "estimator", "selftuning"}
    for name, law in LAWS.items():
        assert isinstance(c.law_params(name), law.params) and callable(law.build)


def test_missing_file_is_a_parameter_error(tmp_path):
    with pytest.raises(ParameterError, match="parameter file not found"):
        load_control(tmp_path / "nope.toml")


@pytest.mark.parametrize("cid", [7, "7", "0", "passive", None])
def test_unknown_controller_id(cid):
    with pytest.raises(ParameterError, match=rf"unknown controller {re.escape(repr(cid))}: choose one of 1, 2, 3, 4, 5, 6"):
        controller_config(load_control(), cid)


def test_controller_id_int_or_str():
    c = load_control()
    assert controller_config(c, 3) is controller_config(c, "3") is c.controllers["3"]


def test_expand_star_gives_every_vertical_accelerometer():
    assert expand_channels(["*"], SENSORS) == [f"{n}:z" for n in SENSORS]
    # "*" mixes with explicit channels, the default axis is z, strut channels pass unchanged
    assert expand_channels(["deck_1:x", "*", "strut_RL", "pilot_seat"], SENSORS) == \
        ["deck_1:x", *[f"{n}:z" for n in SENSORS], "strut_RL", "pilot_seat:z"]


@pytest.mark.parametrize("channels, pattern", [
    (["cabin_ceiling"], r"unknown sensor channel 'cabin_ceiling': use a point of \['pilot_seat'"),
    (["pilot_seat:w"], r"unknown sensor channel 'pilot_seat:w'.*optional :x/:y/:z"),
    (["strut_XX"], r"unknown sensor channel 'strut_XX'.*strut_FR/FL/RR/RL"),
    (["strut_FR:z"], r"unknown sensor channel 'strut_FR:z'"),
    ([], r"the controller has no error sensors \(empty channel list\)"),
])
def test_expand_rejects_bad_channels(channels, pattern):
    with pytest.raises(ValueError, match=pattern):
        expand_channels(channels, SENSORS)


@pytest.mark.slow
def test_shipped_channels_expand_on_the_real_sensor_set(coarse_linear):
    """Every controller of the shipped file names existing points of the built plant; "*" gives all of them."""
    names = coarse_linear.sensor_names
    c = load_control()
    for cid, cfg in c.controllers.items():
        assert expand_channels(cfg.channels, names), cid
    assert expand_channels(c.controllers["6"].channels, names) == [f"{n}:z" for n in names]
    assert len(names) == 23


def test_the_fxlms_laws_parameters_are_the_fxlms_table():
    """One copy: a configuration with another [fxlms] table gives the FXLMS law that table."""
    c = load_control()
    changed = dataclasses.replace(c, fxlms=dataclasses.replace(c.fxlms, time_constant_periods=4.0))
    assert changed.law_params("fxlms").time_constant_periods == 4.0 and "fxlms" not in c.laws
