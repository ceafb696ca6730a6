"""The BLAS thread pools of this process (threadpoolctl).

The linear engine's loop is thousands of small products, which a second BLAS thread slows down
(its wake-up costs more than it shares); its output evaluation is a few large ones, which it
speeds up. :func:`one_thread` holds the pools to one thread for a block of code (also a whole study:
its own process and the workers share the cores), :func:`released` gives the count back inside
such a block for a long computation the process does alone (a cache miss), and
:func:`set_threads` sets it for good (a study's worker process: one worker per core).
"""
from __future__ import annotations

import contextlib

from threadpoolctl import ThreadpoolController

API = "blas"

# while a one_thread() block is active: [the thread count before its outermost one, released() depth]
_held: list[int] = []
_found: list = []       # the ThreadpoolController of the libraries found last (finding them: a few ms)


def _pools(find: bool = False):
    """The BLAS libraries loaded in this process: found anew with ``find`` (or the first time), else
    those found last (a library loaded since is not among them)."""
    if find or not _found:
        _found[:] = [ThreadpoolController()]
    return _found[0].select(user_api=API)


def threads() -> list[int]:
    """The thread count of each BLAS library loaded in this process."""
    return [pool["num_threads"] for pool in _pools(find=True).info()]


def set_threads(n: int) -> None:
    """Every loaded BLAS pool to ``n`` threads, for good (inside a :func:`one_thread` block also the
    count :func:`released` gives: a worker forked inside one keeps to ``n``)."""
    _pools(find=True).limit(limits=int(n))
    if _held:
        _held[0] = int(n)


@contextlib.contextmanager
def one_thread():
    """One BLAS thread inside the block, the previous counts restored after it (the libraries are
    looked for at the outermost block)."""
    outermost = not _held
    if outermost:
        _held[:] = [max(threads(), default=1), 0]
    try:
        with _pools().limit(limits=1):
            yield
    finally:
        if outermost:
            _held.clear()


@contextlib.contextmanager
def released():
    """Inside a :func:`one_thread` block: the count from before it for a long computation this
    process does alone (a cache miss, e.g. the plant's first build before a study's workers start),
    one thread again after it; outside such a block, nothing changes."""
    if not _held:
        yield
        return
    _held[1] += 1
    _pools().limit(limits=_held[0])
    try:
        yield
    finally:
        _held[1] -= 1
        if _held[1] == 0:
            _pools().limit(limits=1)
