"""One vehicle group's CBF-VO step in one compiled call (numba).

The controller's unfused path calls each compiled piece from Python, with
numpy glue between them: candidate pairs, :func:`mjcbf.qp.pair_kernel.group_rows`,
the speed rows' :func:`mjcbf.qp.rows.polygon_keep` and compaction, the
``u_ref`` checks (:func:`mjcbf.qp.rows.violated`), the slack-eliminated
shortcut (:func:`mjcbf.qp.shortcuts.soft_minimiser_2d`), the exact solver
(:func:`mjcbf.qp.exact.solve_batch`) and the hard-row audit
(:func:`mjcbf.qp.rows.violation`). :func:`group_step` chains the very same
compiled functions inside one ``numba.njit`` call, so every floating-point
operation is the one the unfused path does, in the same order; only the
Python and dispatch overhead between them is gone (at N = 12 it was most of
the controller time).

Scope: two inputs (``nu = 2``) in the plane, soft VO rows (not hVO).
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numba
import numpy as np

from .exact import solve_batch
from .pair_kernel import group_rows
from .rows import _compact, polygon_keep, violated, violation
from .shortcuts import soft_minimiser_2d
from .static_kernel import merge

_MAX_ITER = 4
"""Active-set iterations of the slack-eliminated minimiser (as the controller's)."""


@numba.njit(cache=True)
def _take2(x, rows):
    """``x[rows]`` (C-contiguous copy) of a 2-D array."""
    out = np.empty((rows.shape[0], x.shape[1]))
    for n in range(rows.shape[0]):
        for c in range(x.shape[1]):
            out[n, c] = x[rows[n], c]
    return out


@numba.njit(cache=True)
def _take3(x, rows):
    """``x[rows]`` (C-contiguous copy) of a 3-D array."""
    out = np.empty((rows.shape[0], x.shape[1], x.shape[2]))
    for n in range(rows.shape[0]):
        for t in range(x.shape[1]):
            for c in range(x.shape[2]):
                out[n, t, c] = x[rows[n], t, c]
    return out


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
    distance ``<= radius``; ``EDGES`` those of the k-d tree's ordered object
    pairs ``(src, dst)`` (E,) that start at an agent of ``idx`` and are
    within ``radius``. Distances are ``sqrt(dx*dx + dy*dy)`` of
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


@numba.njit(cache=True)
def offsets(owner, k):
    """Row offsets (k + 1,) of an owner-sorted block (``np.searchsorted(owner,
    np.arange(k + 1))``)."""
    off = np.empty(k + 1, dtype=np.int64)
    t = 0
    Q = owner.shape[0]
    for n in range(k + 1):
        while t < Q and owner[t] < n:
            t += 1
        off[n] = t
    return off


@numba.njit(cache=True)
def _per_agent(G, h):
    """Per-agent rows (k, r, nu), (k, r) as a block ``(G (k r, nu), h, owner,
    offsets)`` (all rows kept)."""
    k, r, nu = G.shape
    owner = np.empty(k * r, dtype=np.int64)
    off = np.empty(k + 1, dtype=np.int64)
    for n in range(k):
        off[n] = n * r
        for t in range(r):
            owner[n * r + t] = n
    off[k] = k * r
    return G.reshape(k * r, nu), h.reshape(k * r), owner, off


@numba.njit(cache=True)
def group_step(rows, idx, pair_mode, radius, src, dst, have_static, n_s, rel_s, kappa_s,
               P_all, V_all, p, v, a, B, U_ref, verts_all,
               have_verts, G_in_all, h_in_all, G_spd_all, h_spd_all, R, R_guard, share,
               use_guard, cap, pin, u_max, alpha_c, alpha_vo, horizon, sensing, k_vo, k_u,
               use_brake, with_guard, use_vo, sampled, stopping, vo_all, exact_on, dt, tol):
    """Rows, shortcuts, exact solves and audit of one group's step.

    Args:
        rows: The controlled agents' rows in the group's arrays (k,).
        idx: Their scene indices (k,).
        pair_mode, radius, src, dst: Candidate pairs (:func:`candidate_pairs`;
            ``radius`` in [m], ``src``, ``dst`` the k-d tree's pairs or empty).
        have_static, n_s, rel_s, kappa_s: The scene has boxes or capsules;
            then the closest points of the agents' nearby ones (S,), (S, 2)
            [m], (S,) [1/m] (:meth:`mjcbf.controllers.cbfvo.static.StaticRows.closest`),
            merged as objects (:func:`mjcbf.qp.static_kernel.merge`).
        P_all, V_all: Every object's position [m] and velocity [m/s] (M, 2).
        p, v, a, B: The whole group's point dynamics: (k_all, 2) [m], [m/s],
            [m/s^2] and (k_all, 2, 2).
        U_ref: Reference inputs of the controlled agents (k, 2).
        verts_all: Input polygon vertices (k_all, nv, 2) (if ``have_verts``).
        G_in_all, h_in_all, G_spd_all, h_spd_all: The group's input-set and
            speed rows (k_all, r, 2), (k_all, r) (:meth:`Vehicle.input_rows`).
        R, R_guard, share, use_guard, cap, pin: Per object (M,) (pin: or
            empty), as :func:`mjcbf.qp.pair_kernel.group_rows` takes them.
        u_max, alpha_c, alpha_vo, horizon, sensing, k_vo, k_u: Per controlled
            agent (k,).
        use_brake, with_guard, use_vo, sampled, stopping, vo_all: Which rows
            (:func:`~mjcbf.qp.pair_kernel.group_rows`).
        exact_on: Run the exact solver on the agents no shortcut answers.
        dt: Control period [s]. tol: Row tolerance (``ROW_TOL``).

    Returns:
        ``(U (k, 2), answer (k,), status (k,), closed_form, exact_solves,
        violations, hmin, hmin_a (k,), pairs, Gc, bc, nc, sc, Gv, bv, nv, wv,
        Gs, hs, ns, Gi, hi, ni, jc)``: inputs so far; answers as
        :class:`mjcbf.controllers.cbfvo.step.GroupStep` (-1: PIQP's); the
        exact solver's status (1: certified infeasible, for the fallback;
        -1 not run); agents answered by a shortcut; certified exact answers
        (optimal or infeasible); agents whose inputs violate a hard row (-1
        if some agent is left to Python: audit after it); the smallest
        ``h_c`` (group, per agent); the number of candidate pairs (closest
        points not included); the hard, VO (soft), kept speed and input-set
        rows with their owners (and the hard rows' shares ``sc`` and objects
        ``jc``, the VO rows' weights ``wv``).
    """
    k = rows.shape[0]
    # Every agent controlled: rows is 0..k-1, and these are only read.
    full = k == p.shape[0]
    p_i = p if full else _take2(p, rows)
    n_, j_, dist = candidate_pairs(pair_mode, idx, P_all, p_i, radius, src, dst)
    v_i = v if full else _take2(v, rows)
    a_i = a if full else _take2(a, rows)
    B_i = B if full else _take3(B, rows)
    verts = verts_all if full else _take3(verts_all, rows)
    uniform = have_verts
    if have_verts and k != 1:
        for n in range(1, k):
            for t in range(verts.shape[1]):
                for c in range(verts.shape[2]):
                    if not verts[n, t, c] == verts[0, t, c]:
                        uniform = False
    kappa = np.empty(0)
    n_pairs = n_.shape[0]     # (the controller counts candidate pairs, not closest points)
    P_o, V_o, R_o, Rg_o, share_o, cap_o = P_all, V_all, R, R_guard, share, cap
    if have_static:
        n_, j_, kappa, dist, P_o, V_o, R_o, Rg_o, share_o, cap_o = merge(
            n_, j_, dist, n_s, rel_s, kappa_s, p_i, P_all, V_all, R, R_guard, share, cap)
    hmin, Gc, bc, nc, sc, Gv, bv, nv, wv, bad, soft_bad, hmin_a, jc = group_rows(
        n_, j_, kappa, idx, P_o, V_o, p_i, v_i, a_i, B_i, U_ref, R_o, Rg_o, share_o,
        use_guard, u_max, alpha_c, alpha_vo, horizon, sensing, k_vo, dist, verts, uniform,
        use_brake, with_guard, use_vo, dt, tol, sampled, cap_o, vo_all, stopping, pin)
    # Speed rows that some vertex can violate; every input-set row.
    G_spd = G_spd_all if full else _take3(G_spd_all, rows)
    h_spd = h_spd_all if full else _take2(h_spd_all, rows)
    if have_verts:
        keep = polygon_keep(G_spd, h_spd, verts, tol)
    else:
        keep = np.ones(h_spd.shape, dtype=np.bool_)
    Gs, hs, ns, off_s = _compact(G_spd, h_spd, keep)
    Gi, hi, ni, off_i = _per_agent(_take3(G_in_all, rows), _take2(h_in_all, rows))
    # -- the exact shortcuts (controller._shortcuts) -------------------------------
    bad = bad | violated(ns, Gs, hs, U_ref, k) | violated(ni, Gi, hi, U_ref, k)
    U = U_ref.copy()
    answer = np.zeros(k, dtype=np.int64)
    try_soft = soft_bad & ~bad
    bad = bad | soft_bad
    if try_soft.any():
        U_s, ok = soft_minimiser_2d(U_ref, k_u, Gv, bv, wv, nv, _MAX_ITER)
        ok &= try_soft & ~violated(ni, Gi, hi, U_s, k)
        ok &= ~violated(ns, Gs, hs, U_s, k)
        ok &= ~violated(nc, Gc, bc, U_s, k)
        for n in range(k):
            if ok[n]:
                U[n, 0] = U_s[n, 0]
                U[n, 1] = U_s[n, 1]
                answer[n] = 1
        bad &= ~ok
    closed = 0
    left = 0
    for n in range(k):
        if bad[n]:
            answer[n] = -1
            left += 1
        else:
            closed += 1
    # -- the exact solver (controller._exact) ----------------------------------------
    status = np.full(k, -1, dtype=np.int64)
    n_exact = 0
    if exact_on and left > 0:
        todo = answer < 0
        status, U_e, _, _ = solve_batch(
            U_ref, k_u, (Gv,), (bv,), (wv,), (offsets(nv, k),), (Gc, Gs, Gi), (bc, hs, hi),
            (offsets(nc, k), off_s, off_i), todo)
        left = 0
        for n in range(k):
            if not todo[n]:
                continue
            if status[n] == 0:
                U[n, 0] = U_e[n, 0]
                U[n, 1] = U_e[n, 1]
                answer[n] = 5
                n_exact += 1
            else:
                left += 1
                if status[n] == 1:
                    n_exact += 1
    # -- hard-row audit of the applied inputs (when nothing is left to Python) ------
    viols = -1
    if left == 0:
        viol, hmax = violation(nc, Gc, bc, U, k)
        viols = 0
        for n in range(k):
            if viol[n] > tol * (1.0 + hmax[n]):
                viols += 1
    return (U, answer, status, closed, n_exact, viols, hmin, hmin_a, n_pairs, Gc, bc, nc,
            sc, Gv, bv, nv, wv, Gs, hs, ns, Gi, hi, ni, jc)


_DEPENDS = ("exact", "pair_kernel", "rows", "shortcuts", "static_kernel", "step_kernel")
"""Modules whose kernels :func:`group_step` compiles in (with theirs)."""


def _refresh_cache() -> None:
    """Drop :func:`group_step`'s numba cache when a module it compiles in has
    changed: numba keys a cached function on its own file only, so an edit of
    e.g. ``pair_kernel.py`` would otherwise leave the fused step running the
    old rows. The stamp (a hash of those sources) is kept beside the cache."""
    cache = getattr(group_step, "_cache", None)
    where = getattr(cache, "cache_path", None)
    if where is None:
        return
    here = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for name in _DEPENDS:
        h.update((here / f"{name}.py").read_bytes())
    stamp, path = h.hexdigest(), Path(where) / "step_kernel.depends"
    try:
        if path.read_text() == stamp:
            return
    except OSError:
        pass
    cache.flush()
    try:
        path.write_text(stamp)
    except OSError:
        pass


_refresh_cache()


def warm_up() -> None:
    """Compile (or load from numba's cache) :func:`group_step` with the
    argument types the controller passes (every array C-contiguous and
    writable, float64 or int64)."""
    f, i = np.float64, np.int64
    rows = np.arange(2, dtype=i)
    P = np.array([[0.0, 0.0], [3.0, 0.0], [6.0, 0.0]])
    V = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 0.0]])
    k3 = np.ones(3, dtype=f)
    k2 = np.ones(2, dtype=f)
    B = np.ascontiguousarray(np.broadcast_to(np.eye(2), (2, 2, 2)))
    verts = np.ascontiguousarray(np.broadcast_to(
        np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]), (2, 4, 2)))
    G = verts * 0.5
    h = np.ones((2, 4))
    n_ = np.array([0, 0, 1, 1], dtype=i)
    j_ = np.array([1, 2, 0, 2], dtype=i)
    S = np.zeros(1, dtype=i)
    for mode, exact_on, static in ((EVERY, True, False), (DENSE, False, True),
                                   (EDGES, True, True)):
        group_step(rows, rows.copy(), mode, 5.0, n_, j_, static, S, np.ones((1, 2)),
                   np.ones(1), P, V, P[:2].copy(),
                   V[:2].copy(), np.zeros((2, 2)), B, np.array([[1.0, 0.0], [-1.0, 0.0]]),
                   verts, True, verts.copy(), h.copy(), G, h.copy(), k3, k3.copy(), k3 * 2.0,
                   np.ones(3, dtype=np.bool_), k3.copy(), np.zeros(0), k2, k2 * 10.0, k2.copy(),
                   k2 * np.inf, k2 * np.inf, k2.copy(), k2.copy(), True, False, True, True,
                   False, False, exact_on, 0.05, 1e-6)
