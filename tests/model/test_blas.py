"""The BLAS thread pool switch (model/blas.py): the linear engine's loop, a study's processes."""
import numpy as np
import pytest

from davi.model import blas


def test_one_thread_inside_and_the_counts_restored_after():
    np.dot(np.ones((2, 2)), np.ones((2, 2)))                 # numpy's BLAS loaded
    pools = blas._pools()
    if not pools:
        pytest.skip("no OpenBLAS library in this process")
    before = [get() for _, get in pools]
    with blas.one_thread():
        assert [get() for _, get in pools] == [1] * len(pools)
    assert [get() for _, get in pools] == before
    with pytest.raises(RuntimeError):
        with blas.one_thread():
            raise RuntimeError("a failing block restores the counts too")
    assert [get() for _, get in pools] == before


def test_a_library_loaded_inside_the_block_starts_with_one_thread():
    """scipy's own OpenBLAS, loaded inside the block, is found and holds one thread; numpy's comes back
    to its count and the variable to its value after the block (a fresh process: scipy not loaded yet)."""
    import subprocess
    import sys
    code = """
import os, numpy as np
from davi.model import blas
os.environ.pop(blas.THREADS_VARIABLE, None)
first = blas._pools()
before = [get() for _, get in first]
with blas.one_thread():
    inside = os.environ.get(blas.THREADS_VARIABLE)
    import scipy.linalg
    scipy.linalg.solve(np.eye(3), np.ones(3))
    later = blas._pools()[len(first):]
print(len(first), len(later), before == [get() for _, get in first], inside,
      all(get() == 1 for _, get in later), os.environ.get(blas.THREADS_VARIABLE))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    if out[0] == "0" or out[1] == "0":
        pytest.skip("numpy and scipy do not load OpenBLAS libraries of their own here")
    assert out[2:] == ["True", "1", "True", "None"]


def test_released_gives_back_the_outer_count_inside_a_block_and_nothing_outside():
    np.dot(np.ones((2, 2)), np.ones((2, 2)))
    pools = blas._pools()
    if not pools:
        pytest.skip("no OpenBLAS library in this process")
    get = pools[0][1]
    outside = get()
    with blas.released():                    # no block: nothing changes
        assert get() == outside
    with blas.one_thread():
        with blas.released():
            assert get() == outside
            with blas.released():            # nested: the outer one still holds the count after
                pass
            assert get() == outside
        assert get() == 1
        blas.set_threads(1)                  # for good (a forked worker): released() keeps to it
        with blas.released():
            assert get() == 1
    assert get() == outside
