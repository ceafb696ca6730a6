"""The kernels (model/jit.py): numba's JIT for their signatures, the numbers of their numpy
counterparts, and numba's disk cache in a folder that may be read-only or damaged."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from davi.model import jit
from davi.model.state_space import diagonal_recursion


def _python(code: str, **env) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          env={**os.environ, **env}, timeout=600)


def test_a_kernel_computes_its_numpy_recursion_and_refuses_other_arrays():
    """diagonal_recursion against the numpy loop; wrong dtype, rank, layout or a read-only array: the
    TypeError of numba's dispatcher (the signature is the only one compiled)."""
    ez = np.array([0.5 + 0.1j, -0.3j])
    z = np.ones((4, 2), dtype=complex)
    expected = z.copy()
    for k in range(1, 4):
        expected[k] += ez * expected[k - 1]
    diagonal_recursion(ez, z)
    np.testing.assert_allclose(z, expected, rtol=1e-15)
    read_only = np.ones((4, 2), dtype=complex)
    read_only.flags.writeable = False
    for a in (np.ones((4, 2)), np.ones(2, dtype=complex), np.ones((4, 4), dtype=complex)[:, ::2], read_only):
        with pytest.raises(TypeError, match="No matching definition"):
            diagonal_recursion(ez, a)


_CHECK = """
    import numpy as np
    from davi.model.state_space import diagonal_recursion
    z = np.ones((3, 1), dtype=complex)
    diagonal_recursion(np.array([0.5 + 0j]), z)
    print(z[:, 0].real.tolist())
"""


def _halve(x):
    """A kernel for the cache tests: x[:] = x / 2."""
    for i in range(x.shape[0]):
        x[i] *= 0.5


def _halved(kernel) -> list:
    x = np.array([2.0, 6.0])
    kernel(x)
    return x.tolist()


def test_kernels_are_cached_and_a_damaged_entry_is_compiled_anew(tmp_path, monkeypatch, capsys):
    """The decorator's kernel goes into numba's cache in the kernels' folder and is read back from it
    (a new dispatcher: as a new process); entries truncated or overwritten with garbage: the same
    numbers, compiled anew, and a message naming the folder and the remedy."""
    import numba
    folder = tmp_path / "numba"
    folder.mkdir(mode=0o700)
    monkeypatch.setattr(jit, "_FOLDER", folder)
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(folder))
    monkeypatch.setattr(jit, "_said", set())
    first = jit.kernel("void(f8[::1])")(_halve)
    assert _halved(first) == [1.0, 3.0]
    entries = sorted(p for p in folder.rglob("*") if p.suffix in (".nbi", ".nbc"))
    assert {p.suffix for p in entries} == {".nbi", ".nbc"}
    again = jit.kernel("void(f8[::1])")(_halve)
    assert _halved(again) == [1.0, 3.0] and sum(again.stats.cache_hits.values()) == 1
    assert capsys.readouterr().err == ""
    for damage in (lambda b: b[: len(b) // 2], lambda b: b"\x80\x05garbage" * 3):
        for path in entries:
            path.write_bytes(damage(path.read_bytes()))
        jit._said.clear()
        mended = jit.kernel("void(f8[::1])")(_halve)
        assert _halved(mended) == [1.0, 3.0]
        err = capsys.readouterr().err
        assert "cannot be read" in err and str(folder) in err and "delete the folder" in err, err


def test_the_kernels_cache_folder_is_private_and_named_by_the_sources(tmp_path):
    """A fresh cache: the kernels' entries under the sources' digest, in a folder only its owner may
    enter."""
    first = _python(_CHECK, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    assert first.returncode == 0, first.stderr
    assert first.stdout.strip() == "[1.0, 1.5, 1.75]"
    folder = tmp_path / "numba" / jit.kernel_sources_digest()
    assert any(folder.rglob("*.nbi")) and any(folder.rglob("*.nbc"))
    assert oct(folder.stat().st_mode & 0o777) == "0o700"


def _read_only_python(code: str, folder, **env) -> subprocess.CompletedProcess:
    """``code`` in a child that cannot write ``folder``: its mode 0500, and for root (whom modes do not
    bind) a read-only bind mount of it in a mount namespace of the child's own."""
    folder.chmod(0o500)
    if os.getuid() != 0:
        return _python(code, **env)
    import shutil
    if shutil.which("unshare") is None:
        pytest.skip("running as root without unshare(1): no way to make a folder read-only for the child")
    script = (f'mount --bind "{folder}" "{folder}" && mount -o remount,bind,ro "{folder}" && '
              f'exec "{sys.executable}" -c "$0"')
    return subprocess.run(["unshare", "-m", "sh", "-c", script, textwrap.dedent(code)], capture_output=True,
                          text=True, env={**os.environ, **env}, timeout=600)


def test_a_read_only_cache_folder_compiles_without_the_cache(tmp_path):
    """A read-only cache folder: the kernels work, nothing is written there or next to the sources,
    and the message names the folder and the remedy."""
    root = tmp_path / "numba"
    folder = root / jit.kernel_sources_digest()
    folder.mkdir(parents=True, mode=0o700)
    try:
        done = _read_only_python(_CHECK, folder, NUMBA_CACHE_DIR=str(root))
    finally:
        folder.chmod(0o700)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[1.0, 1.5, 1.75]"
    assert f"numba's kernel cache folder {folder} is not writable" in done.stderr
    assert "compiled without the cache" in done.stderr
    assert list(folder.iterdir()) == []
    assert [p for p in jit._ROOT.glob("*/__pycache__/*.nb[ic]")] == []
