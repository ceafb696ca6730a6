"""Progress of long offline steps (meshing, reduction, full-FE check): a heartbeat line through ``log``;
and a run's progress on stderr (:class:`Progress`)."""
from __future__ import annotations

import contextlib
import sys
import threading
import time

HEARTBEAT_S = 10.0    # seconds between two "still running" lines


@contextlib.contextmanager
def heartbeat(log, what: str, every: float = HEARTBEAT_S):
    """Inside the block, ``log("<what>: still running, N s")`` every ``every`` seconds from a daemon thread.

    ``log`` is the caller's progress callback (the command-line tools send it to stderr)."""
    stop = threading.Event()
    start = time.monotonic()

    def beat():
        while not stop.wait(every):
            log(f"{what}: still running, {time.monotonic() - start:.0f} s")

    thread = threading.Thread(target=beat, name="davi-heartbeat", daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


class Progress:
    """Progress on stderr: a bar redrawn twice a second on a terminal, a line per 10 % otherwise."""

    def __init__(self, label: str, t_end: float, enabled: bool | str):
        self.label, self.t_end, self.enabled = label, t_end, bool(enabled) and t_end > 0
        self.start = self.last = time.monotonic()
        self.tty = sys.stderr.isatty() and enabled != "lines"
        self.next_tenth = 1
        self.next_check = 0.0

    def update(self, t: float, force: bool = False):
        if not self.enabled or (t < self.next_check and not force):
            return
        self.next_check = t + 0.01 * self.t_end          # the clock is read at most 100 times a run
        now = time.monotonic()
        frac = min(max(t / self.t_end, 0.0), 1.0)
        if self.tty and (now - self.last >= 0.5 or force):
            self.last = now
            sys.stderr.write(f"\r{self.label} [{'#' * int(30 * frac):<30}] t = {t:6.2f}/{self.t_end:.2f} s"
                             f"  wall {now - self.start:6.1f} s" + ("\n" if force else ""))
        elif not self.tty and (frac * 10 >= self.next_tenth or (force and frac * 10 > self.next_tenth - 1)):
            self.next_tenth = int(frac * 10) + 1
            sys.stderr.write(f"{self.label}: t = {t:.2f}/{self.t_end:.2f} s, wall {now - self.start:.1f} s\n")
        sys.stderr.flush()
