"""On-disk cache of computed arrays that can neither run code nor go stale.

One entry is a dict of plain numpy arrays, computed once and reused::

    arrays = get_or_compute("fuselage", inputs={...}, sources=source_files("davi.model.craig_bampton"),
                            compute=lambda: {...}, log=print)

- **No code from the cache.** Entries are written with ``np.savez`` of plain (non-object) arrays
  and read with ``np.load(allow_pickle=False)``: a planted pickle is an unreadable entry, never
  executed. Text and nested lists go in as JSON strings (:func:`json_array`, :func:`from_json`).
- **Never stale.** The key hashes the entry's ``inputs`` (JSON), the contents of the ``sources``
  it depends on (the modules it imports inside ``davi.model``, see :func:`source_files`, not all
  of model/: an edit to the time stepper keeps the fuselage reduction) and the versions of
  Exudyn, NGsolve, numpy and scipy.
- **A damaged entry is a miss.** Each entry has a manifest (written last) with the key material
  and the SHA-256 of the array file; an entry that is missing, truncated, altered or fails to load
  is reported with its path and rebuilt.
- **Concurrency.** A lock (``fcntl.flock``) around each computation: a second process waits for
  the first and then loads its result. Temporary files carry the pid and a random suffix.
- **Private.** The folder is created 0700 and refused when other users may write to it
  (:func:`davi.model.paths.cache_dir`).
"""
from __future__ import annotations

import ast
import contextlib
import fcntl
import hashlib
import json
import os
import secrets
from importlib import metadata, util
from pathlib import Path
from typing import Callable

import numpy as np

from .paths import cache_dir, private_folder

FORMAT = "davi-cache-1"
VERSIONED = ("exudyn", "ngsolve", "numpy", "scipy")
# infrastructure that does not change what an entry contains
_NOT_A_DEPENDENCY = ("davi.model.paths", "davi.model.cache")


_VERSIONS: dict = {}       # {library: version}, looked up once per process (4 look-ups cost 6 ms)


def versions() -> dict[str, str]:
    """Installed versions of the libraries every entry depends on ("absent" when not installed)."""
    if not _VERSIONS:
        for name in VERSIONED:
            try:
                _VERSIONS[name] = metadata.version(name)
            except metadata.PackageNotFoundError:
                _VERSIONS[name] = "absent"
    return dict(_VERSIONS)


_IMPORTS: dict = {}      # (module, path, mtime, size) -> its davi.model imports, once per process and file version


def _statements(nodes):
    """Every statement of ``nodes`` and of the blocks nested in them (an import is a statement:
    walking statements alone finds every import, at a fraction of a walk over every node)."""
    for node in nodes:
        yield node
        for field in ("body", "orelse", "finalbody", "handlers", "cases"):
            block = getattr(node, field, None)
            if isinstance(block, list):
                yield from _statements(block)


def _imports(module: str, path: Path) -> set[str]:
    """``davi.model`` modules imported anywhere in ``path`` (top level and inside functions)."""
    stat = path.stat()
    key = (module, str(path), stat.st_mtime_ns, stat.st_size)
    if key not in _IMPORTS:
        contents = f"{module}:{hashlib.sha256(path.read_bytes()).hexdigest()}"
        scans = _stored_scans()
        if contents not in scans:
            scans[contents] = sorted(_parse_imports(module, path))
            _SCANS["added"] = True
        _IMPORTS[key] = set(scans[contents])
    return _IMPORTS[key]


SCANS_FILE = "import-scans.json"    # {"module:SHA-256 of its file": [its davi.model imports]} (a parse: 2 ms a file)
_SCANS: dict = {"scans": None, "added": False}


def _stored_scans() -> dict:
    """The import scans stored in the cache folder, read once per process (empty when there are
    none or they are unreadable; keyed by file contents, so never stale)."""
    if _SCANS["scans"] is None:
        try:
            scans = json.loads((cache_dir() / SCANS_FILE).read_text(encoding="utf-8"))
        except (OSError, ValueError):     # ParameterError too (an unusable folder): the entry's own use reports it
            scans = {}
        ok = isinstance(scans, dict) and all(isinstance(v, list) and all(isinstance(x, str) for x in v)
                                             for v in scans.values())
        _SCANS["scans"] = scans if ok else {}
    return _SCANS["scans"]


def _store_scans() -> None:
    """Write the scans back when this process added some (atomically; a failure only costs the parse next time)."""
    if _SCANS["added"]:
        _SCANS["added"] = False
        text = json.dumps(_SCANS["scans"], sort_keys=True).encode()
        with contextlib.suppress(OSError, ValueError):
            write_atomic(cache_dir() / SCANS_FILE, lambda fh: fh.write(text))


def _parse(source: str, attempts: int = 3) -> ast.Module:
    """``ast.parse``, again where it fails with Python 3.11's spurious "AST constructor recursion depth
    mismatch" SystemError (CPython gh-106905: another thread building an AST meanwhile, e.g. 3.11's
    traceback formatting of an exception Dask logs while a local cluster closes)."""
    for attempt in range(attempts):
        try:
            return ast.parse(source)
        except SystemError:
            if attempt == attempts - 1:
                raise


def _parse_imports(module: str, path: Path) -> set[str]:
    package = module.rsplit(".", 1)[0]
    found = set()
    for node in _statements(_parse(path.read_text(encoding="utf-8")).body):
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = package + ("." + base if base else "")
            if base == "davi.model":
                found |= {f"davi.model.{a.name}" for a in node.names}
            elif base.startswith("davi.model."):
                found.add(base)
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("davi.model.")}
    return found


def source_files(*modules: str) -> list[Path]:
    """Source files of ``modules`` and of every ``davi.model`` module they import, transitively
    (each file's imports parsed once per file contents: the scans are kept in ``import-scans.json``
    of the cache folder)."""
    todo, seen, files = list(modules), set(), []
    while todo:
        name = todo.pop()
        if name in seen or name in _NOT_A_DEPENDENCY:
            continue
        seen.add(name)
        spec = util.find_spec(name)
        if spec is None or not spec.origin or not spec.origin.endswith(".py"):
            continue
        path = Path(spec.origin)
        files.append(path)
        todo.extend(_imports(name, path))
    _store_scans()
    return sorted(files)


def entry_key(name: str, inputs, sources) -> tuple[str, dict]:
    """(key, key material) of an entry: its inputs, the source contents and the library versions."""
    material = {"format": FORMAT, "name": name, "inputs": inputs, "versions": versions(),
                "sources": {Path(p).name: hashlib.sha256(Path(p).read_bytes()).hexdigest() for p in sources}}
    text = json.dumps(material, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:24], material


def json_array(obj) -> np.ndarray:
    """A 0-d unicode array holding ``obj`` as JSON (loads without pickle)."""
    return np.array(json.dumps(obj))


def from_json(a: np.ndarray):
    return json.loads(str(a))


def file_sha256(path: Path) -> str:
    """The SHA-256 (hex) of a file's contents."""
    with open(path, "rb") as fh:
        return hashlib.file_digest(fh, "sha256").hexdigest()


def _tmp_name(path: Path) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")


def write_atomic(path: Path, write: Callable[[object], None]) -> Path:
    """Call ``write(file object)`` on a unique temporary file next to ``path``, then rename it;
    the temporary file is removed if anything (a signal included) interrupts the write."""
    tmp = _tmp_name(path)
    try:
        with open(tmp, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise
    return path


def _plain(arrays: dict) -> dict[str, np.ndarray]:
    out = {}
    for k, v in arrays.items():
        a = np.asarray(v)
        if a.dtype.hasobject:
            raise TypeError(f"cache entry array {k!r} has dtype object; store it with json_array()")
        out[k] = a
    return out


class Entry:
    """Paths of one entry: ``<folder>/<name>-<key>.npz`` (arrays), ``.json`` (manifest), ``.lock``."""

    def __init__(self, folder: Path, name: str, key: str):
        stem = f"{name}-{key}"
        self.arrays, self.manifest, self.lock = (folder / f"{stem}.npz", folder / f"{stem}.json",
                                                 folder / f"{stem}.lock")

    def load(self, material: dict, arrays: bool = True) -> dict[str, np.ndarray] | None:
        """The arrays, or ValueError saying why the entry cannot be used. ``arrays``: False checks the
        manifest and the file's size and SHA-256 only (None: a reader in another process loads it)."""
        try:
            manifest = json.loads(self.manifest.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ValueError(f"unreadable manifest ({exc})") from None
        if manifest.get("key") != material:
            raise ValueError("manifest does not match the inputs, sources and versions")
        try:
            size, digest = self.arrays.stat().st_size, file_sha256(self.arrays)
        except OSError as exc:
            raise ValueError(f"array file unreadable ({exc})") from None
        if size != manifest.get("size") or digest != manifest.get("sha256"):
            raise ValueError(f"array file damaged (size {size} B, expected {manifest.get('size')} B, "
                             "or its SHA-256 differs)")
        if not arrays:
            return None
        try:
            with np.load(self.arrays, allow_pickle=False) as z:
                return {k: z[k] for k in z.files}
        except Exception as exc:  # noqa: BLE001 - any failure to read is a miss
            raise ValueError(f"array file unreadable ({type(exc).__name__}: {exc})") from None

    def save(self, arrays: dict[str, np.ndarray], material: dict) -> None:
        """Arrays first, the manifest last (an entry without a valid manifest is a miss)."""
        with contextlib.suppress(FileNotFoundError):
            self.manifest.unlink()
        write_atomic(self.arrays, lambda fh: np.savez(fh, allow_pickle=False, **arrays))
        manifest = {"key": material, "size": self.arrays.stat().st_size, "sha256": file_sha256(self.arrays),
                    "arrays": sorted(arrays)}
        write_atomic(self.manifest, lambda fh: fh.write(json.dumps(manifest, indent=1).encode()))


@contextlib.contextmanager
def locked(path: Path, log, what: str):
    """An exclusive ``flock`` on the file ``path`` while the block runs; a process that has to wait says so
    through ``log``, naming ``what`` it waits for."""
    with open(path, "a+b") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            log(f"cache: waiting for another process computing {what} ({path})")
            fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _ensure(name: str, inputs, sources, compute: Callable[[], dict], log, folder,
            arrays: bool = True) -> tuple[Path, dict | None]:
    folder = private_folder(Path(folder)) if folder is not None else cache_dir()
    key, material = entry_key(name, inputs, sources)
    entry = Entry(folder, name, key)
    material = json.loads(json.dumps(material, sort_keys=True, default=str))  # as the manifest holds it
    with locked(entry.lock, log, name):
        if entry.manifest.exists() or entry.arrays.exists():
            try:
                return entry.arrays, entry.load(material, arrays)
            except ValueError as why:
                log(f"cache: {entry.arrays}: {why}; rebuilding it")
        from .blas import released
        with released():                     # a miss computes with the threads a study holds back
            arrays = _plain(compute())
        entry.save(arrays, material)
        return entry.arrays, arrays


def get_or_compute(name: str, inputs, sources, compute: Callable[[], dict], log=print,
                   folder: Path | None = None) -> dict[str, np.ndarray]:
    """The arrays of entry ``name`` for ``inputs`` (JSON-able) and ``sources`` (files), computed by
    ``compute()`` (a dict of arrays) when the cache has no usable entry; see the module docstring."""
    return _ensure(name, inputs, sources, compute, log, folder)[1]


def ensure_file(name: str, inputs, sources, compute: Callable[[], dict], log=print,
                folder: Path | None = None) -> Path:
    """Like :func:`get_or_compute`, but returns the path of the entry's (verified) NPZ file, for
    readers in another process (the viewer's scene)."""
    return _ensure(name, inputs, sources, compute, log, folder, arrays=False)[0]
