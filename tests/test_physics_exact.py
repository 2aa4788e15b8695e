"""amsim.physics.exact: the scalar 3x3 algebra of the compiled loops is bit for bit what
numba's ``@`` (BLAS) and ``np.linalg.solve`` (LAPACK) give, the sign of zero included."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from amsim.physics import exact

N_RANDOM = 200_000


@njit(cache=True)
def _same(a, b):
    return a == b and np.copysign(1.0, a) == np.copysign(1.0, b)


@njit(cache=True)
def _draw(n):
    """Random values over many magnitudes, with zeros, negative zeros and ones."""
    out = np.random.standard_normal(n) * np.exp(np.random.standard_normal() * 3.0)
    for i in range(n):
        r = np.random.random()
        if r < 0.15:
            out[i] = 0.0
        elif r < 0.22:
            out[i] = -0.0
        elif r < 0.25:
            out[i] = 1.0
    return out


@njit(cache=True)
def _products_mismatches(n, seed):
    np.random.seed(seed)
    bad = np.zeros(3, np.int64)
    for _ in range(n):
        A = _draw(9).reshape((3, 3))
        v = _draw(3)
        ref_n, ref_t, ref_row = A @ v, A.T @ v, A[2, :] @ v
        for i in range(3):
            if not _same(exact.mv(A[i, 0], A[i, 1], A[i, 2], v[0], v[1], v[2]), ref_n[i]):
                bad[0] += 1
            if not _same(exact.dot(A[0, i], A[1, i], A[2, i], v[0], v[1], v[2]), ref_t[i]):
                bad[1] += 1
        if not _same(exact.dot(A[2, 0], A[2, 1], A[2, 2], v[0], v[1], v[2]), ref_row):
            bad[2] += 1
    return bad


def test_matrix_vector_products_are_blas_bit_for_bit():
    assert list(_products_mismatches(N_RANDOM, 1)) == [0, 0, 0]


@njit(cache=True)
def _solve(M, b):
    return np.linalg.solve(M, b)


@njit(cache=True)
def _solve_mismatches(M, f, bs):
    bad = 0
    for k in range(bs.shape[0]):
        b = bs[k]
        ref = _solve(M, b)
        x = exact.lu_solve(f, 0, b[0], b[1], b[2])
        for i in range(3):
            if not _same(x[i], ref[i]):
                bad += 1
    return bad


@pytest.mark.parametrize("structure", ["vessel", "general"])
def test_lu_solve_is_np_linalg_solve_bit_for_bit(structure):
    rng = np.random.default_rng(5)
    bad = total = 0
    for k in range(500):
        if structure == "vessel":  # M_RB + M_A's zeros (eq. 22, 30); coupled or not
            M = np.zeros((3, 3))
            M[0, 0], M[1, 1], M[2, 2] = rng.uniform(1, 10), rng.uniform(1, 15), rng.uniform(0.05, 2)
            if k % 2:
                M[1, 2], M[2, 1] = rng.normal(0, 2), rng.normal(0, 2)
        else:  # every pivoting order
            M = rng.standard_normal((3, 3))
        f = exact.lu_factors(M)
        bs = rng.standard_normal((N_RANDOM // 500, 3)) * np.exp(rng.standard_normal((N_RANDOM // 500, 1)) * 3)
        bs[::5, k % 3] = 0.0
        bs[::7, (k + 1) % 3] = -0.0
        bad += _solve_mismatches(M, f, bs)
        total += len(bs)
    assert bad == 0, f"{bad} of {total} solves differ"


def test_lu_factors_refuse_a_singular_matrix():
    with pytest.raises(np.linalg.LinAlgError):
        exact.lu_factors(np.zeros((3, 3)))
