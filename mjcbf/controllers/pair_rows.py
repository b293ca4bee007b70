"""All barrier rows of one vehicle group in one compiled pass (numba).

:mod:`mjcbf.barriers` is the specification: each barrier and its row as a
pure, vectorised numpy function, tested against finite differences. This
module evaluates the same expressions, in the same floating-point order, for
every candidate pair of a step inside one ``numba.njit`` loop. At N = 12 the
numpy version made about 150 small array calls per step, whose fixed cost
(~3 us each) was most of the controller time; fused, the rows of a step take
a few microseconds. ``tests/test_pair_rows.py`` checks the kernel against the
composition of the :mod:`mjcbf.barriers` functions, and the controller's
inputs against the previous numpy implementation on identical states
(``scripts/replay_check.py``).

Per candidate pair ``q`` (agent ``i = idx[n_q]``, object ``j_q``), with
``p = p_j - p_i``, ``v = v_j - v_i``, ``r = R_j + R_i``:

* braking CBF row (:func:`mjcbf.barriers.h_brake`, :func:`~mjcbf.barriers.cbf_row`
  with ``alpha_c``), kept while approaching and where it can bind on the
  input polygon;
* discrete-time guard row (``CbfVoController`` doc), kept where it can bind;
* VO row (:func:`~mjcbf.barriers.time_to_collision` with ``t_overlap = 0``,
  :func:`~mjcbf.barriers.h_vo`, ``cbf_row`` with ``alpha_vo``), kept where a
  collision is predicted within the horizon and the sensing radius and where
  it can bind.

Hard rows come out grouped by agent: that agent's braking rows in pair order,
then its guard rows in pair order (the order the QP sees them).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..qp import _problem_arrays

_EPS = 1e-12  # = mjcbf.barriers._EPS


@numba.njit(cache=True, inline="always")
def _dot(G, q, V, v, nu):
    s = 0.0
    for c in range(nu):
        s += G[q, c] * V[v, c]
    return s


@numba.njit(cache=True)
def _support(G, q, verts, m, nu):
    """``max_v G_q . verts[m, v]``."""
    best = -math.inf
    for v in range(verts.shape[1]):
        s = 0.0
        for c in range(nu):
            s += G[q, c] * verts[m, v, c]
        if s > best:
            best = s
    return best


@numba.njit(cache=True)
def group_rows(n_, j_, idx, P_all, V_all, p_i, v_i, a, B, U_ref, R, R_guard, share,
               use_guard, u_max, alpha_c, alpha_vo, horizon, sensing, k_vo, dist, verts,
               uniform, use_brake, with_guard, use_vo, dt, tol):
    """Rows of every candidate pair of a group.

    Args:
        n_, j_: Pairs (Q,): local agent (sorted) and object index.
        idx: Global index of each local agent (k,).
        P_all, V_all: Object positions and velocities (M, 2), [m], [m/s].
        p_i, v_i, a: Agents' reference point, velocity, drift (k, 2).
        B: Input maps (k, 2, nu). U_ref: Reference inputs (k, nu).
        R, R_guard, share: Per object (M,): inflated radius [m], guard radius
            [m], guard share ``c`` (2 controlled, 1 otherwise).
        use_guard: Per object (M,): the agent's ``discrete_guard``.
        u_max, alpha_c, alpha_vo, horizon, sensing, k_vo: Per local agent (k,).
        dist: Centre distance per pair (Q,), or empty (no sensing test).
        verts: Input polygon vertices (k, nv, nu), or (k, 0, nu) (no
            support test). uniform: every agent has ``verts[0]``.
        use_brake, with_guard, use_vo: Which rows to build.
        dt: Control period [s]. tol: Support tolerance of the "can bind" test.

    Returns:
        ``(hmin, Gc, bc, nc, Gv, bv, nv, wv, bad, soft_bad)``: the smallest
        ``h_c`` over all pairs; hard rows (Qc, nu), (Qc,), owners (Qc,); VO
        rows (Qv, nu), (Qv,), owners, slack weights ``k_vo / T_col``; agents
        whose ``u_ref`` violates a hard row / a VO row (k,).
    """
    Q = n_.shape[0]
    k = idx.shape[0]
    nu = U_ref.shape[1]
    have_verts = verts.shape[1] > 0
    have_dist = dist.shape[0] == Q and Q > 0
    # Per pair: braking row (kept?), guard row (kept?).
    Gb = np.empty((Q, nu))
    bb = np.empty(Q)
    keep_b = np.zeros(Q, dtype=np.bool_)
    Gg = np.empty((Q, nu))
    bg = np.empty(Q)
    keep_g = np.zeros(Q, dtype=np.bool_)
    Gv = np.empty((Q, nu))
    bv = np.empty(Q)
    nv = np.empty(Q, dtype=np.int64)
    wv = np.empty(Q)
    bad = np.zeros(k, dtype=np.bool_)
    soft_bad = np.zeros(k, dtype=np.bool_)
    hmin = math.inf
    qv = 0
    for q in range(Q):
        n = n_[q]
        j = j_[q]
        i = idx[n]
        m = 0 if uniform else n
        p0 = P_all[j, 0] - p_i[n, 0]
        p1 = P_all[j, 1] - p_i[n, 1]
        w0 = V_all[j, 0] - v_i[n, 0]
        w1 = V_all[j, 1] - v_i[n, 1]
        r = R[j] + R[i]
        pp = p0 * p0 + p1 * p1
        pw = p0 * w0 + p1 * w1
        ww = w0 * w0 + w1 * w1
        # -- braking CBF (barriers.h_brake, disc kappa = 1/|p|) --------------
        d = math.sqrt(pp)
        ds = max(d, _EPS)
        ph0 = p0 / ds
        ph1 = p1 / ds
        proj = w0 * ph0 + w1 * ph1
        nuv = min(proj, 0.0)
        um = u_max[n]
        h = d - r - nuv * nuv / (2.0 * um)
        if h < hmin:
            hmin = h
        if use_brake:
            kk = nuv / um
            dp0 = ph0 - kk * ((w0 - proj * ph0) / ds)
            dp1 = ph1 - kk * ((w1 - proj * ph1) / ds)
            dv0 = -kk * ph0
            dv1 = -kk * ph1
            for c in range(nu):
                Gb[q, c] = dv0 * B[n, 0, c] + dv1 * B[n, 1, c]
            bb[q] = (dp0 * w0 + dp1 * w1) - (dv0 * a[n, 0] + dv1 * a[n, 1]) + alpha_c[n] * h
            keep = proj < 0.0
            if keep and have_verts:
                keep = _support(Gb, q, verts, m, nu) > bb[q] - tol
            keep_b[q] = keep
            # -- discrete-time guard --------------------------------------------
            if with_guard and use_guard[i] and d > _EPS:
                cg = share[j] * dt * dt
                for c in range(nu):
                    Gg[q, c] = cg * (ph0 * B[n, 0, c] + ph1 * B[n, 1, c])
                bg[q] = (d + dt * (ph0 * w0 + ph1 * w1) - (R_guard[j] + R_guard[i])
                         - cg * (ph0 * a[n, 0] + ph1 * a[n, 1]))
                keep = True
                if have_verts:
                    keep = _support(Gg, q, verts, m, nu) > bg[q] - tol
                keep_g[q] = keep
        # -- velocity obstacle (barriers.time_to_collision, h_vo) ---------------
        if use_vo:
            if have_dist and not dist[q] <= sensing[n]:
                continue
            bq = 2.0 * pw
            cq = pp - r * r
            disc = bq * bq - 4.0 * ww * cq
            if cq <= 0.0 or not (ww > _EPS and disc >= 0.0 and bq < 0.0):
                continue  # overlapping (T_col = 0) or no collision predicted
            tcol = (-bq - math.sqrt(disc)) / (2.0 * ww)
            if not (tcol > 0.0 and tcol <= horizon[n]):
                continue
            s2 = pp - r * r
            speed = math.sqrt(ww)
            if not (s2 > _EPS and speed > _EPS):
                continue
            s = math.sqrt(max(s2, _EPS))
            hv = pw + speed * s
            gs = speed / s
            dp0 = w0 + gs * p0
            dp1 = w1 + gs * p1
            dv0 = p0 + s * (w0 / speed)
            dv1 = p1 + s * (w1 / speed)
            for c in range(nu):
                Gv[qv, c] = dv0 * B[n, 0, c] + dv1 * B[n, 1, c]
            bv[qv] = (dp0 * w0 + dp1 * w1) - (dv0 * a[n, 0] + dv1 * a[n, 1]) + alpha_vo[n] * hv
            if have_verts and not _support(Gv, qv, verts, m, nu) > bv[qv] - tol:
                continue  # holds on the whole input set: never gets a slack
            if _dot(Gv, qv, U_ref, n, nu) > bv[qv]:
                soft_bad[n] = True
            nv[qv] = n
            wv[qv] = k_vo[n] / tcol
            qv += 1
    # Hard rows grouped by agent: braking rows, then guard rows (pairs are
    # sorted by agent, so one sweep per agent's pair range).
    nh = 0
    for q in range(Q):
        nh += int(keep_b[q]) + int(keep_g[q])
    Gc = np.empty((nh, nu))
    bc = np.empty(nh)
    nc = np.empty(nh, dtype=np.int64)
    t = 0
    q0 = 0
    while q0 < Q:
        n = n_[q0]
        q1 = q0
        while q1 < Q and n_[q1] == n:
            q1 += 1
        for src in range(2):
            for q in range(q0, q1):
                if src == 0 and keep_b[q]:
                    for c in range(nu):
                        Gc[t, c] = Gb[q, c]
                    bc[t] = bb[q]
                elif src == 1 and keep_g[q]:
                    for c in range(nu):
                        Gc[t, c] = Gg[q, c]
                    bc[t] = bg[q]
                else:
                    continue
                nc[t] = n
                if _dot(Gc, t, U_ref, n, nu) > bc[t]:
                    bad[n] = True
                t += 1
        q0 = q1
    return hmin, Gc, bc, nc, Gv[:qv], bv[:qv], nv[:qv], wv[:qv], bad, soft_bad


@numba.njit(cache=True)
def hard_violation(nc, Gc, bc, U, k):
    """Worst violation ``max_t (G_t u - b_t)^+`` of each agent's hard rows by
    its applied input ``U`` (k, nu), and ``max_t |b_t|`` over them (k,)."""
    viol = np.zeros(k)
    hmax = np.zeros(k)
    nu = U.shape[1]
    for t in range(nc.shape[0]):
        n = nc[t]
        e = _dot(Gc, t, U, n, nu) - bc[t]
        if e > viol[n]:
            viol[n] = e
        ab = abs(bc[t])
        if ab > hmax[n]:
            hmax[n] = ab
    return viol, hmax


@numba.njit(cache=True)
def soft_minimiser_2d(U_ref, k_u, G, h, w, owner, max_iter):
    """Slack-eliminated minimiser per agent for ``nu = 2``
    (:func:`mjcbf.controllers.cbfvo._soft_minimiser`, whose docstring has the
    math): the active set of each agent is iterated from the rows ``u_ref``
    violates until consistent, at most ``max_iter`` times.

    Args:
        U_ref: (k, 2). k_u: (k,). G: VO rows (Q, 2). h, w: (Q,).
        owner: Agent of each row (Q,), sorted.

    Returns:
        ``(U, ok)``: (k, 2), and (k,) true where the active set the last
        ``U`` was computed with is consistent with its residuals (then ``U``
        is the unconstrained minimiser).
    """
    k = U_ref.shape[0]
    Q = h.shape[0]
    U = np.empty((k, 2))
    ok = np.ones(k, dtype=np.bool_)
    active = np.empty(Q, dtype=np.bool_)
    for q in range(Q):
        n = owner[q]
        active[q] = (G[q, 0] * U_ref[n, 0] + G[q, 1] * U_ref[n, 1]) - h[q] > 0.0
    q0 = 0
    for n in range(k):
        q1 = q0
        while q1 < Q and owner[q1] == n:
            q1 += 1
        for _ in range(max_iter):
            a = 0.0
            b = 0.0
            c = 0.0
            r0 = 0.0
            r1 = 0.0
            for q in range(q0, q1):
                g0 = G[q, 0]
                g1 = G[q, 1]
                wq = w[q] if active[q] else 0.0
                a += wq * (g0 * g0)
                b += wq * (g0 * g1)
                c += wq * (g1 * g1)
                r0 += wq * (h[q] * g0)
                r1 += wq * (h[q] * g1)
            a += k_u[n]
            b += 0.0
            c += k_u[n]
            r0 += k_u[n] * U_ref[n, 0]
            r1 += k_u[n] * U_ref[n, 1]
            det = a * c - b * b                 # > 0: k_u I + a PSD matrix
            u0 = (c * r0 - b * r1) / det
            u1 = (a * r1 - b * r0) / det
            U[n, 0] = u0
            U[n, 1] = u1
            consistent = True
            changed = False
            for q in range(q0, q1):
                res = G[q, 0] * u0 + G[q, 1] * u1 - h[q]
                if (active[q] and res < 0.0) or (not active[q] and res > 0.0):
                    consistent = False
                if active[q] != (res > 0.0):
                    changed = True
                    active[q] = res > 0.0
            ok[n] = consistent
            if not changed:
                break
        q0 = q1
    return U, ok


@numba.njit(cache=True)
def polygon_keep(G, h, verts, tol):
    """Rows (k, r) of ``G u <= h`` (G (k, r, nu)) that some vertex of the
    agent's input polygon (k, nv, nu) violates by more than ``-tol``."""
    k, r, nu = G.shape
    keep = np.empty((k, r), dtype=np.bool_)
    for n in range(k):
        for t in range(r):
            best = -math.inf
            for v in range(verts.shape[1]):
                s = 0.0
                for c in range(nu):
                    s += G[n, t, c] * verts[n, v, c]
                if s > best:
                    best = s
            keep[n, t] = best > h[n, t] - tol
    return keep


@numba.njit(cache=True)
def violates(G, h, keep, U):
    """(k,) true where ``U[n]`` violates a kept row of ``G[n] u <= h[n]``
    (G (k, r, nu), h and keep (k, r))."""
    k, r, nu = G.shape
    out = np.zeros(k, dtype=np.bool_)
    for n in range(k):
        for t in range(r):
            if keep[n, t]:
                s = 0.0
                for c in range(nu):
                    s += G[n, t, c] * U[n, c]
                if s > h[n, t]:
                    out[n] = True
                    break
    return out


@numba.njit(cache=True)
def rows_violated(nc, Gc, bc, U, k):
    """(k,) true where ``U[n]`` violates one of its rows ``Gc u <= bc``
    (owners ``nc``)."""
    out = np.zeros(k, dtype=np.bool_)
    nu = U.shape[1]
    for t in range(nc.shape[0]):
        if _dot(Gc, t, U, nc[t], nu) > bc[t]:
            out[nc[t]] = True
    return out


@numba.njit(cache=True)
def agent_problem(u_ref, k_u, Gv, bv, wv, v0, v1, ss_G, ss_h, ss_w, Gc, bc, c0, c1,
                  sr_G, sr_h, G_spd, h_spd, spd_keep, G_in, h_in, vo_hard):
    """One agent's QP arrays ``(P, c, G, h)`` (:func:`mjcbf.qp._problem_arrays`)
    from its group's row arrays, without Python-level slicing.

    Soft rows: the agent's VO rows ``Gv[v0:v1]`` then static soft rows ``ss``.
    Hard rows: its braking/guard rows ``Gc[c0:c1]``, static hard rows ``sr``,
    (the soft rows, if ``vo_hard``), its kept speed rows, its input rows.
    """
    E2 = np.zeros((0, Gv.shape[1]))
    E1 = np.zeros(0)
    C = np.ascontiguousarray
    g_sp = C(G_spd[spd_keep])
    h_sp = C(h_spd[spd_keep])
    gv, hv, w = C(Gv[v0:v1]), C(bv[v0:v1]), C(wv[v0:v1])
    gc, hc = C(Gc[c0:c1]), C(bc[c0:c1])
    if vo_hard:
        return _problem_arrays(u_ref, k_u, (E2, E2), (E1, E1), (E1, E1),
                               (gc, sr_G, gv, ss_G, g_sp, G_in), (hc, sr_h, hv, ss_h, h_sp, h_in))
    return _problem_arrays(u_ref, k_u, (gv, ss_G), (hv, ss_h), (w, ss_w),
                           (gc, sr_G, E2, E2, g_sp, G_in), (hc, sr_h, E1, E1, h_sp, h_in))


def warm_up() -> float:
    """Compile (or load from numba's cache) every kernel with the argument
    types the controller passes, so no control step pays for it.

    Returns:
        The time it took, in [s].
    """
    import time

    t0 = time.perf_counter()
    f, i, b = np.float64, np.int64, np.bool_
    one_i = np.zeros(1, dtype=i)
    P = np.array([[0.0, 0.0], [3.0, 0.0]])
    ones, pair = np.ones(2, dtype=f), np.ones(1, dtype=f)
    X2, B = np.zeros((1, 2)), np.eye(2)[None].copy()
    verts = np.array([[[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]])
    _, Gc, bc, nc, Gv, bv, nv, wv, _, _ = group_rows(
        one_i, one_i + 1, one_i.copy(), P, P.copy(), X2, X2.copy(), X2.copy(), B, X2.copy(),
        ones, ones.copy(), ones.copy(), np.ones(2, dtype=b), pair, pair.copy(), pair.copy(),
        pair.copy(), pair.copy(), pair.copy(), pair.copy(), verts, True, True, True, True,
        0.05, 1e-6)
    hard_violation(nc, Gc, bc, X2, 1)
    soft_minimiser_2d(X2, pair, Gv, bv, wv, nv, 4)
    Gp, hp = np.ones((1, 4, 2)), np.ones((1, 4))
    keep = polygon_keep(Gp, hp, verts, 1e-6)
    violates(Gp, hp, keep, X2)
    rows_violated(nc, Gc, bc, X2, 1)
    E2, E1 = np.zeros((0, 2)), np.zeros(0)
    agent_problem(X2[0], 1.0, Gv, bv, wv, 0, len(bv), E2, E1, E1, Gc, bc, 0, len(bc), E2, E1,
                  Gp[0], hp[0], keep[0], Gp[0], hp[0], False)
    return time.perf_counter() - t0
