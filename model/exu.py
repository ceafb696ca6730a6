"""The one place that imports Exudyn, so the module choice (normal or AVX2 'fast') is made once."""
from __future__ import annotations

import contextlib
import io
import sys


def load_exudyn(fast: bool = False):
    """Import and return the ``exudyn`` module with its console output off.

    ``fast=True`` selects Exudyn's AVX2 build (same results, no range checks) when Exudyn is
    imported for the first time in this process; ``False`` leaves the choice to the
    ``EXUDYN_MODULE`` environment variable (``fast`` selects the AVX2 build too). A process
    holds one build: once the normal one is loaded, asking for the fast one keeps the normal
    one (same results, slower); :func:`is_fast` tells which runs, results record it.
    """
    first = "exudyn" not in sys.modules
    if first and fast:
        sys.exudynFast = True
    with contextlib.redirect_stdout(io.StringIO()):
        import exudyn
    exudyn.config.printToConsole = False
    return exudyn


def is_fast(exudyn_module) -> bool:
    """True when the AVX2 ('fast') build is the one loaded."""
    return getattr(exudyn_module, "_compiledModuleName", "") == "exudynCPPfast"
