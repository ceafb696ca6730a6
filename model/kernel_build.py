"""Build davi's kernels ahead of time: ``python -m davi.model.kernel_build FOLDER`` (model/jit.py runs
it in a child process with ``DAVI_KERNEL_BUILD=1``, under its folder's lock).

Imports every module that defines a kernel, with :func:`davi.model.jit.kernel` recording each one
and making it a lazy numba function (a kernel that calls another compiles it into itself), then
exports them all with their signatures into one extension by numba.pycc. The code is made as
numba's JIT makes it: for this CPU's model and features (pycc's own default is a generic CPU
model without features), with the same fast-math flags. The extension is written under a
temporary name and renamed (``cache.write_atomic``); its manifest (SHA-256, signatures) is written
last, so a build that dies leaves no extension that looks valid.
"""
from __future__ import annotations

import importlib
import json
import sys
import tempfile
from pathlib import Path

from davi.model.cache import file_sha256, write_atomic


def _as_numba_jit_makes_it() -> None:
    """pycc's code generator and flags set up as the JIT's: the host's CPU features, fast math."""
    from numba.core import codegen
    from numba.core.cpu_options import FastMathOptions
    import numba.pycc.compiler as pycc_compiler
    from davi.model.jit import FASTMATH

    codegen.AOTCPUCodegen._customize_tm_features = lambda self: self._get_host_cpu_features()

    class Flags(pycc_compiler.Flags):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.fastmath = FastMathOptions(FASTMATH)

    pycc_compiler.Flags = Flags


def build(folder: Path) -> Path:
    """The extension and its manifest in ``folder``; returns the extension's path."""
    from davi.model import jit
    if not jit.BUILDING:
        raise RuntimeError("run with DAVI_KERNEL_BUILD=1 (model/jit.py does), so that the kernels are recorded")
    for name in jit.kernel_modules():
        importlib.import_module(name)
    from numba.pycc import CC
    _as_numba_jit_makes_it()
    target = jit.extension_path(folder)
    with tempfile.TemporaryDirectory(prefix="build-", dir=folder) as work:
        cc = CC(jit.MODULE)
        cc.output_dir, cc.target_cpu = work, "host"
        for name, (signature, function) in sorted(jit.REGISTRY.items()):
            cc.export(name, signature)(function)
        cc.compile()
        built = (Path(work) / target.name).read_bytes()
    write_atomic(target, lambda fh: fh.write(built))
    manifest = {"sha256": file_sha256(target), "signatures": {name: sig for name, (sig, _) in jit.REGISTRY.items()}}
    write_atomic(folder / jit.MANIFEST, lambda fh: fh.write(json.dumps(manifest, indent=1).encode()))
    return target


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python -m davi.model.kernel_build FOLDER")
    print(build(Path(sys.argv[1])))
