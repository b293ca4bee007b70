"""An exact solver of the CBF-VO QP for three inputs, with a KKT certificate.

The QP of :mod:`mjcbf.qp.exact` in space: with the slacks eliminated
(``lambda_j = max(0, g_j.u - h_j)``)

    min  f(u) = k_u |u - u_ref|^2 + sum_j w_j max(0, g_j.u - h_j)^2
    s.t. A u <= b                                         (u in R^3)

``f`` is strictly convex and C1, so the solution is unique. It is found as in
RVO2-3D's ``linearProgram3``, with the quadratic objective: start at the
minimiser of ``f`` (Newton on the soft rows' active set, 3x3 Cholesky, exact
line searches); take the hard rows one by one (most violated at the free
minimiser first); when the current point violates row ``i``, the optimum over
the rows taken so far lies on the plane ``a_i.u = b_i``
(convexity: the segment from it to the current point crosses the plane).
On the plane ``u = p + E z`` (``p = a_i b_i / |a_i|^2``, ``E`` (3, 2) an
orthonormal basis of ``a_i``'s complement) and, since ``|E z + p - u_ref|^2
= |z - E'(u_ref - p)|^2 + const``,

    f(p + E z) = k_u |z - z_ref|^2 + sum_j w_j max(0, (g_j E).z - (h_j - g_j.p))^2 + const
    rows j taken: (a_j E) z <= b_j - a_j.p,            z_ref = E'(u_ref - p),

the 2-D problem of :func:`mjcbf.qp.exact.solve_exact` (lines, then
intervals). Rows parallel to the plane (``|a_j E| <= _PAR |a_j|``) either
hold on all of it (dropped) or exclude it: then rows ``i, j`` are a Farkas
certificate. An infeasible plane problem's certificate ``y`` (``y >= 0``,
``sum_j y_j a_j E = 0``, ``sum_j y_j (b_j - a_j.p) < 0``) lifts to
``y_i = -(sum_j y_j a_j).a_i / |a_i|^2``: then ``A'y = 0`` and ``b'y < 0``
(at most four rows: Helly's theorem in space); ``y_i < 0`` can only be
round-off (the rows taken hold at the current point, beyond plane ``i``) and
the lifted certificate is checked numerically in 3-D, like every verdict.

Every optimal answer carries a KKT certificate: multipliers ``mu >= 0`` on at
most three active rows (Caratheodory in R^3: the best non-negative least
squares fit of ``-grad f`` over every one, two and three active normals) and
``kkt``, the largest of the stationarity residual (relative to the gradient's
scale, or the distance to the optimum it bounds along the active rows'
subspace, ``f`` being ``2 k_u``-strongly convex, relative to ``1 + |u|``),
the primal violation (in units of ``1 + |u|`` per unit row normal) and
complementarity (:mod:`mjcbf.qp.kkt3`). The plane problems' own verdicts are not trusted: only this
final certificate (all rows) makes an answer optimal, so an uncertain step
can cost a hand-off, never a wrong answer. Anything not certified to
:data:`~mjcbf.qp.exact.KKT_TOL` is status 2, for the caller to hand to PIQP.

Status: 0 optimal, 1 infeasible (certified), 2 uncertain.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from . import jitcache
from .exact import _NEWTON, _PAR, _VIOL, KKT_TOL, solve_exact, sort_head
from .kkt3 import _d, _farkas3, _kkt3, certificate3
from .rows import gather_blocks, scatter_blocks
from .shortcuts import solve_spd3


@numba.njit(cache=True)
def _line1(kd2, kd0, beta, alpha, w, tlo, thi):
    """Exact minimiser ``t`` in ``[tlo, thi]`` of ``k |d|^2 t^2 + 2 kd0 t +
    sum_j w_j max(0, alpha_j + t beta_j)^2`` (``kd2 = k |d|^2 > 0``): the 1-D
    piecewise quadratic along a line, as :func:`mjcbf.qp.exact._line_min`."""
    m = beta.shape[0]
    bp = np.empty(m)
    nb = 0
    for j in range(m):
        if beta[j] != 0.0:
            tj = -alpha[j] / beta[j]
            if tj > tlo and tj < thi:
                bp[nb] = tj
                nb += 1
    sort_head(bp, nb)
    if tlo > -math.inf and _slope1(kd2, kd0, beta, alpha, w, tlo) >= 0.0:
        return tlo
    if thi < math.inf and _slope1(kd2, kd0, beta, alpha, w, thi) <= 0.0:
        return thi
    lo, hi = 0, nb                # first breakpoint with slope >= 0 (non-decreasing)
    while lo < hi:
        mid = (lo + hi) // 2
        if _slope1(kd2, kd0, beta, alpha, w, bp[mid]) >= 0.0:
            hi = mid
        else:
            lo = mid + 1
    ta = bp[lo - 1] if lo > 0 else tlo
    tb = bp[lo] if lo < nb else thi
    tm = 0.5 * (ta + tb) if ta > -math.inf and tb < math.inf else (
        tb - 1.0 - abs(tb) if tb < math.inf else (ta + 1.0 + abs(ta) if ta > -math.inf else 0.0))
    c1, c0 = kd2, kd0             # the slope on (ta, tb): c1 t + c0, the piece's rows
    for j in range(m):
        if alpha[j] + tm * beta[j] > 0.0:
            c1 += w[j] * beta[j] * beta[j]
            c0 += w[j] * beta[j] * alpha[j]
    return min(max(-c0 / c1, ta), tb)


@numba.njit(cache=True)
def _slope1(kd2, kd0, beta, alpha, w, t):
    """Half the derivative of :func:`_line1`'s function at ``t``."""
    s = kd2 * t + kd0
    for j in range(beta.shape[0]):
        res = alpha[j] + t * beta[j]
        if res > 0.0:
            s += w[j] * beta[j] * res
    return s


@numba.njit(cache=True)
def _free_min3(r, k, G, h, w):
    """Minimiser (3,) of ``f`` over R^3: Newton steps on the current point's
    active set, each followed by an exact line search (a descent method), until
    the step vanishes; the KKT check judges the result."""
    u = r.copy()
    m = h.shape[0]
    beta = np.empty(m)
    alpha = np.empty(m)
    for _ in range(_NEWTON):
        m00, m01, m02, m11, m12, m22 = k, 0.0, 0.0, k, 0.0, k
        q0, q1, q2 = k * r[0], k * r[1], k * r[2]
        for j in range(m):
            g0, g1, g2 = G[j, 0], G[j, 1], G[j, 2]
            if g0 * u[0] + g1 * u[1] + g2 * u[2] - h[j] > 0.0:
                wj = w[j]
                m00 += wj * g0 * g0
                m01 += wj * g0 * g1
                m02 += wj * g0 * g2
                m11 += wj * g1 * g1
                m12 += wj * g1 * g2
                m22 += wj * g2 * g2
                q0 += wj * h[j] * g0
                q1 += wj * h[j] * g1
                q2 += wj * h[j] * g2
        n0, n1, n2 = solve_spd3(m00, m01, m02, m11, m12, m22, q0, q1, q2)
        d0, d1, d2 = n0 - u[0], n1 - u[1], n2 - u[2]
        if abs(d0) + abs(d1) + abs(d2) <= 1e-15 * (1.0 + abs(u[0]) + abs(u[1]) + abs(u[2])):
            break
        for j in range(m):
            beta[j] = G[j, 0] * d0 + G[j, 1] * d1 + G[j, 2] * d2
            alpha[j] = G[j, 0] * u[0] + G[j, 1] * u[1] + G[j, 2] * u[2] - h[j]
        kd2 = k * (d0 * d0 + d1 * d1 + d2 * d2)
        kd0 = k * (d0 * (u[0] - r[0]) + d1 * (u[1] - r[1]) + d2 * (u[2] - r[2]))
        t = _line1(kd2, kd0, beta, alpha, w, -math.inf, math.inf)
        u[0] += t * d0
        u[1] += t * d1
        u[2] += t * d2
    return u


@numba.njit(cache=True)
def _plane_basis(a0, a1, a2, an):
    """Two orthonormal vectors (2, 3) orthogonal to ``a`` (``|a| = an > 0``)."""
    n0, n1, n2 = a0 / an, a1 / an, a2 / an
    E = np.empty((2, 3))
    # Cross with the axis least aligned with n: |n x axis| >= sqrt(2/3).
    if abs(n0) <= abs(n1) and abs(n0) <= abs(n2):
        e0, e1, e2 = 0.0, n2, -n1
    elif abs(n1) <= abs(n2):
        e0, e1, e2 = -n2, 0.0, n0
    else:
        e0, e1, e2 = n1, -n0, 0.0
    s = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
    e0, e1, e2 = e0 / s, e1 / s, e2 / s
    E[0, 0], E[0, 1], E[0, 2] = e0, e1, e2
    E[1, 0] = n1 * e2 - n2 * e1
    E[1, 1] = n2 * e0 - n0 * e2
    E[1, 2] = n0 * e1 - n1 * e0
    return E


@numba.njit(cache=True)
def solve_exact3(u_ref, k_u, Gs, hs, ws, A, b):
    """The QP (module doc) for ``nu = 3``.

    Args:
        u_ref: (3,). k_u: Tracking weight (> 0). Gs: Soft rows (m, 3).
        hs, ws: (m,) right-hand sides and slack weights (> 0). A: Hard rows
        (R, 3). b: (R,).

    Returns:
        ``(status, u, lam, kkt)`` as :func:`mjcbf.qp.exact.solve_exact`:
        status 0 optimal, 1 infeasible, 2 uncertain; ``u`` (3,); ``lam`` (R,)
        the multipliers (optimal) or a Farkas certificate (infeasible);
        ``kkt`` the KKT measure or the certificate's relative residual.
    """
    R = b.shape[0]
    m = hs.shape[0]
    lam = np.zeros(R)
    u = _free_min3(u_ref, k_u, Gs, hs, ws)
    A2 = np.empty((R, 2))
    b2 = np.empty(R)
    idx = np.empty(R, dtype=np.int64)
    G2 = np.empty((m, 2))
    h2 = np.empty(m)
    z_ref = np.empty(2)
    # Rows in order of their (unit-normal) violation at the free minimiser:
    # the most violated plane is the likeliest to hold the optimum, so the
    # later rows rarely move it again (any order is exact; this one is
    # about 2.5x faster than the given order on the sphere swaps' QPs).
    viol = np.empty(R)
    for i in range(R):
        an = math.sqrt(_d(A[i], A[i]))
        viol[i] = (_d(A[i], u) - b[i]) / an if an > 0.0 else -b[i]
    order = np.argsort(-viol, kind="mergesort")
    for t in range(R):
        i = order[t]
        a = A[i]
        an2 = _d(a, a)
        an = math.sqrt(an2)
        if an == 0.0:
            if b[i] < 0.0:
                lam[i] = 1.0
                st, res = _farkas3(A, b, lam)
                return st, u, lam, res
            continue
        if _d(a, u) - b[i] <= _VIOL * (an * (1.0 + abs(u[0]) + abs(u[1]) + abs(u[2])) + abs(b[i])):
            continue
        p = a * (b[i] / an2)
        E = _plane_basis(a[0], a[1], a[2], an)
        pn = 1.0 + abs(p[0]) + abs(p[1]) + abs(p[2])
        m2 = 0
        for tj in range(t):
            j = order[tj]
            aj = A[j]
            ajn = math.sqrt(_d(aj, aj))
            if ajn == 0.0:
                continue                   # b_j >= 0 here, else returned at j
            c0, c1 = _d(aj, E[0]), _d(aj, E[1])
            alpha = _d(aj, p) - b[j]
            if math.hypot(c0, c1) <= _PAR * ajn:
                if alpha > _VIOL * (ajn * pn + abs(b[j])):
                    # Parallel to the plane and excluding it: rows i, j.
                    lam[:] = 0.0
                    lam[j] = 1.0
                    lam[i] = -_d(aj, a) / an2
                    st, res = _farkas3(A, b, lam)
                    return st, u, lam, res
                continue
            A2[m2, 0], A2[m2, 1], b2[m2], idx[m2] = c0, c1, -alpha, j
            m2 += 1
        for j in range(m):
            G2[j, 0], G2[j, 1] = _d(Gs[j], E[0]), _d(Gs[j], E[1])
            h2[j] = hs[j] - _d(Gs[j], p)
        d = u_ref - p
        z_ref[0], z_ref[1] = _d(d, E[0]), _d(d, E[1])
        st2, z, lam2, _ = solve_exact(z_ref, k_u, G2, h2, ws, A2[:m2], b2[:m2])
        if st2 == 1:
            lam[:] = 0.0
            s = np.zeros(3)
            for q in range(m2):
                lam[idx[q]] = lam2[q]
                s += lam2[q] * A[idx[q]]
            lam[i] = -_d(s, a) / an2
            st, res = _farkas3(A, b, lam)
            return st, u, lam, res
        # Status 2 of the plane problem goes on: the final certificate judges.
        u = p + z[0] * E[0] + z[1] * E[1]
    kkt = _kkt3(u, u_ref, k_u, Gs, hs, ws, A, b, lam)
    return (0 if kkt <= KKT_TOL else 2), u, lam, kkt


@numba.njit(cache=True)
def solve_batch3(U_ref, k_u, soft_G, soft_h, soft_w, soft_off, hard_G, hard_h, hard_off, todo):
    """:func:`solve_exact3` for every agent ``n`` with ``todo[n]``, in one call:
    :func:`mjcbf.qp.exact.solve_batch` for ``nu = 3`` (same arguments and
    returns, ``U_ref`` (k, 3), row blocks ``G`` (Q_b, 3))."""
    k = U_ref.shape[0]
    status = np.full(k, -1, dtype=np.int64)
    U = U_ref.copy()
    kkt = np.zeros(k)
    nh = 0
    for hb in hard_h:
        nh += hb.shape[0]
    lam = np.zeros(nh)
    for n in range(k):
        if not todo[n]:
            continue
        Gs, hs, ws = gather_blocks(n, soft_G, soft_h, soft_w, soft_off)
        A, bb, _ = gather_blocks(n, hard_G, hard_h, hard_h, hard_off)
        st, u, la, kk = solve_exact3(U_ref[n], k_u[n], Gs, hs, ws, A, bb)
        status[n], U[n], kkt[n] = st, u, kk
        scatter_blocks(lam, la, n, hard_off, hard_h)
    return status, U, lam, kkt


jitcache.refresh("exact3", jitcache.kernels(globals()),
                 ("exact", "exact3", "kkt3", "rows", "shortcuts"), __file__)


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernels of this module."""
    G, h = np.ones((1, 3)), np.ones(1)
    solve_exact3(np.zeros(3), 1.0, G, h, h, G, h)
    certificate3(np.zeros(3), np.zeros(3), 1.0, G, h, h, G, h)
    off = np.array([0, 1], dtype=np.int64)
    todo = np.ones(1, dtype=np.bool_)
    # The controller's blocks: braking, speed, input set.
    solve_batch3(np.zeros((1, 3)), np.ones(1), (G,), (h,), (h,), (off,), (G, G, G), (h, h, h),
                 (off, off, off), todo)
