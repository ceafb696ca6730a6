"""Compiled kernels: numba's ``njit`` with an explicit signature, compiled (or loaded from numba's
on-disk cache) when the defining module is imported.

The kernels are the per-block arithmetic of the linear engine (model/engine_block.py) and of the
hub-load estimator (control/estimator_kernel.py): a few hundred small products per block, which
as numpy calls cost more in the interpreter than in arithmetic. Each has a numpy counterpart that
the tests hold it to (the single-step loops, which take the same steps one at a time).

Compiling at import, not at the first call, means that a process that forks workers (the linear
study's local cluster) hands them compiled code. numba's cache lives in davi's private cache
folder (``$DAVI_CACHE/numba/<digest of the kernels' sources>``, created 0700: its index is a pickle,
never read from a folder that others may write), so nothing generated lands in the source tree;
numba rebuilds it when a kernel's source or numba changes (:func:`kernel_sources_digest`).
"""
from __future__ import annotations

import os

from .params_base import ParameterError
from .paths import cache_dir


def kernel_sources_digest() -> str:
    """A digest of every source file of davi's kernels (the files of model/ and control/ that define
    one, and this one, which compiles them): the key of the numba cache's folder. numba checks a
    cached kernel against its own file only, and a kernel that calls kernels of other files
    (control/estimator_stretch.py) holds their compiled code too: any kernel source that changes
    starts a new folder."""
    import hashlib
    from pathlib import Path
    here = Path(__file__).resolve()
    root = here.parent.parent
    digest = hashlib.sha256(here.read_bytes())
    for folder in ("model", "control"):
        for path in sorted((root / folder).glob("*.py")):
            text = path.read_bytes()
            if b"@kernel(" in text:
                digest.update(path.name.encode() + b"\0" + text)
    return digest.hexdigest()[:16]


_CACHED = True
if "NUMBA_CACHE_DIR" not in os.environ:           # read by numba at its import
    try:
        os.environ["NUMBA_CACHE_DIR"] = str(cache_dir() / "numba" / kernel_sources_digest())
    except ParameterError:                          # the cache folder's users report it; here: compile anew
        _CACHED = False

import numba  # noqa: E402 - after its cache folder is set

__all__ = ["kernel"]


def kernel(signature: str):
    """Decorator: the function compiled for ``signature`` (numba type string), cached on disk."""
    return numba.njit(signature, cache=_CACHED, nogil=True, fastmath={"reassoc", "contract"})
