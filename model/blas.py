"""The BLAS thread pool of this process (OpenBLAS, as numpy and scipy load it; numpy only).

The linear engine's loop is thousands of small products, which a second BLAS thread slows down
(its wake-up costs more than it shares); its output evaluation is a few large ones, which it
speeds up. :func:`one_thread` holds the pool to one thread for a block of code (also a whole study:
its own process, the figures' and the workers share the cores), :func:`released` gives the count
back inside such a block for a long computation the process does alone (a cache miss), and
:func:`set_threads` sets it for good (a study's worker process: one worker per core). An
environment variable set after numpy's import has no effect on it (a library loaded later reads
it), and a forked process inherits its parent's count, hence the library calls.
"""
from __future__ import annotations

import contextlib
import ctypes
import os

_SETTERS = ("openblas_set_num_threads", "scipy_openblas_set_num_threads",
            "scipy_openblas_set_num_threads64_", "openblas_set_num_threads64_")
_GETTERS = ("openblas_get_num_threads", "scipy_openblas_get_num_threads",
            "scipy_openblas_get_num_threads64_", "openblas_get_num_threads64_")
THREADS_VARIABLE = "OPENBLAS_NUM_THREADS"
_found: dict = {}          # library path -> (set, get), or None where it has neither


def _pools() -> list[tuple]:
    """(set, get) of each OpenBLAS library loaded in this process (the maps read at each call: a
    library loaded later, e.g. scipy's with scipy.linalg, is found then)."""
    try:
        with open("/proc/self/maps", encoding="utf-8") as fh:
            libs = {line.split()[-1] for line in fh if "openblas" in line.rsplit("/", 1)[-1] and ".so" in line}
    except OSError:
        libs = set()
    for path in sorted(libs - _found.keys()):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            _found[path] = None
            continue
        setter = next((getattr(lib, n) for n in _SETTERS if hasattr(lib, n)), None)
        getter = next((getattr(lib, n) for n in _GETTERS if hasattr(lib, n)), None)
        _found[path] = (setter, getter) if setter is not None and getter is not None else None
    return [_found[path] for path in sorted(libs) if _found[path] is not None]


def set_threads(n: int) -> None:
    """Every loaded OpenBLAS pool to ``n`` threads, for good (inside a :func:`one_thread` block also
    the count :func:`released` gives: a worker forked inside one keeps to ``n``)."""
    for setter, _ in _pools():
        setter(int(n))
    if _held:
        _held[0] = int(n)


# while a one_thread() block is active: [the thread count before its outermost one, released() depth]
_held: list[int] = []


@contextlib.contextmanager
def one_thread():
    """One BLAS thread inside the block, the previous counts restored after it; a library loaded
    inside the block (OpenBLAS reads OPENBLAS_NUM_THREADS when it loads) starts and stays with one."""
    pools = _pools()
    before = [getter() for _, getter in pools]
    env = os.environ.get(THREADS_VARIABLE)
    outermost = not _held
    if outermost:
        _held[:] = [max(before, default=1), 0]
    _set_all(1)
    try:
        yield
    finally:
        for (setter, _), n in zip(pools, before):
            setter(n)
        if env is None:
            os.environ.pop(THREADS_VARIABLE, None)
        else:
            os.environ[THREADS_VARIABLE] = env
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
    _set_all(_held[0])
    try:
        yield
    finally:
        _held[1] -= 1
        if _held[1] == 0:
            _set_all(1)


def _set_all(n: int) -> None:
    """Every loaded pool, and any loaded from now on, to ``n`` threads."""
    os.environ[THREADS_VARIABLE] = str(n)
    for setter, _ in _pools():
        setter(n)
