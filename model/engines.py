"""The engines a run can step with, and the check of an ``--engine`` value (light: no model code,
so a command checks its input before it imports the engines)."""
from __future__ import annotations

from .params_base import ParameterError

ENGINES = ("exudyn", "linear")


def check_engine(engine: str) -> str:
    """``engine`` itself, or a ParameterError (bad input) naming the allowed engines."""
    if engine not in ENGINES:
        raise ParameterError(f"unknown engine {engine!r}: choose one of {', '.join(ENGINES)} (--engine)")
    return engine
