"""Streams: batch invariance, binding, take."""

import numpy as np
import pytest

from resilient.streams import Streams


def test_single_and_batched_runs_draw_the_same_numbers():
    a = Streams(np.random.default_rng(5))
    b = Streams([np.random.default_rng(4), np.random.default_rng(5)])
    for _ in range(40):
        np.testing.assert_array_equal(a.normal("x", (3, 2)), b.normal("x", (3, 2))[1])
    t = b.take([1])
    np.testing.assert_array_equal(a.uniform("u", 4), t.uniform("u", 4)[0])


def test_stream_bound_to_one_kind_and_shape():
    s = Streams(np.random.default_rng(0))
    s.normal("x", 3)
    with pytest.raises(ValueError, match="name"):
        s.uniform("x", 3)
    with pytest.raises(TypeError, match="rngs"):
        Streams([3])
