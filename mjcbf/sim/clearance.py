"""The smallest gap between spheres closer than a cut-off, on a grid (numba).

The contact monitor's ``min_clearance`` of a large swarm is the smallest
``|p_i - p_j| - r_i - r_j`` over the pairs whose centres are closer than a
cut-off (:meth:`mjcbf.sim.contacts.ContactMonitor._grid_clearance`). Here the
centres are binned into cells of the cut-off's size (:mod:`mjcbf.cells`: a
counting sort, no tree to build), and each centre is compared with the others of its cell and
of the half of the 3^d neighbour cells that come after its own, so each pair
of neighbouring cells is seen once. Every pair closer than the cut-off is
among them, and each pair's gap is computed as the tree's caller computes it
(``sqrt`` of the squared differences summed in axis order, then ``- r_i -
r_j`` with ``i < j``), so the smallest gap is the same float.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..cells import bin_points
from ..qp import jitcache


@numba.njit(cache=True)
def min_gap_within(pos: np.ndarray, r: np.ndarray, cutoff: float) -> float:
    """``min (|p_i - p_j| - r_i - r_j)`` over pairs in neighbouring cells of
    size ``cutoff``, in [m]: every pair with ``|p_i - p_j| < cutoff`` (up to
    the round-off of the binning) is included; others may be (their centres
    are about ``cutoff`` apart or more).

    Args:
        pos: Centres (n, d), d = 2 or 3, in [m]. r: Radii (n,), in [m].
        cutoff: Centre distance (> 0), in [m].

    Returns:
        The smallest gap; ``inf`` without pairs; ``nan`` where the cells
        would be many more than the centres (a sparse crowd or a tiny
        ``cutoff``: the caller's k-d tree is the better search there).
    """
    n, dim = pos.shape
    if n < 2:
        return math.inf
    key, first, order, delta = bin_points(pos, cutoff)
    if first.shape[0] == 0:
        return math.nan
    nd = delta.shape[0]
    best = math.inf
    for a in range(n):
        i = order[a]
        k = key[i]
        for t in range(-1, nd):
            if t < 0:
                s, e_ = a + 1, first[k + 1]      # (the rest of its own cell)
            else:
                s, e_ = first[k + delta[t]], first[k + delta[t] + 1]
            for b in range(s, e_):
                j = order[b]
                p, q = (i, j) if i < j else (j, i)
                d2 = (pos[p, 0] - pos[q, 0]) * (pos[p, 0] - pos[q, 0])
                for e in range(1, dim):
                    de = pos[p, e] - pos[q, e]
                    d2 += de * de
                gap = math.sqrt(d2) - r[p] - r[q]
                if gap < best:
                    best = gap
    return best


jitcache.refresh("clearance", jitcache.kernels(globals()), ("clearance", "../cells"), __file__)
