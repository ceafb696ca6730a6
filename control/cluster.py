"""Runs as Dask tasks: on a local cluster sized to the cores, or on an existing cluster.

Each task is :func:`davi.control.runs.run_one` on one :class:`RunSpec`: it writes its own result
file (on a remote cluster the output folder must be on a file system the workers share) and
returns a small summary. Failures are reported with the run's parameters and do not stop the
others; Ctrl-C cancels the tasks still pending and keeps the finished ones.
"""
from __future__ import annotations

import contextlib
import logging
import signal
import threading
import time

CONNECT_TIMEOUT_S = 5.0


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int = 1, closing: list | None = None):
    """A ``distributed.Client``: on the cluster at ``scheduler``, or on a new LocalCluster of
    ``workers`` single-threaded worker processes that is closed on exit.

    ``closing``: a list that gets the thread closing the local cluster, which then runs in the
    background (stopping the worker processes takes about a second: the caller writes its tables
    and figures meanwhile and joins the thread at the end); None: closed before the exit returns."""
    from distributed import Client, LocalCluster
    from davi.model.params_base import ParameterError
    if scheduler:
        try:
            client = Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s")
        except (OSError, TimeoutError, ValueError, TypeError) as exc:
            raise ParameterError(f"--scheduler {scheduler}: no Dask scheduler answers there within "
                             f"{CONNECT_TIMEOUT_S:g} s ({exc}); start one with `dask scheduler` "
                             "and `dask worker ADDRESS`, or leave --scheduler out for a local cluster") from None
        with client:
            yield client
        return
    if workers < 1:
        raise ParameterError(f"--jobs = {workers}: the local cluster needs at least 1 worker")
    # the workers ignore Ctrl-C (inherited SIG_IGN): the client cancels their tasks and closes them
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        # no dashboard; the scheduler's health endpoint on a free port rather than 8787
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None, silence_logs=logging.ERROR,
                               scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"})
    finally:
        signal.signal(signal.SIGINT, previous)
    if closing is None:
        with cluster, Client(cluster) as client:
            yield client
        return
    try:
        with Client(cluster) as client:
            yield client
    finally:
        closer = threading.Thread(target=cluster.close, name="davi-close-cluster")
        closer.start()
        closing.append(closer)


def _failed(spec, exc: BaseException) -> dict:
    return {"label": spec.label, "path": None, "status": f"failed: {type(exc).__name__}: {exc}",
            "parameters": spec.parameters(), "wall_time_s": 0.0}


def run_tasks(client, specs: list, log=print, meanwhile=None) -> tuple[list[dict], bool]:
    """Run ``specs`` as tasks on ``client``; (one summary per spec in the order given, interrupted by Ctrl-C?).

    ``meanwhile``: a function called once the tasks are submitted (this process's own work while the
    workers compute, e.g. the figures' preparation); an exception in it is logged, not raised.

    A summary without ``path`` is a run without a result: ``status`` says "failed: ..." (with the
    run's ``parameters``) or "cancelled"."""
    from distributed import as_completed
    from davi.control.runs import run_one
    done: dict[str, dict] = {}
    interrupted = False
    t0 = time.perf_counter()
    futures = {client.submit(run_one, s, key=f"davi-run-{s.label}-{time.time_ns():x}", pure=False): s
               for s in specs}
    try:
        if meanwhile is not None:
            try:
                meanwhile()
            except Exception as exc:           # noqa: BLE001 - the runs matter more; the step is retried later
                log(f"while the runs are computed: {type(exc).__name__}: {exc}")
        for fut in as_completed(list(futures)):
            spec = futures[fut]
            try:
                info = fut.result()
            except Exception as exc:            # the task raised: report it, keep the others going
                info = _failed(spec, exc)
                log(f"run {spec.label} failed with parameters {spec.parameters()}: {type(exc).__name__}: {exc}")
            done[spec.label] = info
            elapsed = time.perf_counter() - t0
            left = elapsed / len(done) * (len(specs) - len(done))
            log(f"[{len(done)}/{len(specs)}] {info['label']}: {info['status']} ({info['wall_time_s']:.1f} s); "
                f"study {100 * len(done) / len(specs):.0f} % after {elapsed:.1f} s, about {left:.0f} s left")
            for w in info.get("warnings", []):
                log(f"  warning ({info['label']}): {w}")
    except KeyboardInterrupt:
        interrupted = True
        pending = [f for f, s in futures.items() if s.label not in done]
        client.cancel(pending)
        log(f"interrupted: cancelled {len(pending)} run(s), keeping {len(done)} finished")
    infos = [done.get(s.label, {"label": s.label, "path": None, "status": "cancelled",
                                "parameters": s.parameters(), "wall_time_s": 0.0}) for s in specs]
    return infos, interrupted
