"""The nominal plant's frequency responses through the on-disk cache are the computed ones, bit for bit."""
from __future__ import annotations

import numpy as np

from davi.control import secondary_path
from davi.control.secondary_path import channel_response, persist_responses


def test_persisted_responses_are_the_computed_ones(coarse_linear, session_cache):
    lp = coarse_linear
    freq = np.linspace(15.5, 18.5, 5)                    # a grid no other test asks for
    channels = [f"{lp.sensor_names[0]}:z", "strut_FR"]
    computed = channel_response(lp, channels, freq, lp.B_act)
    before = set(session_cache.glob("frequency-response-*.npz"))
    secondary_path._RESPONSES.clear()
    persist_responses()
    try:
        stored = channel_response(lp, channels, freq, lp.B_act)         # computed, then written
        secondary_path._RESPONSES.clear()
        read = channel_response(lp, channels, freq, lp.B_act)           # read back from the cache
    finally:
        persist_responses(False)
        secondary_path._RESPONSES.clear()
    assert len(set(session_cache.glob("frequency-response-*.npz")) - before) == 1
    assert np.array_equal(stored, computed) and np.array_equal(read, computed)
