"""The study's optimal bounds, one per controller (:func:`davi.control.study.bound_entry`), as Dask
tasks beside its runs (:func:`submit_bounds`, :func:`gather_bounds`). A failing bound is reported
with its controller and the others are kept; after Ctrl-C only those already computed are.
"""
from __future__ import annotations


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
