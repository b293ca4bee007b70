"""All barrier rows of one vehicle group in one compiled pass (numba).

:mod:`mjcbf.barriers` is the specification: each barrier and its row as a
pure, vectorised numpy function, tested against finite differences. This
kernel is the only runtime implementation: it evaluates the same expressions,
in the same floating-point order, for every candidate pair of a step inside
one ``numba.njit`` loop (at N = 12 the fused loop takes a few microseconds,
where ~150 small numpy calls took most of the controller time).
``tests/test_pair_kernel.py`` checks it against the :mod:`mjcbf.barriers`
functions.

An "object" ``j`` is another agent, a disc obstacle, or the closest point of
a box or capsule to the agent (radius 0, velocity 0, with the boundary's
curvature term ``kappa`` of :func:`mjcbf.barriers.h_brake`); every kind gets
the same three rows.

Per candidate pair ``q`` (agent ``i = idx[n_q]``, object ``j_q``), with
``p = p_j - p_i``, ``v = v_j - v_i``, ``r = R_j + R_i``:

* ``sampled`` (``params.barrier = "sampled"``): the sampled-data braking row
  (:func:`mjcbf.barriers.sampled_brake_row`), kept where it can bind on the
  input polygon;
* ``stopping`` (``params.barrier = "stopping"``, cars): the stopping-distance
  row (:func:`mjcbf.barriers.stopping_row`), kept where it can bind;
* otherwise the continuous braking CBF row (:func:`mjcbf.barriers.h_brake`,
  :func:`~mjcbf.barriers.cbf_row` with ``alpha_c``), kept while approaching
  and where it can bind on the input polygon, and the discrete-time guard row
  (:func:`mjcbf.barriers.guard_row`), kept where it can bind;
* VO row (:func:`~mjcbf.barriers.time_to_collision` with ``t_overlap = 0``,
  :func:`~mjcbf.barriers.h_vo`, ``cbf_row`` with ``alpha_vo``), kept where a
  collision is predicted within the horizon and the sensing radius and where
  it can bind.

A closest point of a box or capsule (``kappa >= 0``) gets the rows of
:mod:`mjcbf.controllers.cbfvo.static` (specified by
:mod:`mjcbf.controllers.cbfvo.static_spec`): in place of the guard row, the
sampled row with capacity ``u_max`` guards the continuous and the stopping
rows; its stopping row is kept only while the agent moves; ``vo_all`` adds
no VO row for it; and its ``h_c`` counts in the agent's smallest barrier
(``hmin_a``) but not in the group's (``hmin``, the run's ``min_h_c`` over
agents and discs).

Hard rows come out grouped by agent: that agent's braking rows in pair order,
then its guard rows in pair order (the order the QP sees them).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from . import jitcache
from .pair_terms import (_EPS, _adot, _bdot, _dot, _far, _sampled_row, _support, _vdot,
                         _vertex_norm)


@numba.njit(cache=True)
def group_rows(n_, j_, kappa, idx, P_all, V_all, p_i, v_i, a, B, U_ref, R, R_guard, share,
               use_guard, u_max, alpha_c, alpha_vo, horizon, sensing, k_vo, dist, verts,
               uniform, use_brake, with_guard, use_vo, dt, tol, sampled, cap, vo_all, stopping,
               pin):
    """Rows of every candidate pair of a group.

    Args:
        n_, j_: Pairs (Q,): local agent (sorted) and object index.
        kappa: Curvature term per pair (Q,), in [1/m]; negative for a disc
            (then ``1/|p|``, computed as a division, as for agents), ``>= 0``
            for the closest point of a box or capsule (see below); or an
            empty array (every pair a disc).
        idx: Global index of each local agent (k,).
        P_all, V_all: Object positions and velocities (M, d), [m], [m/s],
            ``d`` = 2 (plane) or 3 (space); agents first (object ``i`` is agent ``i``).
        p_i, v_i, a: Agents' reference point, velocity, drift (k, d).
        B: Input maps (k, d, nu). U_ref: Reference inputs (k, nu).
        R, R_guard, share: Per object (M,): inflated radius [m], guard radius
            [m], guard share ``c`` (2 controlled, 1 otherwise; 0: a car whose
            pair with this disc keeps the shared barrier of
            :mod:`mjcbf.barriers.mixed`, no braking row here).
        use_guard: Per object (M,): the agent's ``discrete_guard``.
        u_max, alpha_c, alpha_vo, horizon, sensing, k_vo: Per local agent (k,).
        dist: Centre distance per pair (Q,), or empty (no sensing test).
        verts: Input polygon vertices (k, nv, nu), or (k, 0, nu) (no
            support test). uniform: every agent has ``verts[0]``.
        use_brake, with_guard, use_vo: Which rows to build.
        dt: Control period [s]. tol: Support tolerance of the "can bind" test.
        sampled: Build the sampled-data braking row
            (:func:`mjcbf.barriers.sampled_brake_row`, with capacity
            ``min(cap[i], cap[j])`` and the share as the reciprocal split)
            instead of the continuous braking row and the guard row.
        cap: Braking capacity per object (M,), in [m/s^2] (``inf`` for
            obstacles and passive agents); used only when ``sampled``.
        stopping: Build the stopping-distance row instead
            (:func:`mjcbf.barriers.stopping_row`; capacities ``cap``, a
            neighbour with share 2 brakes too).
        vo_all: A VO row for every pair with ``h_vo`` defined (slack weight 0
            where no collision is predicted within the horizon), not only
            for predicted collisions.
        pin: Per object (M,): how far the split of a sampled row between two
            controlled agents leans toward the other one (``shift`` of
            :func:`mjcbf.barriers.sampled_brake_row` is ``pin[i] - pin[j]``);
            or empty (the even split).

    Returns:
        ``(hmin, Gc, bc, nc, sc, Gv, bv, nv, wv, bad, soft_bad, hmin_a, jc)``: the
        smallest ``h_c`` over all pairs but closest points; hard rows (Qc, nu), (Qc,), owners
        (Qc,), the share of each (Qc,) (2: a controlled neighbour's); VO
        rows (Qv, nu), (Qv,), owners, slack weights ``k_vo / T_col``; agents
        whose ``u_ref`` violates a hard row / a VO row (k,); the smallest
        ``h_c`` of each agent's pairs (k,); the object of each hard row (Qc,)
        (its ``j_``: agents first, then obstacles and closest points).
    """
    Q = n_.shape[0]
    k = idx.shape[0]
    nu = U_ref.shape[1]
    dim = P_all.shape[1]
    have_verts = verts.shape[1] > 0
    have_dist = dist.shape[0] == Q and Q > 0
    have_kappa = kappa.shape[0] == Q and Q > 0
    have_pin = pin.shape[0] > 0
    r_out = _vertex_norm(verts, uniform)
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
    hmin_a = np.full(k, math.inf)
    # Per-pair vectors of length dim (2 or 3); every sum over them starts from
    # its first term, so the 2-D results are bit-identical to the unrolled x/y form.
    pv = np.empty(dim)
    wvec = np.empty(dim)
    ph = np.empty(dim)
    dp = np.empty(dim)
    dv = np.empty(dim)
    qv = 0
    for q in range(Q):
        n = n_[q]
        j = j_[q]
        i = idx[n]
        m = 0 if uniform else n
        for e in range(dim):
            pv[e] = P_all[j, e] - p_i[n, e]
            wvec[e] = V_all[j, e] - v_i[n, e]
        r = R[j] + R[i]
        pp = _vdot(pv, pv, dim)
        pw = _vdot(pv, wvec, dim)
        ww = _vdot(wvec, wvec, dim)
        # -- braking CBF (barriers.h_brake; disc: kappa = 1/|p|) --------------
        d = math.sqrt(pp)
        ds = max(d, _EPS)
        for e in range(dim):
            ph[e] = pv[e] / ds
        proj = _vdot(wvec, ph, dim)
        nuv = min(proj, 0.0)
        um = u_max[n]
        if sampled:
            um = min(cap[i], cap[j])
        rec = share[j] == 2.0
        if stopping:
            si = _adot(v_i[n], v_i, n, dim)
            h = d - r - si / (2.0 * cap[i])
            if rec:
                h -= _adot(V_all[j], V_all, j, dim) / (2.0 * cap[j])
        else:
            h = d - r - nuv * nuv / (2.0 * um)
        static = have_kappa and kappa[q] >= 0.0
        # Share 0: a car of a disc-car pair that keeps the barrier both share
        # (its rows and h: mjcbf.qp.mixed_kernel); its VO row is built here.
        other_row = share[j] == 0.0
        if h < hmin and not static and not other_row:  # (the run's min_h_c: agents and discs)
            hmin = h
        if h < hmin_a[n] and not other_row:
            hmin_a[n] = h
        brake_row = use_brake and not other_row
        if brake_row and sampled:
            # -- sampled-data braking row (barriers.sampled_brake_row) ----------
            g = min(1.0, alpha_c[n] * dt)
            cc = share[j] * dt
            # Most pairs of a large swarm are far apart: a bound shows that their
            # row cannot bind (it would not be kept) without building it.
            if not (have_verts and _far(ph, proj, d, r, h, um, g, cc, a, B, n, nu, dim, dt,
                                        tol, r_out[m], have_pin and rec and pin[i] != pin[j])):
                sstar = _sampled_row(Gb, bb, q, ph, proj, d, r, h, um, g, cc, a, B, n, nu,
                                     dim, dt)
                if have_pin and rec:
                    shift = pin[i] - pin[j]
                    if shift != 0.0:
                        room = proj + cc * um - sstar
                        if room > 0.0:
                            bb[q] += shift * room
                keep = d > _EPS
                if keep and have_verts:
                    keep = _support(Gb, q, verts, m, nu) > bb[q] - tol
                keep_b[q] = keep
        elif brake_row and stopping:
            # -- stopping-distance row (barriers.stopping_row) ------------------
            ci = cap[i]
            for c in range(nu):
                Gb[q, c] = _bdot(v_i[n], B, n, c, dim) / ci
            bq_ = -_adot(ph, v_i, n, dim)
            if not rec:
                bq_ += _adot(ph, V_all, j, dim)
            bq_ -= _adot(v_i[n], a, n, dim) / ci
            bb[q] = bq_ + (0.5 if rec else 1.0) * alpha_c[n] * h
            # Against a box or capsule the row is kept while the agent moves.
            keep = not static or _vdot(v_i[n], v_i[n], dim) > 0.0
            if keep and have_verts:
                keep = _support(Gb, q, verts, m, nu) > bb[q] - tol
            keep_b[q] = keep
        elif brake_row:
            kk = nuv / um
            if have_kappa and kappa[q] >= 0.0:
                for e in range(dim):
                    dp[e] = ph[e] - kk * ((wvec[e] - proj * ph[e]) * kappa[q])
            else:
                for e in range(dim):
                    dp[e] = ph[e] - kk * ((wvec[e] - proj * ph[e]) / ds)
            for e in range(dim):
                dv[e] = -kk * ph[e]
            for c in range(nu):
                Gb[q, c] = _bdot(dv, B, n, c, dim)
            bb[q] = _vdot(dp, wvec, dim) - _adot(dv, a, n, dim) + alpha_c[n] * h
            keep = proj < 0.0
            if keep and have_verts:
                keep = _support(Gb, q, verts, m, nu) > bb[q] - tol
            keep_b[q] = keep
            # -- discrete-time guard --------------------------------------------
            if with_guard and use_guard[i] and d > _EPS and not static:
                cg = share[j] * dt * dt
                for c in range(nu):
                    Gg[q, c] = cg * _bdot(ph, B, n, c, dim)
                bg[q] = (d + dt * _vdot(ph, wvec, dim) - (R_guard[j] + R_guard[i])
                         - cg * _adot(ph, a, n, dim))
                keep = True
                if have_verts:
                    keep = _support(Gg, q, verts, m, nu) > bg[q] - tol
                keep_g[q] = keep
        if use_brake and static and not sampled and with_guard and use_guard[i]:
            # -- box or capsule: the sampled row with capacity u_max guards the
            # step of the continuous and stopping rows (controllers.cbfvo.static).
            hs = d - r - nuv * nuv / (2.0 * u_max[n])
            _sampled_row(Gg, bg, q, ph, proj, d, r, hs, u_max[n], min(1.0, alpha_c[n] * dt),
                         dt, a, B, n, nu, dim, dt)
            keep_g[q] = not have_verts or _support(Gg, q, verts, m, nu) > bg[q] - tol
        # -- velocity obstacle (barriers.time_to_collision, h_vo) ---------------
        if use_vo:
            if have_dist and not dist[q] <= sensing[n]:
                continue
            bq = 2.0 * pw
            cq = pp - r * r
            disc = bq * bq - 4.0 * ww * cq
            if cq <= 0.0:
                continue  # overlapping (T_col = 0)
            pred = ww > _EPS and disc >= 0.0 and bq < 0.0
            tcol = math.inf
            if pred:
                tcol = (-bq - math.sqrt(disc)) / (2.0 * ww)
            if not (pred and tcol > 0.0 and tcol <= horizon[n]):
                if not vo_all or static:
                    continue  # no collision predicted within the horizon
                tcol = math.inf
            s2 = pp - r * r
            speed = math.sqrt(ww)
            if not (s2 > _EPS and speed > _EPS):
                continue
            s = math.sqrt(max(s2, _EPS))
            hv = pw + speed * s
            gs = speed / s
            for e in range(dim):
                dp[e] = wvec[e] + gs * pv[e]
                dv[e] = pv[e] + s * (wvec[e] / speed)
            for c in range(nu):
                Gv[qv, c] = _bdot(dv, B, n, c, dim)
            bv[qv] = _vdot(dp, wvec, dim) - _adot(dv, a, n, dim) + alpha_vo[n] * hv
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
    sc = np.empty(nh)
    jc = np.empty(nh, dtype=np.int64)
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
                sc[t] = share[j_[q]]
                jc[t] = j_[q]
                if _dot(Gc, t, U_ref, n, nu) > bc[t]:
                    bad[n] = True
                t += 1
        q0 = q1
    return hmin, Gc, bc, nc, sc, Gv[:qv], bv[:qv], nv[:qv], wv[:qv], bad, soft_bad, hmin_a, jc


jitcache.refresh("pair_kernel", jitcache.kernels(globals()), ("pair_kernel", "pair_terms"),
                 __file__)


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernel with the argument types
    the controller passes."""
    f, i, b = np.float64, np.int64, np.bool_
    one_i = np.zeros(1, dtype=i)
    P = np.array([[0.0, 0.0], [3.0, 0.0]])
    ones, pair = np.ones(2, dtype=f), np.ones(1, dtype=f)
    X2, B = np.zeros((1, 2)), np.eye(2)[None].copy()
    verts = np.array([[[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]])
    group_rows(one_i, one_i + 1, pair.copy(), one_i.copy(), P, P.copy(), X2, X2.copy(),
               X2.copy(), B, X2.copy(), ones, ones.copy(), ones.copy(), np.ones(2, dtype=b),
               pair, pair.copy(), pair.copy(), pair.copy(), pair.copy(), pair.copy(),
               pair.copy(), verts, True, True, True, True, 0.05, 1e-6, True, ones.copy(), False,
               False, np.zeros(2))
