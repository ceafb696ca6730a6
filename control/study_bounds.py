"""The study's optimal bounds, one per controller (:func:`davi.control.study.bound_entry`), beside its runs.

On the local cluster a process forked from the command once its warm-up is done computes them
(:class:`BoundsProcess`): it inherits the linear model, the compiled kernels and the secondary
paths the warm-up loaded, and it takes the core that the command's own start (Dask's import, the
cluster's start) leaves idle, where as tasks they came after the runs, on the workers, at the end
of the study. On an existing cluster, or where the command may not fork (no fork on the platform,
or Exudyn loaded: the Exudyn engine's study), they are Dask tasks (:func:`submit_bounds`,
:func:`gather_bounds`). Either way a failing bound is reported with its
controller and the others are kept; after Ctrl-C only those already computed are.
"""
from __future__ import annotations

import multiprocessing
import os
import signal

BOUNDS_NICENESS = 10     # the bounds' process's scheduling priority below the command's (os.nice)


def submit_bounds(client, compute, controllers, key, priority) -> dict:
    """{controller id: future} of ``compute(controller id)`` as Dask tasks (``key(label)``: a task key)."""
    return {cid: client.submit(compute, cid, pure=False, key=key(f"bound-{cid}"), priority=priority)
            for cid in controllers}


def gather_bounds(client, futures: dict, interrupted: bool, log=print) -> tuple[dict, bool]:
    """({controller id: bound entry} of the bound tasks that succeeded, interrupted?); failures are
    reported, and after (or on) Ctrl-C only the finished ones are kept."""
    bounds = {}
    try:
        for cid, fut in futures.items():
            if interrupted and fut.status != "finished":
                continue
            try:
                bounds[cid] = fut.result()
            except Exception as exc:
                _failed(log, cid, f"{type(exc).__name__}: {exc}")
    except KeyboardInterrupt:
        interrupted = True
    client.cancel([f for f in futures.values() if not f.done()])
    return bounds, interrupted


def _failed(log, cid: str, why: str) -> None:
    log(f"optimal bound of controller {cid} failed: {why}")


class BoundsProcess:
    """``compute(controller id)`` for each of ``controllers`` in a forked process, started at once;
    :meth:`gather` collects them. Ctrl-C or SIGTERM end it (the command keeps what came); the
    process is a daemon, ended with the command in any case."""

    def __init__(self, compute, controllers):
        context = multiprocessing.get_context("fork")
        self.controllers = tuple(controllers)
        self.connection, child_end = context.Pipe(duplex=False)
        self.process = context.Process(target=_bounds_child, args=(child_end, compute, self.controllers),
                                       name="davi-bounds", daemon=True)
        self.process.start()
        child_end.close()
        self.received: dict = {}       # {controller id: ("ok", entry) | ("error", why)}

    @classmethod
    def start(cls, compute, controllers) -> "BoundsProcess | None":
        """A started process, or None where there is no controller or the command may not fork
        (:func:`davi.control.cluster.start_method`: the platform cannot, or Exudyn or NGsolve is
        loaded, as after the Exudyn engine's plant is built)."""
        from davi.control.cluster import start_method
        if not controllers or start_method() != "fork":
            return None
        return cls(compute, controllers)

    def gather(self, interrupted: bool, log=print) -> tuple[dict, bool]:
        """({controller id: bound entry} of those that succeeded, interrupted?) as :func:`gather_bounds`
        answers: failures reported; after (or on) Ctrl-C only those already received are kept. The
        process has ended when it returns."""
        try:
            while len(self.received) < len(self.controllers) and (not interrupted or self.connection.poll()):
                try:
                    cid, kind, value = self.connection.recv()
                except (EOFError, OSError):
                    self.process.join()
                    for cid in self.controllers if not interrupted else ():   # (ended by the Ctrl-C)
                        self.received.setdefault(cid, ("error", f"the bounds' process ended before it "
                                                                f"(exit code {self.process.exitcode})"))
                    break
                self.received[cid] = (kind, value)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            self.close()
        bounds = {}
        for cid in self.controllers:
            kind, value = self.received.get(cid, (None, None))
            if kind == "ok":
                bounds[cid] = value
            elif kind == "error":
                _failed(log, cid, value)
        return bounds, interrupted

    def close(self) -> None:
        """End the process (now, if it still computes)."""
        if self.process.is_alive():
            self.process.terminate()
        self.process.join()
        self.connection.close()


def _bounds_child(connection, compute, controllers) -> None:
    """:class:`BoundsProcess`'s work: each controller's bound, or why it failed, sent as it is done."""
    for sig in (signal.SIGINT, signal.SIGTERM):       # the command's handlers, which keep its results, are its own
        signal.signal(sig, signal.SIG_DFL)
    try:                                  # the idle core's work: it gives way to the command's start and the runs
        os.nice(BOUNDS_NICENESS)
    except OSError:
        pass
    for cid in controllers:
        try:
            answer = ("ok", compute(cid))
        except Exception as exc:           # noqa: BLE001 - reported by the command, with its controller
            answer = ("error", f"{type(exc).__name__}: {exc}")
        connection.send((cid, *answer))
    connection.close()
