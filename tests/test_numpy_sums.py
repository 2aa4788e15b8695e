"""amsim.numpy_sums adds as NumPy does, bit for bit (the compiled gusts rely on it)."""

from __future__ import annotations

import numpy as np
import pytest

from amsim.numpy_sums import (
    affine,
    reduce_add,
    rows_then_matvec,
    scaled_reduce_add,
    scaled_rows_then_matvec,
)


@pytest.mark.parametrize("n", [0, 1, 2, 7, 8, 9, 15, 16, 17, 24, 32, 127, 128])
def test_reduce_add_is_numpy_sum_bit_for_bit(n: int) -> None:
    rng = np.random.default_rng(n)
    for _ in range(200):
        a = rng.standard_normal(n) * rng.uniform(0.01, 100.0)
        assert reduce_add(a) == np.add.reduce(a)
    # a plain left-to-right sum differs from NumPy's often enough that the test can fail
    if n >= 24:
        a = rng.standard_normal((500, n))
        assert any(sum(row.tolist()) != np.add.reduce(row) for row in a)


def test_signed_zeros_as_numpy() -> None:
    z = np.full(24, -0.0)
    assert np.signbit(reduce_add(z)) == np.signbit(np.add.reduce(z))


def test_rows_then_matvec_is_numpy() -> None:
    rng = np.random.default_rng(3)
    for _ in range(500):
        b, m, off = rng.standard_normal((3, 24)), rng.standard_normal((3, 3)), rng.standard_normal(3)
        assert np.array_equal(rows_then_matvec(b, m, off), off + m @ np.add.reduce(b, axis=1))


def test_more_than_a_block_is_refused() -> None:
    with pytest.raises(ValueError, match="at most 128"):
        reduce_add(np.zeros(129))


def test_the_compiled_products_are_numpy_ufuncs_bit_for_bit() -> None:
    """The gusts' and waves' phases and products (amsim.world) as NumPy's ufuncs give them."""
    rng = np.random.default_rng(4)
    for shape in ((3, 24), (32,)):
        a, c, out = rng.uniform(0.0, 30.0, shape), rng.uniform(0.0, 6.3, shape), np.empty(shape)
        for t in rng.uniform(0.0, 900.0, 300):
            affine(a, float(t), c, out)
            assert np.array_equal(out, np.add(np.multiply(a, t), c))
    for _ in range(300):
        s, b = rng.standard_normal(32), rng.standard_normal(32)
        assert scaled_reduce_add(s, b.copy()) == np.add.reduce(np.multiply(s, b))
        s2, b2 = rng.standard_normal((3, 24)), rng.standard_normal((3, 24))
        m, off = rng.standard_normal((3, 3)), rng.standard_normal(3)
        assert np.array_equal(scaled_rows_then_matvec(s2, b2.copy(), m, off),
                              off + m @ np.add.reduce(np.multiply(s2, b2), axis=1))
