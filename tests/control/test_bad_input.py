"""Bad command-line input is refused before any work (exit 2, its message only, nothing written);
an internal error is exit 1 with its own message, the traceback only with --debug."""
from __future__ import annotations

import pytest

from davi.control import cli as simulate_cli
from davi.model import cli as model_cli


def _refused(capsys, main, argv):
    """(exit code, stderr) of ``main(argv)``, argparse's own exit included."""
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    return code, capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["run", "--duration", "nan"], "--duration = nan is outside the allowed range (0, 600] s"),
    (["run", "--duration", "inf"], "--duration = inf is outside the allowed range (0, 600] s"),
    (["run", "--duration", "1e6"], "--duration = 1000000.0 is outside the allowed range (0, 600] s"),
    (["run", "--duration", "ten"], "--duration must be a number, got 'ten'"),
    (["run", "--case", "tone", "--frequency", "-5"], "--frequency = -5.0 is outside the allowed range [1, 40] Hz"),
    (["run", "--case", "tone", "--frequency", "50"], "--frequency = 50.0 is outside the allowed range [1, 40] Hz"),
    (["tone", "--switch-on", "-1"], "--switch-on = -1.0 is outside the allowed range [0, inf) s"),
    (["tone", "--switch-on", "5", "--duration", "3"], "--switch-on = 5.0 s must be earlier than the end of the run"),
    (["tone", "--switch-on", "0.5"], "tone: --switch-on = 0.5 s needs 1 s before it"),
    (["tone", "--switch-on", "3", "--duration", "3.5"], "more than 1 s after it before --duration = 3.5 s"),
    (["study", "--jobs", "-3"], "--jobs = -3 is outside the allowed range [1, 256]"),
    (["study", "--jobs", "0"], "--jobs = 0 is outside the allowed range [1, 256]"),
])
def test_option_values_are_range_checked(argv, message, tmp_path, capsys):
    out = tmp_path / "out"
    code, err = _refused(capsys, simulate_cli.main, [*argv, "--preset", "coarse", "--out", str(out)])
    assert code == 2 and message in err and "Traceback" not in err
    assert not out.exists()                        # refused before any work


def test_out_must_be_a_writable_folder(tmp_path, capsys):
    a_file = tmp_path / "a_file"
    a_file.write_text("keep me")
    for out, message in ((a_file, "exists and is not a folder"), (a_file / "sub", "a parent of it is a file")):
        code, err = _refused(capsys, simulate_cli.main, ["run", "--preset", "coarse", "--out", str(out)])
        assert code == 2 and f"--out {out}: {message}" in err
    assert a_file.read_text() == "keep me"


def test_missing_out_is_created_before_the_run(tmp_path, capsys):
    out = tmp_path / "new" / "deeper"
    # a bad controller is found after --out is checked, before the plant is built
    code, err = _refused(capsys, simulate_cli.main, ["run", "--preset", "coarse", "--controller", "9", "--out", str(out)])
    assert code == 2 and out.is_dir() and not list(out.iterdir())


@pytest.mark.parametrize("flag", ["--params", "--control"])
def test_input_files_that_are_folders_or_not_text(flag, tmp_path, capsys):
    code, err = _refused(capsys, simulate_cli.main, ["run", "--preset", "coarse", flag, str(tmp_path),
                                                     "--out", str(tmp_path / "o")])
    assert code == 2 and f"{flag} {tmp_path}: is a folder" in err
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe\x00")
    code, err = _refused(capsys, simulate_cli.main, ["run", "--preset", "coarse", "--controller", "1",
                                                     flag, str(binary), "--out", str(tmp_path / "o")])
    assert code == 2 and f"{binary}: not a UTF-8 text file" in err
    code, err = _refused(capsys, model_cli.main, ["scene", "--preset", "coarse", "--params", str(tmp_path)])
    assert code == 2 and f"--params {tmp_path}: is a folder" in err


@pytest.mark.parametrize("table, line, key", [
    ("gearbox", "mgb_mass = 1e30", "gearbox.mgb_mass = 1e+30 is outside the allowed range (0, 10000] kg"),
    ("sarib", "strut_stiffness = 1e30", "sarib.strut_stiffness = 1e+30 is outside the allowed range [100000, 1e+10] N/m"),
    ("engines", "mass = 1e30", "engines.mass = 1e+30 is outside the allowed range (0, 2000] kg"),
    ("rotor_load", "amplitudes = [0.0, 0.0, 1e30, 0.0, 0.0, 0.0]", "rotor_load.amplitudes[2] = 1e+30"),
])
def test_implausible_masses_and_stiffnesses(table, line, key, tmp_path, capsys):
    params = tmp_path / "p.toml"
    params.write_text(f"[{table}]\n{line}\n")
    code, err = _refused(capsys, simulate_cli.main, ["run", "--preset", "coarse", "--params", str(params),
                                                     "--out", str(tmp_path / "o")])
    assert code == 2 and f"{params}: {key}" in err, err
    assert not list((tmp_path / "o").glob("*.npz"))


@pytest.mark.slow
def test_unreachable_sarib_tuning_is_a_message(coarse_plant, tmp_path, capsys):
    params = tmp_path / "p.toml"
    params.write_text("[sarib]\nleaf_translation_stiffness = [5.0e7, 1.0e9]\n")
    code, err = _refused(capsys, model_cli.main, ["modes", "--preset", "coarse", "--params", str(params),
                                                  "--no-nonlinear"])
    assert code == 2 and "antiresonance_hz = 17.0 cannot be reached" in err and "Traceback" not in err


def test_internal_error_is_exit_1_with_traceback_behind_debug(monkeypatch, capsys):
    def broken(args):
        raise ValueError("an internal bug")
    monkeypatch.setattr(model_cli, "cmd_scene", broken)
    code, err = _refused(capsys, model_cli.main, ["scene", "--preset", "coarse"])
    assert code == 1 and "internal error: ValueError: an internal bug" in err and "--debug" in err
    assert "Traceback" not in err
    code, err = _refused(capsys, model_cli.main, ["scene", "--preset", "coarse", "--debug"])
    assert code == 1 and "Traceback" in err and "an internal bug" in err
    monkeypatch.setattr(simulate_cli, "cmd_run", broken)
    code, err = _refused(capsys, simulate_cli.main, ["run", "--preset", "coarse", "--out", "/tmp/davi-unused-out"])
    assert code == 1 and "internal error: ValueError: an internal bug" in err
