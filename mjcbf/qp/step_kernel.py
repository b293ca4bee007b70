"""One vehicle group's CBF-VO step in one compiled call (numba).

The controller's unfused path calls each compiled piece from Python, with
numpy glue between them: candidate pairs (:mod:`mjcbf.qp.candidates`), the
closest points of boxes and capsules (:func:`mjcbf.shapes.closest.closest_points`,
unless pins need them first), :func:`mjcbf.qp.pair_kernel.group_rows`,
the speed rows' :func:`mjcbf.qp.rows.polygon_keep` and compaction, the
``u_ref`` checks (:func:`mjcbf.qp.rows.violated`), the slack-eliminated
shortcut (:func:`mjcbf.qp.shortcuts.soft_minimiser_2d`), the exact solver
(:func:`mjcbf.qp.exact.solve_batch`) and the hard-row audit
(:func:`mjcbf.qp.rows.violators`). :func:`group_step` chains the very same
compiled functions inside one ``numba.njit`` call, so every floating-point
operation is the one the unfused path does, in the same order; only the
Python and dispatch overhead between them is gone (at N = 12 it was most of
the controller time). What does not change between steps while the vehicle
returns the same arrays (the speed rows' largest value on the input polygon
of the double integrator) is computed once, by :func:`polygon_consts`, and
the results are returned as few arrays (:mod:`mjcbf.qp.packed`): boxing a returned
array costs ~0.35 us.

:func:`group_step` is inlined (``inline="always"``) into the one compiled
kernel of the controller's fused and whole steps,
:func:`mjcbf.controllers.cbfvo.kernel.step`, and is not compiled on its own:
numba compiles a kernel with every kernel it calls linked in and optimised
again, so a separately compiled group step was optimised twice in a cold
compile (once alone, once inside the whole step). Calls of ``group_step``
with 30 or more arguments are not inlinable (Python passes them as
``*args``): the per-agent and per-object arguments come as two tuples.

Scope: two inputs (``nu = 2``) in the plane, soft VO rows (not hVO).
"""

from __future__ import annotations


import numba
import numpy as np

from ..shapes.closest import closest_points
from . import jitcache
from .candidates import DENSE, EDGES, EVERY, candidate_pairs
from .exact import solve_batch
from .pair_kernel import group_rows
from .packed import pack, problems
from .rows import _compact, _per_agent, keep_rows, offsets, polygon_best, violated, violators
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


@numba.njit(cache=True, inline="always")
def group_step(rows, idx, pair_mode, radius, src, dst, static_mode, n_s, rel_s, kappa_s,
               distmax, obstacles, P_all, V_all, p, v, U_ref, h_spd_all, pin, consts, tail):
    """Rows, shortcuts, exact solves and audit of one group's step.

    Args:
        rows: The controlled agents' rows in the group's arrays (k,).
        idx: Their scene indices (k,).
        pair_mode, radius, src, dst: Candidate pairs (:func:`candidate_pairs`;
            ``radius`` in [m], ``src``, ``dst`` the k-d tree's pairs or empty).
        static_mode: Closest points of boxes and capsules, merged as objects
            (:func:`mjcbf.qp.static_kernel.merge`): 0 none (no such obstacle);
            1 given as ``n_s, rel_s, kappa_s`` (S,), (S, 2) [m], (S,) [1/m]
            (:meth:`mjcbf.controllers.cbfvo.static.StaticRows.closest`); 2
            found here, as that method finds them, from the agents' cut-off
            ``distmax`` (k,) [m] and ``obstacles`` (the agents' radii (k,)
            [m], then :func:`mjcbf.shapes.closest.pack`'s five arrays).
        P_all, V_all: Every object's position [m] and velocity [m/s] (M, 2).
        p, v: The whole group's points: (k_all, 2) [m], [m/s].
        U_ref: Reference inputs of the controlled agents (k, 2).
        h_spd_all: The whole group's speed-row offsets (k_all, r2) [m/s].
        pin: Per object (M,) or empty, as
            :func:`mjcbf.qp.pair_kernel.group_rows` takes it.
        consts: ``(a, B, verts_all, have_verts, G_in_all, h_in_all,
            G_spd_all, cached, best_spd, uniform)``
            (:meth:`mjcbf.controllers.cbfvo.fused.Args.consts`).
        tail: ``(R, R_guard, share, use_guard, cap, u_max, alpha_c,
            alpha_vo, horizon, sensing, k_vo, k_u, use_brake, with_guard,
            use_vo, sampled, stopping, vo_all, exact_on, dt, tol)``
            (:attr:`mjcbf.controllers.cbfvo.fused.Plan.tail`).

    The tuples' fields:
        a, B: The whole group's point dynamics: (k_all, 2) [m/s^2] and
            (k_all, 2, 2).
        R, R_guard, share, use_guard, cap: Per object (M,), as
            :func:`mjcbf.qp.pair_kernel.group_rows` takes them.
        verts_all: Input polygon vertices (k_all, nv, 2) (if ``have_verts``,
            else (k_all, 0, 2)).
        G_in_all, h_in_all, G_spd_all: The group's input-set rows (k_all, r1,
            2), (k_all, r1) and speed-row normals (k_all, r2, 2)
            (:meth:`Vehicle.input_rows`).
        cached, best_spd, uniform: With ``cached``, the speed rows' largest
            value on the controlled agents' polygons (:func:`polygon_best`,
            (k, r2)) and whether all polygons are one, from an earlier step
            with the same (unchanging) normals and vertices; else computed
            here.
        u_max, alpha_c, alpha_vo, horizon, sensing, k_vo, k_u: Per controlled
            agent (k,).
        use_brake, with_guard, use_vo, sampled, stopping, vo_all: Which rows
            (:func:`~mjcbf.qp.pair_kernel.group_rows`).
        exact_on: Run the exact solver on the agents no shortcut answers.
        dt: Control period [s]. tol: Row tolerance (``ROW_TOL``).

    Returns:
        ``(U, fb, ib, closed_form, exact_solves, violations, hmin, pairs,
        queries, Qc, Qv, Qs, Qi)``: the inputs so far (k, 2); two
        packed arrays (:func:`mjcbf.qp.packed.unpack`) of the smallest
        ``h_c`` per agent (k,), the answers
        (k,) as :class:`mjcbf.controllers.cbfvo.step.GroupStep`'s (-1:
        PIQP's), the exact solver's status (k,) (1: certified infeasible, for
        the fallback; -1 not run) and the hard, VO (soft) and kept speed rows
        with their owners (the hard rows' shares and objects, the VO rows'
        weights);
        agents answered by a shortcut; certified exact answers (optimal or
        infeasible); agents whose inputs violate a hard row (-1 if some agent
        is left to Python: audit after it); the group's smallest ``h_c``; the
        number of candidate pairs (closest points not included); the
        closest-point queries past the bounding-disc test; the numbers of
        hard, VO, speed and input-set rows. The PIQP problems of the agents
        left to PIQP (:func:`mjcbf.qp.packed.problems`) come last in ``fb``
        and ``ib`` (:func:`~mjcbf.qp.packed.problems_of`).
    """
    a, B, verts_all, have_verts, G_in_all, h_in_all, G_spd_all, cached, best_spd, uniform \
        = consts
    R, R_guard, share, use_guard, cap, u_max, alpha_c, alpha_vo, horizon, sensing, k_vo, k_u, \
        use_brake, with_guard, use_vo, sampled, stopping, vo_all, exact_on, dt, tol = tail
    k = rows.shape[0]
    # Every agent controlled: rows is 0..k-1, and these are only read.
    full = k == p.shape[0]
    p_i = p if full else _take2(p, rows)
    n_, j_, dist = candidate_pairs(pair_mode, idx, P_all, p_i, radius, src, dst)
    v_i = v if full else _take2(v, rows)
    a_i = a if full else _take2(a, rows)
    B_i = B if full else _take3(B, rows)
    verts = verts_all if full else _take3(verts_all, rows)
    G_spd = G_spd_all if full else _take3(G_spd_all, rows)
    if not cached:
        uniform, best_spd = polygon_consts(verts, have_verts, G_spd)
    kappa = np.empty(0)
    n_pairs = n_.shape[0]     # (the controller counts candidate pairs, not closest points)
    P_o, V_o, R_o, Rg_o, share_o, cap_o = P_all, V_all, R, R_guard, share, cap
    queries = 0
    if static_mode == 2:
        r_s, kind, centre, rot, ext, bound = obstacles
        n_q, _, rel_q, _, kappa_q, queries = closest_points(p_i, r_s, distmax, kind, centre,
                                                            rot, ext, bound)
        n_s, rel_s, kappa_s = n_q.copy(), rel_q.copy(), kappa_q.copy()
    if static_mode > 0:
        n_, j_, kappa, dist, P_o, V_o, R_o, Rg_o, share_o, cap_o = merge(
            n_, j_, dist, n_s, rel_s, kappa_s, p_i, P_all, V_all, R, R_guard, share, cap)
    hmin, Gc, bc, nc, sc, Gv, bv, nv, wv, bad, soft_bad, hmin_a, jc = group_rows(
        n_, j_, kappa, idx, P_o, V_o, p_i, v_i, a_i, B_i, U_ref, R_o, Rg_o, share_o,
        use_guard, u_max, alpha_c, alpha_vo, horizon, sensing, k_vo, dist, verts, uniform,
        use_brake, with_guard, use_vo, dt, tol, sampled, cap_o, vo_all, stopping, pin)
    # Speed rows that some vertex can violate (rows.polygon_keep); every input-set row.
    h_spd = h_spd_all if full else _take2(h_spd_all, rows)
    if have_verts:
        keep = keep_rows(best_spd, h_spd, tol)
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
        viols = violators(nc, Gc, bc, U, k, tol, np.zeros(0, dtype=np.bool_))
    qb, qi = problems(U_ref, k_u, answer, status, left, Gv, bv, wv, nv, Gc, bc, nc, Gs, hs,
                      off_s, Gi, hi, off_i)
    # (The PIQP problems last in the packed arrays: two fewer arrays to box.)
    fb, ib = pack((hmin_a, Gc.ravel(), bc, sc, Gv.ravel(), bv, wv, Gs.ravel(), hs,
                   Gi.ravel(), hi, qb), (answer, status, nc, nv, ns, ni, jc, qi))
    return (U, fb, ib, closed, n_exact, viols, hmin, n_pairs, queries, bc.shape[0],
            bv.shape[0], hs.shape[0], hi.shape[0])


@numba.njit(cache=True)
def polygon_consts(verts, have_verts, G_spd):
    """Whether every agent has the first one's input polygon (vertices (k,
    nv, 2)), and the speed rows' (normals (k, r2, 2)) largest value on it,
    :func:`mjcbf.qp.rows.polygon_best` (k, r2): what :func:`group_step` takes
    as ``uniform``, ``best_spd``."""
    k = verts.shape[0]
    uniform = have_verts
    if have_verts and k != 1:
        for n in range(1, k):
            for t in range(verts.shape[1]):
                for c in range(verts.shape[2]):
                    if not verts[n, t, c] == verts[0, t, c]:
                        uniform = False
    return uniform, polygon_best(G_spd, verts)


_DEPENDS = ("candidates", "exact", "packed", "pair_kernel", "pair_terms", "problem", "rows",
            "shortcuts", "static_kernel", "step_kernel", "../shapes/closest")
"""Modules whose kernels :func:`group_step` compiles in (with theirs), relative
to this package."""


jitcache.refresh("step_kernel", (group_step, polygon_consts), _DEPENDS, __file__)


def example_args():
    """Three small argument tuples of :func:`group_step` (candidate pairs
    every / dense / edges, closest points none / given / found), with the
    argument types the controller passes (every array C-contiguous and
    writable, float64 or int64): for the warm-up of the kernel that inlines
    it (:func:`mjcbf.controllers.cbfvo.kernel.warm_up`)."""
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
    obstacles = (k2.copy(), np.ones(1, dtype=i), np.ones((1, 2)), np.eye(2)[None].copy(),
                 np.ones((1, 2)), np.ones(1))
    uniform, best = polygon_consts(verts, True, G)
    out = []
    for mode, exact_on, static in ((EVERY, True, 0), (DENSE, False, 1), (EDGES, True, 2)):
        consts = (np.zeros((2, 2)), B, verts, True, verts.copy(), h.copy(), G, static == 1,
                  best, uniform)
        tail = (k3, k3.copy(), k3 * 2.0, np.ones(3, dtype=np.bool_), k3.copy(), k2, k2 * 10.0,
                k2.copy(), k2 * np.inf, k2 * np.inf, k2.copy(), k2.copy(), True, False, True,
                True, False, False, exact_on, 0.05, 1e-6)
        out.append((rows, rows.copy(), mode, 5.0, n_, j_, static, S, np.ones((1, 2)),
                    np.ones(1), k2.copy(), obstacles, P, V, P[:2].copy(), V[:2].copy(),
                    np.array([[1.0, 0.0], [-1.0, 0.0]]), h.copy(), np.zeros(0), consts, tail))
    return out
