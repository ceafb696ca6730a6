"""Runs as Dask tasks: on a local cluster sized to the cores, or on an existing cluster.

Each task is :func:`davi.control.runs.run_one` on one :class:`RunSpec`: it writes its own result
file (on a remote cluster the output folder must be on a file system the workers share) and
returns a small summary. Failures are reported with the run's parameters and do not stop the
others; Ctrl-C cancels the tasks still pending and keeps the finished ones.
"""
from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
import signal
import sys
import threading
import time

CONNECT_TIMEOUT_S = 5.0
# forking is unsafe once these are loaded (their native thread pools and solver state): spawn then
NO_FORK_MODULES = ("exudyn", "ngsolve")
_FORKING = {"on": False}       # True while this process forks the local cluster's workers


def start_method() -> str:
    """How the local cluster starts its worker processes: "fork" where the platform has it and no
    module of ``NO_FORK_MODULES`` is loaded here, otherwise "spawn". A forked worker starts in
    about 0.05 s instead of 0.4 s and inherits this process's imports and the models it loaded
    (:func:`davi.control.study_warmup.warm_tasks`), so no worker imports or loads them again."""
    if "fork" not in multiprocessing.get_all_start_methods() or any(m in sys.modules for m in NO_FORK_MODULES):
        return "spawn"
    return "fork"


def single_thread_blas() -> None:
    """Limit the BLAS libraries loaded in this process to one thread (a worker per core;
    :mod:`davi.model.blas`)."""
    from davi.model.blas import set_threads
    set_threads(1)


def _after_fork_in_worker() -> None:
    """In a forked worker of the local cluster: default SIGTERM (the nanny's terminate ends it; the
    command's handlers are the parent's), SIGINT stays ignored, BLAS on one thread."""
    if not _FORKING["on"]:
        return
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    from davi.model import interrupt
    interrupt.reset()
    single_thread_blas()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork_in_worker)


def _local_cluster(workers: int):
    """A LocalCluster of ``workers`` single-threaded worker processes, forked when :func:`start_method` allows."""
    import dask
    from distributed import LocalCluster
    method = start_method()
    _FORKING["on"] = method == "fork"
    try:
        # the workers' statistical profiler (a thread sampling each task's stack every 10 ms, for the
        # dashboard a local cluster does not have) off
        with dask.config.set({"distributed.worker.multiprocessing-method": method,
                              "distributed.scheduler.worker-saturation": 1.0,
                              "distributed.worker.profile.enabled": False}):
            # no dashboard; the scheduler's health endpoint on a free port rather than 8787. Workers log
            # only critical errors: a task's failure comes back through its future, and a heartbeat that
            # meets the scheduler closing (a study interrupted by Ctrl-C) is no error of the study
            return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                dashboard_address=None, silence_logs=logging.CRITICAL,
                                scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"})
    finally:
        _FORKING["on"] = False


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int = 1, closing: list | None = None):
    """A ``distributed.Client``: on the cluster at ``scheduler``, or on a new LocalCluster of
    ``workers`` single-threaded worker processes that is closed on exit.

    ``closing``: a list that gets the thread closing the local cluster, which then runs in the
    background (stopping the worker processes takes about a second: the caller writes its tables
    and figures meanwhile and joins the thread at the end); None: closed before the exit returns."""
    from distributed import Client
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
    # its workers take the cores: this process's BLAS on one thread meanwhile (idle OpenBLAS threads
    # spin on the cores the workers compute on; model/blas.py)
    from davi.model.blas import one_thread
    with one_thread(), _local_client(workers, closing) as client:
        yield client


@contextlib.contextmanager
def _local_client(workers: int, closing: list | None):
    """:func:`dask_client`'s local cluster and its client."""
    from distributed import Client
    # the workers ignore Ctrl-C (inherited SIG_IGN): the client cancels their tasks and closes them
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        cluster = _local_cluster(workers)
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


# Task order: Dask starts the queued tasks of a group highest priority first, one per worker thread
# at a time (the local cluster's worker-saturation 1.0), so the long tasks do not end the study alone
LONG_RUN_PRIORITY, RUN_PRIORITY, SHORT_TASK_PRIORITY = 2, 1, 0


def task_key(label: str) -> str:
    """A unique task key in the group "davi-study" (one group: Dask queues its tasks on the
    scheduler and hands them out by priority as the workers free up)."""
    return f"davi-study-{time.time_ns()}-{label}"


def run_tasks(client, specs: list, log=print, meanwhile=None, on_result=None) -> tuple[list[dict], bool]:
    """Run ``specs`` as tasks on ``client``; (one summary per spec in the order given, interrupted by Ctrl-C?).

    ``meanwhile``: a function called once the tasks are submitted (this process's own work while the
    workers compute, e.g. the figures' preparation); an exception in it is logged, not raised.
    ``on_result``: called with the summary of each run that saved a result, as it comes.

    A summary without ``path`` is a run without a result: ``status`` says "failed: ..." (with the
    run's ``parameters``) or "cancelled"."""
    from distributed import as_completed
    from davi.control.runs import run_one
    done: dict[str, dict] = {}
    interrupted = False
    t0 = time.perf_counter()
    # controlled runs (the long ones) first, submitted first too (a group's first few tasks are not
    # queued but sent at once): the short ones then fill the workers' last gaps
    def priority(spec) -> int:
        return RUN_PRIORITY if spec.controller_id is None else LONG_RUN_PRIORITY
    futures = {client.submit(run_one, s, key=task_key(s.label), pure=False, priority=priority(s)): s
               for s in sorted(specs, key=priority, reverse=True)}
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
            if on_result is not None and info.get("path"):
                on_result(info)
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
