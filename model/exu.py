"""The one place that imports Exudyn, so the module choice (normal or AVX2 'fast') is made once."""
from __future__ import annotations

import contextlib
import io
import sys


def load_exudyn(fast: bool | None = None):
    """Import and return the ``exudyn`` module with its console output off.

    ``fast=True`` selects Exudyn's AVX2 build (same results, no range checks) when Exudyn is
    imported for the first time in this process; ``None`` leaves the choice to the
    ``EXUDYN_MODULE`` environment variable. Asking for the other build once one is loaded
    raises, since a process can hold only one.
    """
    first = "exudyn" not in sys.modules
    if first and fast is not None:
        sys.exudynFast = bool(fast)
    with contextlib.redirect_stdout(io.StringIO()):
        import exudyn
    if fast is not None and is_fast(exudyn) != bool(fast) and not first:
        raise RuntimeError(f"Exudyn's {'fast' if is_fast(exudyn) else 'normal'} build is already "
                           f"loaded in this process; run a new process for solver.fast_module = {fast}")
    exudyn.config.printToConsole = False
    return exudyn


def is_fast(exudyn_module) -> bool:
    """True when the AVX2 ('fast') build is the one loaded."""
    return getattr(exudyn_module, "_compiledModuleName", "") == "exudynCPPfast"
