"""Points binned into a grid of square (cubic) cells by a counting sort (numba).

Two searches of a swarm's neighbours use it: the controller's candidate
pairs (:meth:`mjcbf.controllers.cbfvo.neighbours.Neighbours.tree_edges`, via
:func:`pairs_within`) and the contact monitor's smallest clearance
(:func:`mjcbf.sim.clearance.min_gap_within`). Binning is a counting sort of
the cell keys, O(n + cells): no tree to build each step. A point is compared
with the rest of its own cell and with the ``(3^d - 1) / 2`` neighbour cells
whose key is larger, so each pair of neighbouring cells is seen once
(:func:`comparisons`, :func:`span`, :func:`sq_dist`: the scan both searches
share). Where the cells would far outnumber the points (a sparse crowd),
:func:`bin_points` declines: the controller then uses a k-d tree, the
clearance search wider cells (:func:`grown_cell`).
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def max_cells(n: int) -> float:
    """The most cells :func:`bin_points` makes for ``n`` points (it declines
    beyond them)."""
    return 8.0 * n + 4096.0


@numba.njit(cache=True)
def grown_cell(pos: np.ndarray, cell: float) -> float:
    """The smallest side ``>= cell`` (grown by factors) whose grid over
    ``pos``'s (n, d) extent has at most :func:`max_cells` cells, in [m];
    ``nan`` where the extent is not finite. Cells wider than a search's
    cut-off find the same pairs within it (each within a cell or its
    neighbours) and compare a few more."""
    n, dim = pos.shape
    budget = max_cells(n)
    ext = np.empty(dim)
    for e in range(dim):
        ext[e] = pos[:, e].max() - pos[:, e].min()
        if not ext[e] < 1e300:
            return math.nan
    for _ in range(200):
        cells = 1.0
        for e in range(dim):   # (as bin_points counts them, a ring of empty cells included)
            cells *= math.floor(ext[e] / cell + 3.0)
        if cells <= budget:
            return cell
        # (each round at least 5 % wider: the ring of empty cells makes the
        # count shrink slower than the side grows)
        cell *= max(1.05, (cells / budget) ** (1.0 / dim))
    return math.nan


@numba.njit(cache=True)
def bin_points(pos: np.ndarray, cell: float):
    """Bin ``pos`` into cells of side ``cell``.

    Args:
        pos: Points (n, d), d = 2 or 3, in [m]. cell: Cell side (> 0), in [m].

    Returns:
        ``(key, first, order, delta)``: each point's cell key (n,); the start
        of each cell's run in ``order`` (cells + 1,) (cell ``c``'s points are
        ``order[first[c]:first[c + 1]]``, in index order); the key offsets of
        the later neighbour cells ((3^d - 1) / 2,). ``first`` is empty where
        the cells would be many more than the points (``8 n + 4096``), the
        extent is not finite or ``cell`` is not positive.
    """
    n, dim = pos.shape
    nothing = np.empty(0, dtype=np.int64)
    if not cell > 0.0:
        return nothing, nothing, nothing, nothing
    lo = np.empty(dim)
    stride = np.empty(dim, dtype=np.int64)
    cells = 1.0
    for e in range(dim):
        lo[e] = pos[:, e].min() if n else 0.0
        w = ((pos[:, e].max() - lo[e]) / cell if n else 0.0) + 3.0   # (a ring of empty cells)
        if not w < 1e9:
            return nothing, nothing, nothing, nothing
        stride[e] = int(cells)
        cells *= int(w)
    if not cells <= max_cells(n):
        return nothing, nothing, nothing, nothing
    # key = sum_e c_e stride_e, c_e = floor((x_e - lo_e) / cell) + 1 in [1, span_e - 2].
    key = np.empty(n, dtype=np.int64)
    for i in range(n):
        k = 0
        for e in range(dim):
            k += (int((pos[i, e] - lo[e]) / cell) + 1) * stride[e]
        key[i] = k
    first = np.zeros(int(cells) + 1, dtype=np.int64)
    for i in range(n):
        first[key[i] + 1] += 1
    for c in range(1, first.shape[0]):
        first[c] += first[c - 1]
    fill = first.copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        order[fill[key[i]]] = i
        fill[key[i]] += 1
    nd = 0
    delta = np.empty(3 ** dim, dtype=np.int64)
    for m in range(3 ** dim):
        q, k = m, 0
        for e in range(dim):
            k += (q % 3 - 1) * stride[e]
            q //= 3
        if k > 0:
            delta[nd] = k
            nd += 1
    return key, first, order, delta[:nd].copy()


PAD = 1e-9
"""Relative padding of :func:`pairs_within`'s cell and cut-off: round-off in
the binning cannot split a pair closer than the radius over two cells that are
not neighbours, and the set is a superset of any distance arithmetic's pairs
within ``radius`` (a caller filters with its own)."""


@numba.njit(cache=True)
def pairs_within(pos: np.ndarray, radius: float):
    """Every pair of points with centre distance ``<= radius (1 + PAD)``.

    Args:
        pos: Points (n, d), d = 2 or 3, in [m]. radius: Cut-off (> 0), in [m].

    Returns:
        ``(a, b, d2, ok)``: the pairs (P,) each once, ``a != b``, in no
        particular order, and their squared centre distances (P,) in [m^2]
        (the squared differences summed in axis order); ``ok`` is False (and
        the arrays empty) where :func:`bin_points` declines.
    """
    n = pos.shape[0]
    key, first, order, delta = bin_points(pos, radius * (1.0 + PAD))
    a_ = np.empty(0, dtype=np.int64)
    if first.shape[0] == 0:
        return a_, a_.copy(), np.empty(0), False
    r2 = (radius * (1.0 + PAD)) ** 2
    # One pass without a branch on the distance: room for every comparison
    # (each point's later neighbours in the cells it is compared with), and
    # each comparison writes its pair and advances by whether it is a pair.
    room = 1 + comparisons(key, first, order, delta)
    a_ = np.empty(room, dtype=np.int64)
    b_ = np.empty(room, dtype=np.int64)
    d2_ = np.empty(room)
    q = 0
    for s_ in range(n):
        i = order[s_]
        k = key[i]
        for t in range(-1, delta.shape[0]):
            s, e_ = span(first, delta, k, s_, t)
            for u in range(s, e_):
                j = order[u]
                d2 = sq_dist(pos, i, j)
                a_[q] = i
                b_[q] = j
                d2_[q] = d2
                q += np.int64(d2 <= r2)
    return a_[:q].copy(), b_[:q].copy(), d2_[:q].copy(), True


@numba.njit(cache=True)
def comparisons(key: np.ndarray, first: np.ndarray, order: np.ndarray,
                delta: np.ndarray) -> int:
    """How many pairs a scan of :func:`bin_points`' cells compares: each
    point with the rest of its own cell and with the later neighbour cells
    (:func:`span`)."""
    room = 0
    for s_ in range(order.shape[0]):
        k = key[order[s_]]
        room += first[k + 1] - s_ - 1
        for t in range(delta.shape[0]):
            room += first[k + delta[t] + 1] - first[k + delta[t]]
    return room


@numba.njit(cache=True)
def span(first: np.ndarray, delta: np.ndarray, k: int, s_: int, t: int):
    """The run ``order[s:e]`` the point at ``order[s_]`` (in cell ``k``) is
    compared with at step ``t`` of ``-1 .. len(delta) - 1``: the rest of its
    own cell, then each later neighbour cell."""
    if t < 0:
        return s_ + 1, first[k + 1]
    return first[k + delta[t]], first[k + delta[t] + 1]


@numba.njit(cache=True)
def sq_dist(pos: np.ndarray, i: int, j: int) -> float:
    """``|pos[j] - pos[i]|^2``, the squared differences summed in axis order."""
    d2 = (pos[j, 0] - pos[i, 0]) * (pos[j, 0] - pos[i, 0])
    for e in range(1, pos.shape[1]):
        de = pos[j, e] - pos[i, e]
        d2 += de * de
    return d2
