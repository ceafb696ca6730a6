"""Compiled kernels: numba's ``njit`` with an explicit signature and numba's disk cache.

The kernels are the per-block arithmetic of the linear engine (model/engine_block.py) and of the
hub-load estimator (control/laws/estimator/kernel.py): a few hundred small products per block, which
as numpy calls cost more in the interpreter than in arithmetic. Each has a numpy counterpart that
the tests hold it to (the single-step loops, which take the same steps one at a time).

A kernel is compiled for its signature when its module is imported, or loaded from numba's cache:
``$NUMBA_CACHE_DIR`` if set, else ``$DAVI_CACHE/numba``, in a sub-folder named by a digest of the
kernels' sources (numba checks a cached kernel against its own file only, and a kernel that calls
kernels of other files, control/laws/estimator/stretch.py, holds their compiled code too). The folder is
private (0700): numba's index is a pickle. A process that forks workers (the linear study's local
cluster) hands them the compiled code.

A cache folder that cannot be written, or a damaged entry, costs a compilation, never a wrong kernel:
the kernels are then compiled without the cache, and the reason is printed once with its remedy.
"""
from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

import numba

from .params_base import ParameterError
from .paths import cache_dir, private_folder

FASTMATH = {"reassoc", "contract"}

_ROOT = Path(__file__).resolve().parent.parent
_said: set = set()


def kernel_files() -> list[Path]:
    """The source files of model/ and control/ (and their sub-packages) that define a kernel."""
    return [path for folder in ("model", "control") for path in sorted((_ROOT / folder).rglob("*.py"))
            if b"@kernel(" in path.read_bytes()]


def kernel_sources_digest() -> str:
    """A digest of every source file of davi's kernels and of this one (the module docstring)."""
    here = Path(__file__).resolve()
    digest = hashlib.sha256(here.read_bytes() + numba.__version__.encode())
    for path in kernel_files():
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:16]


def _say(message: str) -> None:
    if message not in _said:
        _said.add(message)
        print(f"kernels: {message}", file=sys.stderr, flush=True)


def kernel_cache_folder() -> Path | None:
    """The folder of numba's cache for davi's kernels (the module docstring), created private; None,
    with the reason printed, when it cannot be used."""
    root = os.environ.get("NUMBA_CACHE_DIR")
    try:
        folder = private_folder((Path(root) if root else cache_dir() / "numba") / kernel_sources_digest(),
                                "numba's kernel cache folder")
        if not os.access(folder, os.W_OK | os.X_OK):
            raise ParameterError(f"numba's kernel cache folder {folder} is not writable: make it writable "
                                 "or set NUMBA_CACHE_DIR (or DAVI_CACHE) to a folder you can write")
    except ParameterError as exc:
        _say(f"{exc}; the kernels are compiled without the cache")
        return None
    return folder


_FOLDER = kernel_cache_folder()
if _FOLDER is not None:
    numba.config.CACHE_DIR = str(_FOLDER)      # numba's cache locator reads it when a kernel is defined

__all__ = ["kernel"]


def kernel(signature: str):
    """Decorator: the function compiled by numba for ``signature`` (numba type string), cached on disk;
    compiled anew without the cache when a cache entry cannot be read (the reason printed once)."""
    def compile_(function):
        if _FOLDER is None:
            return numba.njit(signature, nogil=True, fastmath=FASTMATH)(function)
        try:
            return numba.njit(signature, cache=True, nogil=True, fastmath=FASTMATH)(function)
        except Exception as exc:        # noqa: BLE001 - a damaged index or data file (pickle, EOF, OSError)
            compiled = numba.njit(signature, nogil=True, fastmath=FASTMATH)(function)    # a real error: raised
            _say(f"numba's cache entry of {function.__name__} in {_FOLDER} cannot be read "
                 f"({type(exc).__name__}: {exc}); compiled without the cache (delete the folder to mend it)")
            return compiled
    return compile_
