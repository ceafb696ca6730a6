"""Progress of long offline steps (meshing, reduction, full-FE check): a heartbeat line through ``log``."""
from __future__ import annotations

import contextlib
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
