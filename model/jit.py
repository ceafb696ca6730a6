"""Compiled kernels: numba code with an explicit signature, compiled ahead of time into one extension
module, or just in time by numba where that cannot be built.

The kernels are the per-block arithmetic of the linear engine (model/engine_block.py) and of the
hub-load estimator (control/laws/estimator/kernel.py): a few hundred small products per block, which
as numpy calls cost more in the interpreter than in arithmetic. Each has a numpy counterpart that
the tests hold it to (the single-step loops, which take the same steps one at a time).

**Ahead of time** (the default): every kernel goes into one extension module, built once by
numba.pycc in a child process (:mod:`davi.model.kernel_build`, about 40 s) into
``$DAVI_CACHE/kernels/<key>/``, the key a digest of the kernels' sources, of numba's, llvmlite's
and numpy's versions, of the interpreter and of the CPU (the code is made for this CPU's model and
features, as numba's JIT makes it). A process that runs the kernels then imports a plain extension
(1 ms): it never imports numba (0.23 s), initialises its compiler (0.35 s at the first kernel) nor
loads cached kernels (0.13 s for the twelve). That was most of the serial start of a linear
study's command.

The extension's functions do not check their arguments: pycc's wrappers take an array's buffer
without looking at its dtype, rank, layout or writability, so a wrong array would be read as wrong
memory. Each is therefore wrapped in the check of its signature (:class:`Checked`, about 0.3 µs
per array argument), which raises the ``TypeError`` numba's dispatcher raises for a call that
matches no signature.

**Just in time**: numba's ``njit`` with the signature and numba's disk cache in
``$DAVI_CACHE/numba/<digest of the kernels' sources>``, compiled or loaded when the defining module
is imported. Used with ``DAVI_KERNELS=jit``, and where the ahead-of-time build fails (no C
compiler, say): its reason is printed once and kept in the key's folder (``build-failed.txt``;
delete it to try again).

Either way the code exists once the defining module is imported, so a process that forks workers
(the linear study's local cluster) hands them compiled code. Both folders are private (0700): the
extension is code and numba's index a pickle, never read from a folder others may write. The
extension is loaded only when the SHA-256 of its manifest matches (a build that died half way is
rebuilt).
"""
from __future__ import annotations

import hashlib
import json
import os
import sys
from pathlib import Path

from .params_base import ParameterError
from .paths import cache_dir, private_folder

MODULE = "davi_kernels"                    # the extension's module name (its PyInit_ symbol)
MANIFEST, FAILED = "manifest.json", "build-failed.txt"
MODES = ("aot", "jit")
BUILDING = os.environ.get("DAVI_KERNEL_BUILD") == "1"      # set by kernel_build for its own imports
FASTMATH = {"reassoc", "contract"}
REGISTRY: dict = {}                        # name -> (signature, python function), filled while building

_ROOT = Path(__file__).resolve().parent.parent


def kernel_files() -> list[Path]:
    """The source files of model/ and control/ (and their sub-packages) that define a kernel."""
    return [path for folder in ("model", "control") for path in sorted((_ROOT / folder).rglob("*.py"))
            if b"@kernel(" in path.read_bytes()]


def kernel_modules() -> list[str]:
    """The modules that define a kernel (``davi.model.state_space``, ...)."""
    return ["davi." + ".".join(path.relative_to(_ROOT).with_suffix("").parts) for path in kernel_files()]


def kernel_sources_digest() -> str:
    """A digest of every source file of davi's kernels and of the two files that compile them (this
    one and kernel_build.py). numba checks a cached kernel against its own file only, and a kernel
    that calls kernels of other files (control/laws/estimator/stretch.py) holds their compiled code too:
    any kernel source that changes starts a new folder."""
    here = Path(__file__).resolve()
    digest = hashlib.sha256(here.read_bytes() + (here.parent / "kernel_build.py").read_bytes())
    for path in kernel_files():
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:16]


def cpu_identity() -> str:
    """The CPU's model and feature flags as the OS reports them (the extension is built for them)."""
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as fh:
            first = fh.read().split("\n\n", 1)[0]
        fields = dict(line.split(":", 1) for line in first.splitlines() if ":" in line)
        return " ".join(fields.get(k, "").strip() for k in ("vendor_id", "model name", "flags"))
    except OSError:
        import platform
        return f"{platform.machine()} {platform.processor()}"


def build_key() -> str:
    """The ahead-of-time build's key (module docstring)."""
    from importlib import metadata
    parts = [kernel_sources_digest(), sys.implementation.cache_tag, cpu_identity()]
    for name in ("numba", "llvmlite", "numpy"):
        try:
            parts.append(f"{name} {metadata.version(name)}")
        except metadata.PackageNotFoundError:
            parts.append(f"{name} absent")
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:16]


def _mode() -> str:
    mode = os.environ.get("DAVI_KERNELS", "aot")
    if mode not in MODES:
        raise ParameterError(f"environment variable DAVI_KERNELS = {mode!r}: allowed are "
                             f"{', '.join(map(repr, MODES))} (ahead-of-time extension, numba's JIT)")
    return mode


def extension_path(folder: Path) -> Path:
    """The extension's file in its key's folder."""
    import sysconfig
    return folder / (MODULE + sysconfig.get_config_var("EXT_SUFFIX"))


def verified(folder: Path) -> dict | None:
    """The manifest of the extension in ``folder`` ({"sha256", "signatures"}) when the file is the
    one it describes, else None."""
    from .cache import file_sha256
    try:
        manifest = json.loads((folder / MANIFEST).read_text())
        return manifest if file_sha256(extension_path(folder)) == manifest["sha256"] else None
    except (OSError, ValueError, KeyError, TypeError):
        return None


def build_extension(folder: Path) -> None:
    """Build the extension into ``folder`` in a child process (:mod:`davi.model.kernel_build`); a
    RuntimeError with the child's last output when it fails."""
    import subprocess
    env = {**os.environ, "DAVI_KERNEL_BUILD": "1"}
    done = subprocess.run([sys.executable, "-m", "davi.model.kernel_build", str(folder)], env=env,
                          stdin=subprocess.DEVNULL, capture_output=True, text=True)
    if done.returncode != 0:
        tail = "\n".join((done.stdout + done.stderr).strip().splitlines()[-25:])
        raise RuntimeError(f"python -m davi.model.kernel_build exited with code {done.returncode}:\n{tail}")


def ahead_of_time(folder: Path, build=build_extension, log=None):
    """The kernels' extension module from ``folder``, built there first if needed (under a lock: a
    second process waits for the first); None when the build fails (its reason kept in
    ``build-failed.txt`` and reported through ``log``, once)."""
    import time
    from .cache import locked
    log = log or (lambda message: print(message, file=sys.stderr, flush=True))
    folder = private_folder(folder, "kernel folder")
    manifest = verified(folder)
    if manifest is None:
        with locked(folder / "lock", log, "davi's kernels"):
            manifest = verified(folder)
            if manifest is None and not (folder / FAILED).exists():
                log(f"kernels: compiling davi's kernels ahead of time into {folder} (once per kernel "
                    "source, numba version and CPU; about 40 s)")
                start = time.perf_counter()
                try:
                    build(folder)
                    manifest = verified(folder)
                    if manifest is None:
                        raise RuntimeError("the build left no valid extension and manifest")
                    log(f"kernels: compiled in {time.perf_counter() - start:.0f} s")
                except Exception as exc:          # noqa: BLE001 - any failure: the JIT kernels instead
                    (folder / FAILED).write_text(f"{exc}\n")
                    log(f"kernels: the ahead-of-time build failed, numba's just-in-time kernels are used "
                        f"instead; the reason is in {folder / FAILED} (delete it to try again)")
                    return None
    if manifest is None:
        return None
    import importlib.util
    spec = importlib.util.spec_from_file_location(MODULE, extension_path(folder))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.signatures = manifest["signatures"]
    return module


_DEPTH = {"(": 1, "[": 1, ")": -1, "]": -1}


def _split_top(text: str) -> list[str]:
    """``text`` split at the commas outside brackets and parentheses."""
    parts, depth, start = [], 0, 0
    for i, ch in enumerate(text):
        depth += _DEPTH.get(ch, 0)
        if ch == "," and depth == 0:
            parts.append(text[start:i].strip())
            start = i + 1
    tail = text[start:].strip()
    return parts + ([tail] if tail else [])


_DTYPES = {"f8": "float64", "c16": "complex128", "i8": "int64", "b1": "bool"}


def argument_specs(signature: str) -> list[tuple | None]:
    """Per argument of a numba signature string (``"void(f8[::1], i8)"``, the return type may be a
    ``Tuple((...))``): (dtype name, rank, C-contiguous) for an array, None for a scalar."""
    depth = 0
    for i in range(len(signature) - 1, -1, -1):      # the argument list: the last top-level (...)
        depth -= _DEPTH.get(signature[i], 0)
        if depth == 0:
            break
    specs = []
    for arg in _split_top(signature[i + 1:-1]):
        name, _, dims = arg.partition("[")
        if name.strip() not in _DTYPES:
            raise ValueError(f"kernel signature {signature!r}: unknown type {arg!r}")
        specs.append((_DTYPES[name.strip()], dims.count(",") + 1, dims.replace(" ", "").endswith("::1]"))
                     if dims else None)
    return specs


class Checked:
    """An extension function behind the check of its signature (module docstring): each array
    argument must be an aligned, writable numpy array of the signature's dtype and rank, and
    C-contiguous where the signature says ``::1``."""

    def __init__(self, function, signature: str, python_function):
        import numpy as np
        self._function, self.signature, self.py_func = function, signature, python_function
        self.__name__, self.__doc__ = python_function.__name__, python_function.__doc__
        self.__wrapped__ = python_function
        specs = argument_specs(signature)
        self._n = len(specs)
        self._arrays = tuple((i, np.dtype(s[0]), s[1], s[2]) for i, s in enumerate(specs) if s is not None)
        self._ndarray = np.ndarray

    def __call__(self, *args):
        if len(args) != self._n:
            raise TypeError(f"{self.__name__}() takes {self._n} arguments ({len(args)} given)")
        for i, dtype, rank, contiguous in self._arrays:
            a = args[i]
            if not (isinstance(a, self._ndarray) and a.dtype == dtype and a.ndim == rank):
                self._refuse(i, a)
            flags = a.flags
            if not (flags.carray if contiguous else flags.behaved):
                self._refuse(i, a)
        return self._function(*args)

    def _refuse(self, i: int, a) -> None:
        spec = next(s for s in self._arrays if s[0] == i)
        got = (f"a {a.dtype} array of rank {a.ndim} (C-contiguous {a.flags.c_contiguous}, writable "
               f"{a.flags.writeable}, aligned {a.flags.aligned})" if isinstance(a, self._ndarray)
               else type(a).__name__)
        raise TypeError(f"{self.__name__}: argument {i} must be an aligned, writable {spec[1]} array of rank "
                        f"{spec[2]}{', C-contiguous' if spec[3] else ''} (signature {self.signature}); got {got}")


_AOT = None
_MODE = "jit" if BUILDING else _mode()
if _MODE == "aot":
    try:
        _AOT = ahead_of_time(cache_dir() / "kernels" / build_key())
    except ParameterError as exc:                   # the cache folder: reported by its users; here JIT
        print(f"kernels: {exc}; numba's just-in-time kernels are used", file=sys.stderr, flush=True)

if _AOT is None:
    _CACHED = True
    if "NUMBA_CACHE_DIR" not in os.environ and not BUILDING:    # read by numba at its import
        try:
            os.environ["NUMBA_CACHE_DIR"] = str(cache_dir() / "numba" / kernel_sources_digest())
        except ParameterError:                      # the cache folder's users report it; here: compile anew
            _CACHED = False
    import numba  # noqa: E402 - after its cache folder is set

__all__ = ["kernel", "ahead_of_time_active"]


def ahead_of_time_active() -> bool:
    """Whether the kernels come from the ahead-of-time extension (else numba's JIT)."""
    return _AOT is not None


def kernel(signature: str):
    """Decorator: the function compiled for ``signature`` (numba type string): the extension's
    (checked), or numba's JIT (cached on disk); while building the extension, a lazy numba function
    recorded in :data:`REGISTRY`, so that kernels calling it compile it into themselves."""
    def ahead(function):
        name = function.__name__
        if _AOT.signatures.get(name) != signature:
            raise RuntimeError(f"kernel {name}: the extension {_AOT.__file__} was built for the signature "
                               f"{_AOT.signatures.get(name)!r}, the source says {signature!r}")
        return Checked(getattr(_AOT, name), signature, function)

    def building(function):
        if function.__name__ in REGISTRY:
            raise RuntimeError(f"two kernels are named {function.__name__}: the extension needs unique names")
        REGISTRY[function.__name__] = (signature, function)
        return numba.njit(fastmath=FASTMATH)(function)

    if BUILDING:
        return building
    if _AOT is not None:
        return ahead
    return numba.njit(signature, cache=_CACHED, nogil=True, fastmath=FASTMATH)
