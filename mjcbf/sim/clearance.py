"""The smallest gap between spheres closer than a cut-off, on a grid (numba).

The contact monitor's ``min_clearance`` of a large swarm is the smallest
``|p_i - p_j| - r_i - r_j`` over the pairs whose centres are closer than a
cut-off (:meth:`mjcbf.sim.contacts.ContactMonitor._grid_clearance`). The
centres are binned by :func:`mjcbf.cells.bin_points` (a counting sort into
cells, no tree to build) and each point is compared with its neighbour
cells; squared distances are summed in axis order and each gap is ``sqrt``
of that ``- r_i - r_j`` with ``i < j``, as the tree's caller computes it, so
the smallest gap is the same float.

The cells are at least the cut-off wide, and wider where cells of the
cut-off's width would far outnumber the centres (a crowd spread over a wide
area with a small cut-off, as a swarm's minimum clearance is once it is
below 1 m): wider cells find the same pairs (each within a cell or its
neighbours) and compare a few more. Only where even that would compare far
more pairs than there are centres (a dense cluster far from the rest) does
the search decline and the caller build a k-d tree.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..cells import PAD, bin_points, comparisons, grown_cell, span, sq_dist
from ..qp import jitcache


@numba.njit(cache=True)
def min_gap_within(pos: np.ndarray, r: np.ndarray, cutoff: float) -> float:
    """``min (|p_i - p_j| - r_i - r_j)`` over the pairs with centre distance
    ``<= cutoff (1 + mjcbf.cells.PAD)``, in [m]: every pair with
    ``|p_i - p_j| < cutoff`` is included, and no other.

    Args:
        pos: Centres (n, d), d = 2 or 3, in [m]. r: Radii (n,), in [m].
        cutoff: Centre distance (> 0), in [m].

    Returns:
        The smallest gap; ``inf`` without pairs; ``nan`` where cells grown
        beyond the cut-off would compare far more pairs than there are
        centres (``64 n + 4096``: a dense cluster beside a wide extent; the
        caller's k-d tree is the better search there) or the extent is not
        finite.
    """
    n = pos.shape[0]
    if n < 2:
        return math.inf
    if not cutoff > 0.0:
        return math.nan
    reach = cutoff * (1.0 + PAD)
    cell = grown_cell(pos, reach)
    if math.isnan(cell):
        return math.nan
    key, first, order, delta = bin_points(pos, cell)
    if first.shape[0] == 0:
        return math.nan
    if cell > reach and comparisons(key, first, order, delta) > 64 * n + 4096:
        # (grown cells comparing far more than the pairs within the cut-off;
        # cells of the cut-off's width compare a bounded multiple of those)
        return math.nan
    r2 = reach * reach
    best = math.inf
    for s_ in range(n):
        i = order[s_]
        k = key[i]
        for t in range(-1, delta.shape[0]):
            s, e_ = span(first, delta, k, s_, t)
            for u in range(s, e_):
                j = order[u]
                d2 = sq_dist(pos, i, j)
                if d2 <= r2:
                    p, q = (i, j) if i < j else (j, i)
                    gap = math.sqrt(d2) - r[p] - r[q]
                    if gap < best:
                        best = gap
    return best


jitcache.refresh("clearance", jitcache.kernels(globals()), ("clearance", "../cells"), __file__)
