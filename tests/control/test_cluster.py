"""Studies as Dask tasks: a scheduler and two workers started on 127.0.0.1 give the local results;
a failing run is reported with its parameters; a bad address fails fast; Ctrl-C keeps finished runs."""
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from davi.control.cluster import dask_client, run_tasks
from davi.control.study import study_specs
from davi.model.results import SimulationResult

pytestmark = pytest.mark.slow

DASK = str(Path(sys.executable).with_name("dask"))
ARRAYS = ("time", "sensor_acc", "error_signals", "actuator_force", "strut_force", "q", "qdd_second_moment")


@pytest.fixture(scope="module")
def remote_cluster(tmp_path_factory):
    """`dask scheduler` and two `dask worker` processes on 127.0.0.1; yields the scheduler address."""
    folder = tmp_path_factory.mktemp("dask")
    info = folder / "scheduler.json"
    common = ["--no-dashboard"]
    procs = [subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", "0", "--scheduler-file", str(info),
                               *common], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=folder)]
    try:
        deadline = time.monotonic() + 60
        while not info.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(info.read_text())["address"]
        for _ in range(2):
            procs.append(subprocess.Popen([DASK, "worker", address, "--host", "127.0.0.1", "--nthreads", "1",
                                           "--nworkers", "1", *common], stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL, cwd=folder, env=dict(os.environ)))
        from distributed import Client
        with Client(address, timeout="30s") as c:
            c.wait_for_workers(2, timeout=60)
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def specs(out: Path):
    s = study_specs(out, "coarse", controllers=("1", "5"), duration=1.0, progress=False, engine="linear")
    bad = s[1].__class__("controller_9", "9", str(out / "controller_9.npz"), preset="coarse", duration=1.0,
                         progress=False, engine="linear")
    return s + [bad]


def test_remote_cluster_gives_the_local_results_and_reports_a_failing_run(remote_cluster, tmp_path):
    local, remote = tmp_path / "local", tmp_path / "remote"
    logs = []
    with dask_client(None, 2) as client:
        infos_local, stopped = run_tasks(client, specs(local), log=logs.append)
    assert not stopped
    with dask_client(remote_cluster) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        infos_remote, stopped = run_tasks(client, specs(remote), log=logs.append)
    assert not stopped
    for infos in (infos_local, infos_remote):
        assert [i["label"] for i in infos] == ["passive", "controller_1", "controller_5", "controller_9"]
        assert [i["status"] for i in infos[:3]] == ["completed"] * 3
        failed = infos[3]
        assert failed["status"].startswith("failed: ParameterError: unknown controller '9'")
        assert failed["parameters"]["controller_id"] == "9" and failed["parameters"]["engine"] == "linear"
        assert failed["path"] is None
    assert any("controller_9 failed with parameters" in m for m in logs)
    for a, b in zip(infos_local[:3], infos_remote[:3]):
        ra, rb = SimulationResult.load(a["path"]), SimulationResult.load(b["path"])
        for name in ARRAYS:
            assert np.array_equal(getattr(ra, name), getattr(rb, name)), (a["label"], name)


FORKED_WORKER_PROBE = """
import os, signal, sys
import numpy
from davi.control import cluster
import davi.model.step_logic     # loaded here: a forked worker has it (and PARENT) without importing anything
assert cluster.start_method() == "fork", cluster.start_method()

def probe():
    return (os.getpid() != PARENT, signal.getsignal(signal.SIGTERM) == signal.SIG_DFL,
            signal.getsignal(signal.SIGINT) == signal.SIG_IGN, "davi.model.step_logic" in sys.modules)

if __name__ == "__main__":
    PARENT = os.getpid()
    with cluster.dask_client(None, 1) as client:
        print(client.submit(probe, pure=False).result())
    import exudyn  # noqa: F401
    print(cluster.start_method())
"""


def test_local_workers_are_forked_with_default_sigterm_and_ignored_sigint(tmp_path):
    """Without Exudyn or NGsolve loaded the local cluster forks its workers: they have this process's
    modules, SIGTERM ends them (the command's handler is not theirs), Ctrl-C is left to the command;
    once Exudyn is loaded the workers are spawned."""
    script = tmp_path / "probe.py"
    script.write_text(FORKED_WORKER_PROBE)
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.splitlines() == ["(True, True, True, True)", "spawn"], proc.stdout + proc.stderr[-2000:]


def test_unreachable_scheduler_fails_within_seconds(tmp_path, capsys):
    from davi.control.cli import main
    start = time.monotonic()
    code = main(["study", "--preset", "coarse", "--engine", "linear", "--scheduler", "tcp://127.0.0.1:1",
                 "--out", str(tmp_path)])
    elapsed = time.monotonic() - start
    err = capsys.readouterr().err
    assert code == 2
    assert "--scheduler tcp://127.0.0.1:1: no Dask scheduler answers there within 5 s" in err
    assert elapsed < 20.0
    assert not list(tmp_path.glob("*.npz"))


def test_ctrl_c_keeps_finished_runs_and_marks_the_missing(tmp_path):
    """SIGINT to the whole process group (what a terminal's Ctrl-C does) right after the first
    run has finished: exit 130, no traceback, finished results kept, study.json names the rest."""
    import signal
    cmd = [str(Path(sys.executable).with_name("davi-simulate")), "study", "--preset", "coarse", "--engine", "linear",
           "--jobs", "1", "--duration", "1", "--controllers", "1,2,3,4", "--out", str(tmp_path)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    seen = []
    for line in proc.stdout:
        seen.append(line)
        if line.startswith("[1/"):
            os.killpg(proc.pid, signal.SIGINT)
            break
    rest, err = proc.communicate(timeout=120)
    out = "".join(seen) + rest
    assert proc.returncode == 130, out + err
    assert "Traceback" not in err and "Traceback" not in out
    assert "interrupted: cancelled" in out
    study = json.loads((tmp_path / "study.json").read_text())
    assert study["interrupted"] is True
    status = {k: v["status"] for k, v in study["controllers"].items()}
    finished = [k for k, v in status.items() if v == "completed"]
    assert len(finished) >= 1 and len(study["missing_runs"]) >= 1
    assert len(finished) + len(study["missing_runs"]) == 5
    for label in study["missing_runs"]:
        assert status[label.removeprefix("controller_")] == "cancelled"
        assert "parameters" in study["controllers"][label.removeprefix("controller_")]
    for k in finished:
        assert (tmp_path / ("passive.npz" if k == "passive" else f"controller_{k}.npz")).exists()
