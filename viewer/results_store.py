"""The results of a folder: listed from their headers, read when chosen, a few kept in memory.

Listing a folder reads each file's .npy headers and its meta (see
:func:`~davi.viewer.artifacts.read_result_header`), never its arrays, so a folder of
hundreds of runs lists in seconds; a bad file is skipped with a message naming it.
:class:`ResultStore` reads a run the first time it is shown and keeps the last few.
"""
from __future__ import annotations

import collections
import sys
import time
from pathlib import Path

from .artifacts import ArtifactError, Result, ResultHeader, load_result, other_plant, read_result_header

KEEP_RESULTS = 4          # runs kept in memory besides the passive one
PROGRESS_PERIOD_S = 2.0   # a listing that takes longer reports its progress this often


class LRU(collections.OrderedDict):
    """A dict that keeps its ``size`` most recently used entries."""

    def __init__(self, size: int):
        super().__init__()
        self.size = size

    def get_or_make(self, key, make):
        if key in self:
            self.move_to_end(key)
            return self[key]
        value = make()
        self[key] = value
        while len(self) > self.size:
            self.popitem(last=False)
        return value


def _order(label: str) -> tuple:
    return (label != "passive", label)


def result_paths(folder) -> tuple[list[Path], list[str]]:
    """The result files of ``folder`` (passive.npz first) and a problem if it is no folder.
    Non-npz files (study.json, PNGs), scene files and writers' hidden temporary files are left out."""
    if folder is None:
        return [], []
    folder = Path(folder)
    if not folder.is_dir():
        return [], [f"{folder}: results folder does not exist"]
    paths = [p for p in folder.glob("*.npz") if not p.name.startswith(("scene_", "."))]
    return sorted(paths, key=lambda p: (p.stem != "passive", p.name)), []


def read_headers(paths, scene, progress=None, deadline: float | None = None):
    """(headers sorted passive first then by label, problems, the paths not read) of ``paths``:
    a bad file is a problem naming it. Reading stops at time.monotonic() ``deadline`` (after at least
    one file); ``progress(done, total)`` is called every few seconds."""
    headers, problems = [], []
    last = time.monotonic()
    done = 0
    for done, path in enumerate(paths, 1):
        try:
            header = read_result_header(path, scene)
        except ArtifactError as exc:
            problems.append(str(exc))
            header = None
        except Exception as exc:  # noqa: BLE001 - one unreadable file must not stop the viewer
            problems.append(f"{path}: cannot be read ({type(exc).__name__}: {exc}); skipped")
            header = None
        if header is not None:
            headers.append(header)
            other = other_plant(header, scene)
            if other:
                problems.append(other)
        now = time.monotonic()
        if progress is not None and now - last >= PROGRESS_PERIOD_S:
            last = now
            progress(done, len(paths))
        if deadline is not None and now >= deadline:
            break
    headers.sort(key=lambda h: _order(h.label))
    return headers, problems, list(paths[done:])


def scan_results_dir(folder, scene, progress=None) -> tuple[list[ResultHeader], list[str]]:
    """The headers of every valid result of ``folder`` (passive first, then by label) and the problems."""
    paths, problems = result_paths(folder)
    headers, more, _ = read_headers(paths, scene, progress)
    return headers, problems + more


def print_progress(done: int, total: int) -> None:
    print(f"davi-view: listed {done}/{total} result files", file=sys.stderr, flush=True)


class ResultStore:
    """The runs the viewer can show: ``headers`` listed up front, each run read on first use.

    ``options`` are the names in the dropdowns (the label, with the file name when two runs share
    it); ``loads`` counts the files read. Reading a run can fail (a file damaged after the listing):
    :meth:`get` raises ArtifactError naming it.
    """

    def __init__(self, headers, scene=None, keep: int = KEEP_RESULTS, preloaded: dict | None = None):
        self.headers = sorted(headers, key=lambda h: _order(h.label))
        self.scene = scene
        self.loads = 0
        self._recent = LRU(keep)
        self._pinned: dict[int, Result] = dict(preloaded or {})
        self.options: list[str] = []
        self.passive = None
        self._name_options(self.headers)

    def _name_options(self, headers) -> None:
        labels = [h.label for h in headers]
        taken = set(self.options)
        for label, h in zip(labels, headers):
            self.options.append(label if labels.count(label) == 1 and label not in taken
                                else f"{label} ({h.path.name})")
        if self.passive is None and "passive" in [h.label for h in self.headers]:
            self.passive = [h.label for h in self.headers].index("passive")

    def add(self, headers) -> None:
        """More runs (a listing that goes on while the viewer serves), after the ones listed."""
        self.headers.extend(headers)
        self._name_options(headers)

    @classmethod
    def of(cls, results) -> "ResultStore":
        """A store over results already in memory (kept, passive first)."""
        results = sorted(results, key=lambda r: _order(r.label))
        headers = [ResultHeader(path=r.path, meta=r.meta, n_samples=len(r.time)) for r in results]
        return cls(headers, preloaded=dict(enumerate(results)))

    def __len__(self) -> int:
        return len(self.headers)

    @property
    def labels(self) -> list[str]:
        return [h.label for h in self.headers]

    def get(self, index: int) -> Result:
        """Run ``index``, read now if it is not in memory (the passive run stays once read)."""
        if index in self._pinned:
            return self._pinned[index]
        result = self._recent.get_or_make(index, lambda: self._read(index))
        if index == self.passive:
            self._pinned[index] = self._recent.pop(index)
        return result

    def _read(self, index: int) -> Result:
        self.loads += 1
        return load_result(self.headers[index].path, self.scene)

    def loaded(self) -> list[int]:
        """Indices of the runs in memory now."""
        return sorted(set(self._pinned) | set(self._recent))
