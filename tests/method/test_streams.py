"""Streams: batch invariance, binding, take."""

import numpy as np
import pytest

from resilient.method.streams import Streams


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


def test_block_size_does_not_change_the_numbers_and_draws_stay_valid_after_refills():
    rngs = lambda: [np.random.default_rng(s) for s in (7, 8, 9)]  # noqa: E731
    a, b = Streams(rngs(), block=1), Streams(rngs(), block=5)
    kept = []
    for _ in range(12):  # several refills of b's buffer
        x, y = a.normal("n", (4, 4)), b.normal("n", (4, 4))
        np.testing.assert_array_equal(x, y)
        np.testing.assert_array_equal(a.uniform("u", 3), b.uniform("u", 3))
        kept.append((x.copy(), y))
    for x, y in kept:  # a view handed out before a refill is not overwritten by it
        np.testing.assert_array_equal(x, y)


def test_take_mid_block_continues_each_run_where_it_was():
    full = Streams([np.random.default_rng(s) for s in range(4)], block=4)
    for _ in range(3):
        full.normal("n", 2)
    sub = full.take([3, 1])
    alone = Streams(np.random.default_rng(1), block=4)
    for _ in range(3):
        alone.normal("n", 2)
    for _ in range(6):
        np.testing.assert_array_equal(sub.normal("n", 2)[1], alone.normal("n", 2))
    with pytest.raises(ValueError, match="index"):
        full.take([4])
