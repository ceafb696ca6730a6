"""davi-view entry point: scene discovery, messages, port reporting."""
from __future__ import annotations

import re
import socket
import subprocess
import sys
import textwrap

from davi.viewer import cli


def _fake_python(tmp_path, body: str):
    script = tmp_path / "fake_python"
    script.write_text("#!/bin/sh\n" + textwrap.dedent(body))
    script.chmod(0o755)
    return str(script)


def test_producer_progress_and_last_line(tmp_path, monkeypatch, capsys, case):
    monkeypatch.setattr(sys, "executable", _fake_python(tmp_path, f"""\
        echo "args: $*"
        echo "meshing fuselage..."
        echo "{case[0]}"
    """))
    assert cli.produce_scene("coarse") == case[0]
    out = capsys.readouterr().out
    assert "args: -I -m davi.model.cli scene --preset coarse" in out and "meshing fuselage" in out


def test_producer_failure_is_reported(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sys, "executable", _fake_python(tmp_path, "echo working; exit 3\n"))
    assert cli.main(["--preset", "coarse", "--port", "0"]) == 2
    err = capsys.readouterr().err
    assert "scene producer failed (exit code 3)" in err and "--scene PATH" in err


def test_bad_scene_file(tmp_path, capsys):
    bad = tmp_path / "scene_x.npz"
    bad.write_bytes(b"garbage")
    assert cli.main(["--scene", str(bad), "--port", "0"]) == 2
    assert "cannot show the scene" in capsys.readouterr().err


def test_main_serves_and_reports_problems(case, tmp_path, capsys):
    code = cli.main(["--scene", str(case[0]), "--results", str(tmp_path / "missing"),
                     "--port", "0", "--plain", "--duration", "0.3"])
    captured = capsys.readouterr()
    assert code == 0
    assert "results folder does not exist" in captured.err
    assert re.search(r"davi-view: serving on http://127\.0\.0\.1:\d+", captured.out)


def test_producer_gets_params(tmp_path, monkeypatch, case):
    monkeypatch.setattr(sys, "executable", _fake_python(tmp_path, f"""\
        echo "args: $*"
        echo "{case[0]}"
    """))
    params = tmp_path / "p.toml"
    params.write_text("")
    assert cli.produce_scene("coarse", params) == case[0]


def test_busy_port_is_refused(case, capsys):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        code = cli.main(["--scene", str(case[0]), "--port", str(port), "--duration", "0.2"])
    err = capsys.readouterr().err
    assert code == 2 and f"--port {port} on 127.0.0.1 is not free" in err and "--port 0" in err


def test_bad_port_and_open_host(case, capsys):
    assert cli.main(["--scene", str(case[0]), "--port", "70000"]) == 2
    assert "--port 70000: must be in [0, 65535]" in capsys.readouterr().err
    assert cli.main(["--scene", str(case[0]), "--host", "0.0.0.0", "--port", "0", "--plain", "--duration", "0.2"]) == 0
    captured = capsys.readouterr()
    assert "warning: --host 0.0.0.0 serves an unauthenticated page" in captured.err
    assert re.search(r"serving on http://0\.0\.0\.0:\d+", captured.out)


def test_internal_error_exit_1(case, monkeypatch, capsys):
    def broken(*a, **k):
        raise RuntimeError("viewer bug")
    from davi.viewer import results_store
    monkeypatch.setattr(results_store, "result_paths", broken)
    assert cli.main(["--scene", str(case[0]), "--port", "0"]) == 1
    err = capsys.readouterr().err
    assert "internal error: RuntimeError: viewer bug" in err and "Traceback" not in err
    assert cli.main(["--scene", str(case[0]), "--port", "0", "--debug"]) == 1
    assert "Traceback" in capsys.readouterr().err


def test_console_script_runs(case):
    proc = subprocess.run([sys.executable, "-m", "davi.viewer.cli", "--scene", str(case[0]),
                           "--results", str(case[1]), "--port", "0", "--duration", "0.5"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "2 result(s)" in proc.stdout and "serving on http://127.0.0.1:" in proc.stdout


def test_viewer_never_imports_exudyn():
    code = ("import sys, davi.viewer.cli, davi.viewer.app, davi.viewer.artifacts; "
            "bad = [m for m in sys.modules if m.startswith(('exudyn', 'davi.model'))]; "
            "assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)
