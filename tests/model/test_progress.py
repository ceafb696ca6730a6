"""Progress lines on stderr: the last line of a run once, a heartbeat during long offline steps."""
from __future__ import annotations

import time

from davi.model.progress import heartbeat
from davi.model.simulate import Progress


def _lines(capsys) -> list[str]:
    captured = capsys.readouterr()
    assert captured.out == ""                      # progress never goes to stdout
    return captured.err.splitlines()


def test_final_progress_line_is_printed_once(capsys):
    bar = Progress("run", 1.0, "lines")
    for k in range(1, 2001):                       # the hook's last call is at t = duration
        bar.update(k * 0.0005)
    bar.update(1.0, force=True)                    # what simulate() does after the solver returns
    lines = _lines(capsys)
    assert len(lines) == 10 and sum("t = 1.00/1.00" in ln for ln in lines) == 1


def test_forced_final_line_when_the_hook_stopped_short(capsys):
    bar = Progress("run", 1.0, "lines")
    for k in range(1, 1990):
        bar.update(k * 0.0005)
    bar.update(1.0, force=True)
    lines = _lines(capsys)
    assert len(lines) == 10 and lines[-1].startswith("run: t = 1.00/1.00 s")


def test_heartbeat_reports_while_the_block_runs_and_stops_after():
    seen = []
    with heartbeat(seen.append, "fuselage: reduction", every=0.05):
        time.sleep(0.4)                            # about 8 beats; at least 2 on a loaded machine
    count = len(seen)
    time.sleep(0.15)
    assert count >= 2 and len(seen) == count       # none after the block
    assert seen[0].startswith("fuselage: reduction: still running, ")
