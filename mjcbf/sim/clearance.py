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


@numba.njit(cache=True)
def min_gap_dense(pos: np.ndarray, r: np.ndarray, dim: int) -> float:
    """``min (|p_i - p_j| - (r_i + r_j))`` over every pair ``i < j``, in [m]
    (``inf`` for fewer than two centres), for the few agents where every pair
    is compared, without the (n, n, d) temporaries of the numpy expression
    it replaces, ``sqrt(einsum("ijk,ijk->ij", d, d)) - (r[:, None] +
    r[None, :])`` with ``d = pos[:, None] - pos[None, :]``. The squares of
    ``p_i - p_j`` are added as that einsum adds them on the machines this
    project is tested on: ``x^2 + y^2`` in the plane, ``(x^2 + z^2) + y^2``
    in space (its vector loop pairs the first and third lanes); a test
    compares the two to the bit, so the minimum clearance of every run is
    the same float as before, and now the same on every machine.

    Args:
        pos: Centres (n, 3) (MuJoCo's ``geom_xpos`` rows), in [m]; the first
            ``dim`` (2 or 3) coordinates count. r: Radii (n,), in [m].
    """
    n = pos.shape[0]
    best = math.inf
    for i in range(n):
        for j in range(i + 1, n):
            x = pos[i, 0] - pos[j, 0]
            y = pos[i, 1] - pos[j, 1]
            if dim == 3:
                z = pos[i, 2] - pos[j, 2]
                s = (x * x + z * z) + y * y
            else:
                s = x * x + y * y
            gap = math.sqrt(s) - (r[i] + r[j])
            if gap < best:
                best = gap
    return best


@numba.njit(cache=True)
def min_gap_to_spheres(pos: np.ndarray, r: np.ndarray, centre: np.ndarray, radius: np.ndarray,
                       dim: int) -> float:
    """``min (|p_i - c_k| - r_i - R_k)`` over every sphere ``i`` and sphere
    obstacle ``k``, in [m] (``inf`` without obstacles): the floats of the
    numpy expression ``norm(pos - c_k, axis=1) - r - R_k`` it replaces
    (squares added in axis order; tests).

    Args:
        pos: Centres (n, 3) [m]; the first ``dim`` coordinates count.
        r: Radii (n,) [m]. centre: Obstacle centres (m, 3) [m].
        radius: Obstacle radii (m,) [m].
    """
    best = math.inf
    for k in range(centre.shape[0]):
        for i in range(pos.shape[0]):
            s = 0.0
            for c in range(dim):
                t = pos[i, c] - centre[k, c]
                s += t * t
            gap = math.sqrt(s) - r[i] - radius[k]
            if gap < best:
                best = gap
    return best


@numba.njit(cache=True)
def sphere_gap_lower(p: np.ndarray, r: float, centre: np.ndarray, rot: np.ndarray,
                     aabb: np.ndarray) -> float:
    """A lower bound of a sphere's gap to a geom, in [m]: the distance from
    the sphere's centre ``p`` (3,) to the geom's bounding box, minus its
    radius ``r``. The box (MuJoCo's ``geom_aabb`` row ``aabb`` (6,): centre
    and half sizes in the geom's frame) holds the geom, so the geom's true
    distance is at least this; ``centre`` (3,) and ``rot`` (9,) are its
    ``geom_xpos`` and ``geom_xmat`` (row-major: world = rot @ local)."""
    s = 0.0
    for a in range(3):
        q = 0.0
        for b in range(3):
            q += rot[3 * b + a] * (p[b] - centre[b])
        e = abs(q - aabb[a]) - aabb[3 + a]
        if e > 0.0:
            s += e * e
    return math.sqrt(s) - r


@numba.njit(cache=True)
def gap_candidates(pos: np.ndarray, r: np.ndarray, centre: np.ndarray, rot: np.ndarray,
                   aabb: np.ndarray, above: float) -> np.ndarray:
    """The pairs (sphere ``i``, geom ``k``) whose lower bound
    (:func:`sphere_gap_lower`) is not ``>= above``: every pair whose gap can
    be below ``above`` (and some that cannot), as an array (c, 2).

    Args:
        pos: Sphere centres (n, 3) [m]. r: Their radii (n,) [m].
        centre, rot, aabb: The geoms' ``geom_xpos`` (m, 3), ``geom_xmat``
            (m, 9) and ``geom_aabb`` (m, 6) rows.
        above: [m].
    """
    n, m = pos.shape[0], centre.shape[0]
    out = np.empty((n * m, 2), dtype=np.int64)
    c = 0
    for k in range(m):
        for i in range(n):
            if not sphere_gap_lower(pos[i], r[i], centre[k], rot[k], aabb[k]) >= above:
                out[c, 0] = i
                out[c, 1] = k
                c += 1
    return out[:c]


jitcache.refresh("clearance", jitcache.kernels(globals()), ("clearance", "../cells"), __file__)
