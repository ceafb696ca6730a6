"""Where generated artifacts live (never in git): the cache of reductions, linearisations, scenes."""
from __future__ import annotations

import os
import stat
from pathlib import Path

from .params_base import ParameterError


def private_folder(path: Path, what: str = "cache folder") -> Path:
    """``path`` created 0700 if missing; a :class:`ParameterError` with the remedy when it is not a
    folder, or when another user owns it or may write to it (they could plant entries)."""
    try:
        path.mkdir(mode=0o700, parents=True, exist_ok=True)
        st = path.stat()
    except (FileExistsError, NotADirectoryError):
        raise ParameterError(f"{what} {path} is not a folder: set DAVI_CACHE to a folder") from None
    except OSError as exc:
        raise ParameterError(f"{what} {path} cannot be created ({exc.strerror}): set DAVI_CACHE "
                             "to a folder you can write") from None
    if not stat.S_ISDIR(st.st_mode):
        raise ParameterError(f"{what} {path} is not a folder: set DAVI_CACHE to a folder")
    if st.st_uid != os.getuid():
        raise ParameterError(f"{what} {path} belongs to another user (uid {st.st_uid}): "
                             "set DAVI_CACHE to a folder of your own")
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        raise ParameterError(f"{what} {path} is writable by other users (mode {stat.S_IMODE(st.st_mode):o}); "
                             f"run `chmod go-w {path}` (or `chmod 700 {path}`) or set DAVI_CACHE to a private folder")
    return path


def cache_dir() -> Path:
    """``$DAVI_CACHE`` if set, else ``~/.cache/davi``; created 0700 on first use, refused when other
    users may write to it."""
    return private_folder(Path(os.environ.get("DAVI_CACHE") or Path.home() / ".cache" / "davi"))


def data_dir() -> Path:
    """The packaged default parameter files (``data/`` in the source tree)."""
    from importlib.resources import files
    return Path(str(files("davi.data")))
