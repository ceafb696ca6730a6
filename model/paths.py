"""Where generated artifacts live (never in git): the cache of reductions, linearisations, scenes."""
from __future__ import annotations

import os
from pathlib import Path


def cache_dir() -> Path:
    """``$DAVI_CACHE`` if set, else ``~/.cache/davi``; created on first use."""
    path = Path(os.environ.get("DAVI_CACHE") or Path.home() / ".cache" / "davi")
    path.mkdir(parents=True, exist_ok=True)
    return path


def data_dir() -> Path:
    """The packaged default parameter files (``data/`` in the source tree)."""
    from importlib.resources import files
    return Path(str(files("davi.data")))
