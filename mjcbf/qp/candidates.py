"""Candidate pairs of a vehicle group's step (numba), as
:meth:`mjcbf.controllers.cbfvo.neighbours.Neighbours.pairs` gives them:
every pair, a dense distance matrix, or the cell grid's pairs filtered and
sorted. :func:`mjcbf.qp.step_kernel.group_step` calls :func:`candidate_pairs`.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def all_pairs(idx, M):
    """Every pair ``(n, j)`` (local agent, object), ``j != idx[n]``, sorted by
    ``n`` then ``j`` (as ``np.nonzero`` of the all-true (k, M) mask without
    the agents themselves)."""
    k = idx.shape[0]
    Q = 0
    for n in range(k):
        Q += M - (1 if 0 <= idx[n] < M else 0)
    n_ = np.empty(Q, dtype=np.int64)
    j_ = np.empty(Q, dtype=np.int64)
    q = 0
    for n in range(k):
        for j in range(M):
            if j != idx[n]:
                n_[q] = n
                j_[q] = j
                q += 1
    return n_, j_


EVERY, DENSE, EDGES = 0, 1, 2
"""Pair modes of :func:`candidate_pairs`."""


@numba.njit(cache=True)
def candidate_pairs(mode, idx, P_all, p_i, radius, src, dst):
    """Candidate pairs ``(n, j, dist)`` (Q,) sorted by ``n`` then ``j``, as
    :meth:`mjcbf.controllers.cbfvo.neighbours.Neighbours.pairs` gives them:
    ``EVERY`` every pair (``dist`` empty); ``DENSE`` every pair with centre
    distance ``<= radius``; ``EDGES`` those of the ordered object pairs
    ``(src, dst)`` (E,) (the cell grid's or the k-d tree's) that start at an
    agent of ``idx`` and are within ``radius``. Distances are ``sqrt(dx*dx + dy*dy)`` of
    ``P_all[j] - p_i[n]`` (what numpy's ``einsum`` gives for two terms)."""
    k = idx.shape[0]
    M = P_all.shape[0]
    if mode == EVERY:
        n_, j_ = all_pairs(idx, M)
        return n_, j_, np.empty(0)
    if mode == DENSE:
        cap = k * M
        n_ = np.empty(cap, dtype=np.int64)
        j_ = np.empty(cap, dtype=np.int64)
        dist = np.empty(cap)
        q = 0
        for n in range(k):
            for j in range(M):
                dx = P_all[j, 0] - p_i[n, 0]
                dy = P_all[j, 1] - p_i[n, 1]
                d = math.sqrt(dx * dx + dy * dy)
                if d <= radius and j != idx[n]:
                    n_[q] = n
                    j_[q] = j
                    dist[q] = d
                    q += 1
        return n_[:q].copy(), j_[:q].copy(), dist[:q].copy()
    local = np.full(M, -1, dtype=np.int64)
    for n in range(k):
        local[idx[n]] = n
    E = src.shape[0]
    owner = np.empty(E, dtype=np.int64)
    de = np.empty(E)
    start = np.zeros(k + 1, dtype=np.int64)
    for e in range(E):
        n = local[src[e]]
        owner[e] = -1
        if n < 0:
            continue
        j = dst[e]
        dx = P_all[j, 0] - p_i[n, 0]
        dy = P_all[j, 1] - p_i[n, 1]
        d = math.sqrt(dx * dx + dy * dy)
        if d <= radius:
            owner[e] = n
            de[e] = d
            start[n + 1] += 1
    for n in range(k):
        start[n + 1] += start[n]
    Q = start[k]
    n_ = np.empty(Q, dtype=np.int64)
    j_ = np.empty(Q, dtype=np.int64)
    dist = np.empty(Q)
    pos = start[:k].copy()
    for e in range(E):
        n = owner[e]
        if n >= 0:
            q = pos[n]
            n_[q] = n
            j_[q] = dst[e]
            dist[q] = de[e]
            pos[n] = q + 1
    # Each agent's pairs by object (distinct: an insertion sort is exact).
    for n in range(k):
        for q in range(start[n] + 1, start[n + 1]):
            jq = j_[q]
            dq = dist[q]
            t = q - 1
            while t >= start[n] and j_[t] > jq:
                j_[t + 1] = j_[t]
                dist[t + 1] = dist[t]
                t -= 1
            j_[t + 1] = jq
            dist[t + 1] = dq
    return n_, j_, dist
