"""The BLAS thread pools (model/blas.py): the linear engine's loop, a study's processes."""
import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from davi.model import blas


@pytest.fixture
def two_threads():
    """numpy's BLAS loaded and at two threads for the test (the counts restored after it)."""
    np.dot(np.ones((2, 2)), np.ones((2, 2)))
    if not blas.threads():
        pytest.skip("no BLAS library that threadpoolctl controls in this process")
    with threadpool_limits(limits=2, user_api=blas.API):
        yield


def test_one_thread_inside_and_the_counts_restored_after(two_threads):
    before = blas.threads()
    with blas.one_thread():
        assert blas.threads() == [1] * len(before)
    assert blas.threads() == before
    with pytest.raises(RuntimeError):
        with blas.one_thread():
            raise RuntimeError("a failing block restores the counts too")
    assert blas.threads() == before


def test_released_gives_back_the_outer_count_inside_a_block_and_nothing_outside(two_threads):
    outside = blas.threads()
    with blas.released():                    # no block: nothing changes
        assert blas.threads() == outside
    with blas.one_thread():
        with blas.released():
            assert blas.threads() == [2] * len(outside)
            with blas.released():            # nested: the outer one still holds the count after
                pass
            assert blas.threads() == [2] * len(outside)
        assert blas.threads() == [1] * len(outside)
        blas.set_threads(1)                  # for good (a forked worker): released() keeps to it
        with blas.released():
            assert blas.threads() == [1] * len(outside)
    assert blas.threads() == outside
