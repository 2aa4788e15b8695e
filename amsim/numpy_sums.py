"""NumPy's float64 sums, compiled: the same bits as ``np.add.reduce`` in numba code.

NumPy adds a float64 array (along a contiguous axis) by pairwise summation — eight
accumulators over a block of up to 128 values (halves above that, not done here) — starting
from the identity 0.0 (``numpy/_core/src/umath/loops_utils.h.src``, ``pairwise_sum``). A plain loop
rounds differently, so a compiled replacement of ``np.sum`` must add in this order for a
simulation to stay bit-identical. :func:`reduce_add` does; ``tests/test_numpy_sums.py``
compares it with NumPy.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_BLOCK = 128  # NumPy's PW_BLOCKSIZE


@njit(cache=True)
def _pairwise(a, lo, n):
    """NumPy's ``pairwise_sum`` of ``a[lo:lo + n]`` for ``n <= 128`` (one block: above it
    NumPy recurses on halves, which numba's cache does not load back safely)."""
    if n > _BLOCK:
        raise ValueError("numpy_sums adds at most 128 values")
    if n < 8:
        res = -0.0
        for i in range(n):
            res += a[lo + i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    while i < n - (n % 8):
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@njit(cache=True)
def reduce_add(a):
    """``np.add.reduce(a)`` of a contiguous 1-D float64 array of at most 128 values, bit
    for bit."""
    return 0.0 + _pairwise(a, 0, a.shape[0])


@njit(cache=True)
def rows_then_matvec(b, m, offset):
    """``offset + m @ np.add.reduce(b, axis=1)`` for a C-contiguous 2-D ``b`` (NumPy's bits:
    the rows summed as :func:`reduce_add`, numba's ``@`` is NumPy's)."""
    rows = b.shape[0]
    s = np.empty(rows)
    for i in range(rows):
        s[i] = 0.0 + _pairwise(b[i], 0, b.shape[1])
    return offset + m @ s


@njit(cache=True)
def affine(a, t, c, out):
    """``out = a * t + c`` elementwise for C-contiguous arrays: ``np.multiply`` then
    ``np.add``, two roundings each as NumPy's (no fused multiply-add: numba's default)."""
    fa, fc, fo = a.ravel(), c.ravel(), out.ravel()
    for i in range(fo.shape[0]):
        fo[i] = fa[i] * t + fc[i]


@njit(cache=True)
def scaled_rows_then_matvec(s, b, m, offset):
    """``b *= s`` (``np.multiply(s, b, out=b)``), then :func:`rows_then_matvec`."""
    for i in range(b.shape[0]):
        for j in range(b.shape[1]):
            b[i, j] = s[i, j] * b[i, j]
    return rows_then_matvec(b, m, offset)


@njit(cache=True)
def scaled_reduce_add(s, b):
    """``b *= s`` (``np.multiply(s, b, out=b)``) for 1-D arrays, then :func:`reduce_add`."""
    for i in range(b.shape[0]):
        b[i] = s[i] * b[i]
    return reduce_add(b)


@njit(cache=True)
def gust_and_wave_sums(gust_amp, b_gust, axes, mean, wave_amp, b_wave):
    """:func:`scaled_rows_then_matvec` (the wind: its north and east) and
    :func:`scaled_reduce_add` (the waves' sum) in one call: ``(w_n, w_e, wave_sum)``."""
    w = scaled_rows_then_matvec(gust_amp, b_gust, axes, mean)
    return w[0], w[1], scaled_reduce_add(wave_amp, b_wave)
