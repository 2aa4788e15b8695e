"""The even-odd point-in-polygon test of :class:`amsim.geo.EvenOddRegion`, compiled: every
lake, island, no-fly area and fence asks it each control period. A module of its own so that
importing :mod:`amsim.geo` (the ground station does, for ``Home``) does not import numba."""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def even_odd(edges, n_m, e_m):
    """The even-odd rule at (n, e) over ``edges`` rows (n1, n2, e1, de/dn): the crossings of a
    ray to +east, edge by edge (the same comparisons as :meth:`amsim.geo.EvenOddRegion.contains_many`)."""
    inside = False
    for i in range(edges.shape[0]):
        n1, n2 = edges[i, 0], edges[i, 1]
        if (n1 > n_m) != (n2 > n_m) and e_m < edges[i, 2] + (n_m - n1) * edges[i, 3]:
            inside = not inside
    return inside
