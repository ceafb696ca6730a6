"""SIGINT and SIGTERM during a run: stop the solver at the next step and keep what was computed.

A command line wraps its work in :func:`handle_signals`. Outside a protected section a signal
raises :class:`Interrupted` at once (a mesh or a linearisation has nothing worth keeping); inside
:func:`deferred` (the time integration and the writing of its result) it only sets a flag that
the time stepper reads before each step (:func:`requested`): the run stops there, its partial
result is saved with status "interrupted at t = ...", and the command exits with 128 + the
signal number (130 after SIGINT, 143 after SIGTERM).
"""
from __future__ import annotations

import contextlib
import signal
import threading

SIGNALS = (signal.SIGINT, signal.SIGTERM)
_state = {"deferred": 0, "signum": None}


class Interrupted(KeyboardInterrupt):
    """The command was interrupted by ``signum``; exit with ``exit_code``."""

    def __init__(self, signum: int):
        super().__init__(f"interrupted by {signal.Signals(signum).name}")
        self.signum = signum
        self.exit_code = 128 + signum


def _handler(signum, frame):
    _state["signum"] = signum
    if _state["deferred"] == 0:
        raise Interrupted(signum)


@contextlib.contextmanager
def handle_signals():
    """Install the handlers (main thread only; elsewhere a no-op) for the duration of the block."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    reset()
    old = {s: signal.signal(s, _handler) for s in SIGNALS}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def reset() -> None:
    """No signal received, no protected section (a new command, or a process forked from one)."""
    _state.update(deferred=0, signum=None)


@contextlib.contextmanager
def deferred():
    """Inside the block a signal only sets the flag (see the module docstring)."""
    _state["deferred"] += 1
    try:
        yield
    finally:
        _state["deferred"] -= 1


def requested() -> int | None:
    """The signal received since :func:`handle_signals` began, or None."""
    return _state["signum"]


def raise_if_requested() -> None:
    if _state["signum"] is not None:
        raise Interrupted(_state["signum"])
