"""The kernels' ahead-of-time extension (model/jit.py, model/kernel_build.py): loaded without numba,
checked as numba's dispatcher checks, the same numbers as numba's JIT, rebuilt when damaged, and a
failed build falls back to the JIT once, saying why."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from davi.model import jit
from davi.model.engine_block import modal_block
from davi.model.state_space import diagonal_recursion


def _python(code: str, **env) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          env={**os.environ, **env}, timeout=600)


def test_the_kernels_come_from_the_extension_without_numba():
    """This session's kernels are the extension's, and a process that imports every kernel module
    imports neither numba nor llvmlite."""
    assert jit.ahead_of_time_active()
    assert isinstance(diagonal_recursion, jit.Checked)
    done = _python("""
        import sys
        from davi.model import jit
        for name in jit.kernel_modules():
            __import__(name)
        print(jit.ahead_of_time_active(), sorted(m for m in sys.modules if m.split(".")[0] in ("numba", "llvmlite")))
    """)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split("\n")[0] == "True []"


@pytest.mark.parametrize("signature, specs", [
    ("void(c16[::1], c16[:, ::1])", [("complex128", 1, True), ("complex128", 2, True)]),
    ("Tuple((f8, b1))(f8[:, ::1], f8, i8, f8[:], b1)",
     [("float64", 2, True), None, None, ("float64", 1, False), None]),
    ("f8(f8[:, :, :, ::1])", [("float64", 4, True)]),
])
def test_signatures_are_read_per_argument(signature, specs):
    assert jit.argument_specs(signature) == specs


def test_the_extension_refuses_the_arrays_numba_refuses():
    """Wrong dtype, rank, layout or a read-only array: a TypeError naming the argument, not a read of
    wrong memory; the right arrays give the recursion's numbers."""
    ez = np.array([0.5 + 0.1j, -0.3j])
    z = np.ones((4, 2), dtype=complex)
    expected = z.copy()
    for k in range(1, 4):
        expected[k] += ez * expected[k - 1]
    diagonal_recursion(ez, z)
    np.testing.assert_allclose(z, expected, rtol=1e-15)
    read_only = np.ones((4, 2), dtype=complex)
    read_only.flags.writeable = False
    bad = {"dtype": np.ones((4, 2)), "rank": np.ones(2, dtype=complex),
           "layout": np.ones((4, 4), dtype=complex)[:, ::2], "writable": read_only, "type": [[1j, 2j]]}
    for what, a in bad.items():
        with pytest.raises(TypeError, match=r"diagonal_recursion: argument 1 must be .*complex128 array of rank 2"):
            diagonal_recursion(ez, a)
    with pytest.raises(TypeError, match="takes 2 arguments"):
        diagonal_recursion(ez)


def _modal_block_case(seed: int = 4):
    """modal_block's arguments for a random system of 5 modes, 2 rigid states, 3 channels, 2 forces,
    4 steps (its outputs zeroed)."""
    rng = np.random.default_rng(seed)
    P, E, m, R, r2 = 4, 3, 5, 2, 2
    c = lambda *s: np.ascontiguousarray(rng.normal(size=s) + 1j * rng.normal(size=s))    # noqa: E731
    f = lambda *s: np.ascontiguousarray(rng.normal(size=s))                                # noqa: E731
    return [f(P + 1, E, m), f(P + 1, E, m), f(P + 1, P + 1, E, R), c(P + 1, m), c(m, R), c(m, R),
            f(P + 1, E, r2), f(P + 1, r2, r2), f(P + 1, r2, R), f(P + 1, r2, R), c(m), f(r2), f(P + 1, R),
            np.zeros((P + 1, E)), np.zeros(m, dtype=complex), np.zeros(r2)]


def test_the_extension_computes_what_numbas_jit_computes(tmp_path):
    """modal_block by the extension and by numba's JIT (DAVI_KERNELS=jit, in a child): the same numbers
    to round-off (both with the same fast-math flags, for this CPU)."""
    args = _modal_block_case()
    modal_block(*args)
    done = _python(f"""
        import sys
        sys.path.insert(0, {os.path.dirname(__file__)!r})
        import numpy as np
        from davi.model import jit
        from davi.model.engine_block import modal_block
        from test_jit import _modal_block_case
        assert not jit.ahead_of_time_active() and "numba" in sys.modules
        args = _modal_block_case()
        modal_block(*args)
        np.savez({str(tmp_path / "jit.npz")!r}, S=args[-3], z=args[-2], x=args[-1])
    """, DAVI_KERNELS="jit")
    assert done.returncode == 0, done.stderr
    theirs = np.load(tmp_path / "jit.npz")
    assert np.abs(args[-3]).max() > 1.0                                  # not a zero that agrees
    for name, ours in zip("Szx", args[-3:]):
        np.testing.assert_allclose(ours, theirs[name], rtol=1e-12, atol=1e-12 * np.abs(ours).max())


def test_a_damaged_extension_is_not_loaded(tmp_path):
    """The manifest's SHA-256 decides: a byte changed in the extension, a missing or unreadable
    manifest, and the folder is built again rather than loaded."""
    folder = jit.cache_dir() / "kernels" / jit.build_key()
    copy = tmp_path / "kernels"
    copy.mkdir(mode=0o700)
    for path in (jit.extension_path(folder), folder / jit.MANIFEST):
        shutil.copyfile(path, copy / path.name)
    assert jit.verified(copy)["signatures"]["modal_block"] == modal_block.signature
    ext = jit.extension_path(copy)
    data = bytearray(ext.read_bytes())
    data[len(data) // 2] ^= 0xFF
    ext.write_bytes(bytes(data))
    assert jit.verified(copy) is None
    (copy / jit.MANIFEST).write_text("{not json")
    assert jit.verified(copy) is None
    (copy / jit.MANIFEST).unlink()
    assert jit.verified(copy) is None


def test_a_failed_build_falls_back_once_and_says_why(tmp_path):
    """The build's error is kept in build-failed.txt and reported with that file's name; the next
    process does not try again (a build that cannot work costs its 40 s once), until it is deleted."""
    calls, messages = [], []

    def failing(folder):
        calls.append(folder)
        raise RuntimeError("python -m davi.model.kernel_build exited with code 1:\nerror: no C compiler")

    folder = tmp_path / "kernels"
    assert jit.ahead_of_time(folder, build=failing, log=messages.append) is None
    assert (folder / jit.FAILED).read_text().startswith("python -m davi.model.kernel_build exited with code 1")
    assert "no C compiler" in (folder / jit.FAILED).read_text()
    assert str(folder / jit.FAILED) in messages[-1] and "just-in-time" in messages[-1]
    assert jit.ahead_of_time(folder, build=failing, log=messages.append) is None
    assert len(calls) == 1
    (folder / jit.FAILED).unlink()
    assert jit.ahead_of_time(folder, build=failing, log=messages.append) is None
    assert len(calls) == 2


def test_a_build_that_leaves_no_valid_extension_is_a_failure(tmp_path):
    folder = tmp_path / "kernels"

    def half(f):
        jit.extension_path(f).write_bytes(b"\x7fELF truncated")
        (f / jit.MANIFEST).write_text(json.dumps({"sha256": "0" * 64, "signatures": {}}))

    assert jit.ahead_of_time(folder, build=half, log=lambda m: None) is None
    assert "no valid extension" in (folder / jit.FAILED).read_text()


def test_an_unknown_kernel_mode_is_a_clear_error():
    done = _python("import davi.model.jit", DAVI_KERNELS="fast")
    assert done.returncode != 0
    assert "environment variable DAVI_KERNELS = 'fast': allowed are 'aot', 'jit'" in done.stderr


@pytest.mark.parametrize("rows, cols", [(1, 1), (2, 4), (3, 5), (16, 13), (7, 8), (216, 15)])
def test_the_kernels_matrix_product_is_numpys(rows, cols):
    """product_nt (the estimator kernels' product, blocked by two rows and four columns) for odd and
    even row counts and column counts around the blocking."""
    from davi.control.laws.estimator.kernel import product_nt
    rng = np.random.default_rng(rows * 100 + cols)
    a, bt = rng.normal(size=(rows, 332)), rng.normal(size=(cols, 332))
    out = np.full((rows, cols), np.nan)
    product_nt(a, bt, out)
    np.testing.assert_allclose(out, a @ bt.T, rtol=1e-12, atol=1e-12 * np.abs(a @ bt.T).max())
