"""What the command lines share: typed option values, the output folder, and the one rule for errors.

- Option values go through the same typed range checks as the TOML files (:func:`field_type`
  reads a dataclass field's unit and range), so ``--duration nan`` or ``--frequency -5`` stop
  at parsing, before any work.
- ``--out`` is created if missing and must be a writable folder (:func:`output_folder`), checked
  before the run instead of losing its result.
- Bad input is :class:`~davi.model.params_base.ParameterError`: its message only, exit 2. Anything
  else is an internal error: its own message, the traceback with ``--debug``, exit 1
  (:func:`run_main`). SIGINT/SIGTERM exit 130/143 without a traceback (model/interrupt.py).
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import tempfile
import traceback
from pathlib import Path
from typing import Callable

from .params_base import ParameterError, check_value

EXIT_BAD_INPUT, EXIT_INTERNAL, EXIT_SIGINT = 2, 1, 130


def field_type(cls, name: str, flag: str) -> Callable[[str], float | int]:
    """An argparse ``type=`` that parses ``flag``'s text and checks it against field ``name`` of
    dataclass ``cls`` (its kind, unit and range, as in the TOML)."""
    return value_type({f.name: f.metadata for f in dataclasses.fields(cls)}[name], flag)


def value_type(meta, flag: str) -> Callable[[str], float | int]:
    """An argparse ``type=`` checking against field metadata (``params_base.quantity(...)``/
    ``integer(...)`` of an option that has no TOML key, e.g. ``--jobs``)."""
    meta = getattr(meta, "metadata", meta)

    def parse(text: str):
        try:
            value = int(text) if meta["kind"] == "int" else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} must be {'an integer' if meta['kind'] == 'int' else 'a number'}, "
                                             f"got {text!r}") from None
        try:
            return check_value(value, meta, flag)
        except ParameterError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    return parse


def output_folder(path: str | Path, flag: str = "--out") -> Path:
    """``path`` created if missing; a ParameterError unless it is a folder this process can write."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ParameterError(f"{flag} {path}: exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path, prefix=".davi-write-check-"):
            pass
    except (FileExistsError, NotADirectoryError):
        raise ParameterError(f"{flag} {path}: a parent of it is a file, not a folder") from None
    except OSError as exc:
        raise ParameterError(f"{flag} {path}: cannot write there ({exc.strerror})") from None
    return path


def input_file(path: str | Path | None, flag: str) -> str | None:
    """``path`` if it names a readable file; a ParameterError naming ``flag`` and the path otherwise."""
    if path is None:
        return None
    p = Path(path)
    if p.is_dir():
        raise ParameterError(f"{flag} {p}: is a folder, expected a TOML file")
    if not p.exists():
        raise ParameterError(f"{flag} {p}: no such file")
    if not os.access(p, os.R_OK):
        raise ParameterError(f"{flag} {p}: not readable (permissions)")
    return str(p)


def add_debug(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--debug", action="store_true", help="show the traceback of an internal error (default: off)")


def run_main(prog: str, command: Callable[[], int], debug: bool) -> int:
    """Run ``command()`` with the error rule of the module docstring; returns the exit code."""
    from . import interrupt
    try:
        with interrupt.handle_signals():
            code = command()
            interrupt.raise_if_requested()
            return code
    except ParameterError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except interrupt.Interrupted as exc:
        print(f"{prog}: {exc}; what was computed is saved", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_SIGINT
    except Exception as exc:  # noqa: BLE001 - the one place internal errors are reported
        if debug:
            traceback.print_exc()
        print(f"{prog}: internal error: {type(exc).__name__}: {exc}"
              + ("" if debug else " (run with --debug for the traceback)"), file=sys.stderr)
        return EXIT_INTERNAL
