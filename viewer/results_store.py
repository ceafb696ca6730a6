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


def scan_results_dir(folder, scene, progress=None) -> tuple[list[ResultHeader], list[str]]:
    """The headers of the valid results of ``folder`` (passive first, then by label) and a list of
    problems. Non-npz files (study.json, PNGs) and writers' hidden temporary files are ignored;
    ``progress(done, total)`` is called every few seconds of a long listing."""
    if folder is None:
        return [], []
    folder = Path(folder)
    if not folder.is_dir():
        return [], [f"{folder}: results folder does not exist"]
    paths = [p for p in sorted(folder.glob("*.npz")) if not p.name.startswith(("scene_", "."))]
    headers, problems = [], []
    last = time.monotonic()
    for done, path in enumerate(paths, 1):
        try:
            header = read_result_header(path, scene)
        except ArtifactError as exc:
            problems.append(str(exc))
            continue
        except Exception as exc:  # noqa: BLE001 - one unreadable file must not stop the viewer
            problems.append(f"{path}: cannot be read ({type(exc).__name__}: {exc}); skipped")
            continue
        headers.append(header)
        other = other_plant(header, scene)
        if other:
            problems.append(other)
        if progress is not None and time.monotonic() - last >= PROGRESS_PERIOD_S:
            last = time.monotonic()
            progress(done, len(paths))
    headers.sort(key=lambda h: _order(h.label))
    return headers, problems


def print_progress(done: int, total: int) -> None:
    print(f"davi-view: listed {done}/{total} result files", file=sys.stderr, flush=True)


class ResultStore:
    """The runs the viewer can show: ``headers`` listed up front, each run read on first use.

    ``options`` are the names in the dropdowns (the label, with the file name when two runs share
    it); ``loads`` counts the files read. Reading a run can fail (a file damaged after the listing):
    :meth:`get` raises ArtifactError naming it.
    """

    def __init__(self, headers, scene=None, keep: int = KEEP_RESULTS, preloaded: dict | None = None):
        self.headers = list(headers)
        self.scene = scene
        self.loads = 0
        self._recent = LRU(keep)
        self._pinned: dict[int, Result] = dict(preloaded or {})
        labels = [h.label for h in self.headers]
        self.options = [lab if labels.count(lab) == 1 else f"{lab} ({h.path.name})"
                        for lab, h in zip(labels, self.headers)]
        self.passive = labels.index("passive") if "passive" in labels else None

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
