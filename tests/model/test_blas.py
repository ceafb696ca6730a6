"""The BLAS thread pool switch of the linear engine's loop (model/blas.py)."""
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
