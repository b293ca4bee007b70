"""Closest points of boxes and capsules as objects of the pair kernel (numba).

:func:`mjcbf.qp.pair_kernel.group_rows` builds the rows of candidate pairs
``(agent n, object j)`` from per-object arrays. A closest point of a box or
capsule (:meth:`mjcbf.controllers.cbfvo.static.StaticRows.closest`) belongs
to one agent, so :func:`merge` appends one object per closest point (at the
point, at rest, radius 0, share 1, capacity ``inf``) and merges these pairs
into the agent-sorted pair list, so that one kernel call gives every row of
the group in one owner-sorted block: per agent its pairs (by object), then
its closest points (by obstacle).
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def merge(n_, j_, dist, n_s, rel, kappa_s, p_i, P, V, R, R_guard, share, cap):
    """Pairs and closest points of a group as one agent-sorted pair list.

    Args:
        n_, j_: Candidate pairs (Q,): local agent (sorted) and object (< M).
        dist: Their centre distances (Q,), or empty (no sensing test).
        n_s: Local agent of each closest point (S,), sorted.
        rel: Agent centre to closest point (S, d), in [m].
        kappa_s: Curvature term of each closest point (S,), ``>= 0``, [1/m].
        p_i: Agents' centres (k, d), in [m].
        P, V, R, R_guard, share, cap: The objects' arrays (M, d), (M, d), (M,)
            (see :func:`~mjcbf.qp.pair_kernel.group_rows`).

    Returns:
        ``(n, j, kappa, dist, P, V, R, R_guard, share, cap)`` with Q + S
        pairs (``kappa`` -1 for the objects' pairs; ``dist`` 0 for closest
        points, which the cut-off already limited to the sensing radius) and
        M + S objects (closest point ``s`` is object ``M + s``).
    """
    Q, S = n_.shape[0], n_s.shape[0]
    M, dim = P.shape
    have_dist = dist.shape[0] == Q and Q > 0
    n = np.empty(Q + S, dtype=np.int64)
    j = np.empty(Q + S, dtype=np.int64)
    kappa = np.empty(Q + S)
    d_out = np.empty(Q + S if have_dist else 0)
    t = a = b = 0
    while a < Q or b < S:
        if b == S or (a < Q and n_[a] <= n_s[b]):
            n[t], j[t], kappa[t] = n_[a], j_[a], -1.0
            if have_dist:
                d_out[t] = dist[a]
            a += 1
        else:
            n[t], j[t], kappa[t] = n_s[b], M + b, kappa_s[b]
            if have_dist:
                d_out[t] = 0.0
            b += 1
        t += 1
    P2 = np.empty((M + S, dim))
    V2 = np.zeros((M + S, dim))
    P2[:M] = P
    V2[:M] = V
    for s in range(S):
        for e in range(dim):
            P2[M + s, e] = p_i[n_s[s], e] + rel[s, e]
    R2 = np.zeros(M + S)
    Rg2 = np.zeros(M + S)
    share2 = np.ones(M + S)
    cap2 = np.full(M + S, math.inf)
    R2[:M] = R
    Rg2[:M] = R_guard
    share2[:M] = share
    cap2[:M] = cap
    return n, j, kappa, d_out, P2, V2, R2, Rg2, share2, cap2


def warm_up() -> None:
    """Compile (or load from numba's cache) :func:`merge` for the plane and space."""
    one_i, one = np.zeros(1, dtype=np.int64), np.ones(1)
    for dim in (2, 3):
        X = np.zeros((1, dim))
        merge(one_i, one_i, one, one_i, X, one, X, X, X, one, one, one, one)
