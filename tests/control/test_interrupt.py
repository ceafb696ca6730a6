"""SIGINT / SIGTERM during a single run: the solver stops at the next step, the partial result is
saved with its status, no temporary file is left, the exit code is 130 / 143, no traceback."""
from __future__ import annotations

import signal
import subprocess
import sys

import numpy as np
import pytest

from davi.model.results import SimulationResult

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_mid_run_saves_the_partial_result(coarse_plant, tmp_path, signum, code):
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "davi.control.cli", "run", "--preset", "coarse",
                             "--duration", "20", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = proc.stderr.readline()            # the first progress line: the run is under way
    assert "passive: t = " in first, first
    proc.send_signal(signum)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == code, (stdout, stderr)
    assert "Traceback" not in stderr and f"interrupted by {signal.Signals(signum).name}" in stderr
    res = SimulationResult.load(out / "passive.npz")
    status = res.meta["status"]
    assert status.startswith("interrupted at t = ")
    t_stop = float(status.split("=")[1].split()[0])
    assert 1.0 <= t_stop < 20.0 and abs(res.time[-1] - t_stop) < 0.01
    last_progress = [line for line in stderr.splitlines() if line.startswith("passive: t = ")][-1]
    t_progress = float(last_progress.split("t = ")[1].split("/")[0])
    assert abs(t_progress - t_stop) <= 0.01 and "/20.00 s" in last_progress   # the time reached, not 20.00/20.00
    assert np.all(np.isfinite(res.sensor_acc)) and len(res.time) > 100
    assert sorted(p.name for p in out.iterdir()) == ["passive.npz"]     # no temporary file
    assert res.meta["code_version"]["package"] and res.meta["parameters_hash"] and res.meta["plant_hash"]


def test_signal_while_writing_leaves_no_temporary_file(tmp_path, monkeypatch):
    """An exception (a signal outside the protected section) in the middle of the write."""
    from davi.model import cache
    calls = []

    def failing(fh):
        fh.write(b"partial")
        calls.append(1)
        raise KeyboardInterrupt
    with pytest.raises(KeyboardInterrupt):
        cache.write_atomic(tmp_path / "passive.npz", failing)
    assert calls and list(tmp_path.iterdir()) == []
