"""The smallest gap between spheres closer than a cut-off, on a grid (numba).

The contact monitor's ``min_clearance`` of a large swarm is the smallest
``|p_i - p_j| - r_i - r_j`` over the pairs whose centres are closer than a
cut-off (:meth:`mjcbf.sim.contacts.ContactMonitor._grid_clearance`). The
pairs come from :func:`mjcbf.cells.pairs_within` (a counting sort into
cells, no tree to build), with their squared distances summed in axis order;
each gap is ``sqrt`` of that ``- r_i - r_j`` with ``i < j``, as the tree's
caller computes it, so the smallest gap is the same float.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..cells import pairs_within
from ..qp import jitcache


@numba.njit(cache=True)
def min_gap_within(pos: np.ndarray, r: np.ndarray, cutoff: float) -> float:
    """``min (|p_i - p_j| - r_i - r_j)`` over the pairs with centre distance
    ``<= cutoff (1 + mjcbf.cells.PAD)``, in [m]: every pair with
    ``|p_i - p_j| < cutoff`` is included.

    Args:
        pos: Centres (n, d), d = 2 or 3, in [m]. r: Radii (n,), in [m].
        cutoff: Centre distance (> 0), in [m].

    Returns:
        The smallest gap; ``inf`` without pairs; ``nan`` where the cells
        would be many more than the centres (a sparse crowd or a tiny
        ``cutoff``: the caller's k-d tree is the better search there).
    """
    if pos.shape[0] < 2:
        return math.inf
    a, b, d2, ok = pairs_within(pos, cutoff)
    if not ok:
        return math.nan
    best = math.inf
    for t in range(a.shape[0]):
        p, q = (a[t], b[t]) if a[t] < b[t] else (b[t], a[t])
        gap = math.sqrt(d2[t]) - r[p] - r[q]
        if gap < best:
            best = gap
    return best


jitcache.refresh("clearance", jitcache.kernels(globals()), ("clearance", "../cells"), __file__)
