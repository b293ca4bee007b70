"""An exact solver of the CBF-VO QP for two inputs, with a KKT certificate.

With the slacks eliminated (``lambda_j = max(0, g_j.u - h_j)``) the QP of
:mod:`mjcbf.qp.problem` is

    min  f(u) = k_u |u - u_ref|^2 + sum_j w_j max(0, g_j.u - h_j)^2
    s.t. A u <= b                                         (u in R^2)

``f`` is strictly convex and C1, so the solution is unique. It is found as
in a 2-D Seidel linear program (RVO2's ``linearProgram2``) with a quadratic
objective: start at the minimiser of ``f`` (Newton on the soft rows' active
set, with exact line searches); take the hard rows in order; when the current
point violates row ``i``, the optimum over rows ``0..i`` lies on the line
``a_i.u = b_i``, where ``f`` is a 1-D convex piecewise quadratic minimised
exactly (its pieces' breakpoints sorted, the piece holding the root of the
derivative solved) over the interval the earlier rows leave. An empty
interval yields a Farkas certificate ``y >= 0``, ``A'y = 0``, ``b'y < 0``
(two or three rows: Helly's theorem in the plane), checked numerically.

Every optimal answer carries a KKT certificate: the multipliers ``mu >= 0``
of the active hard rows (one or two normals suffice, Caratheodory) and
``kkt``, the largest of the relative stationarity residual (see
:func:`_kkt`), primal violation (in units of ``1 + |u|`` per unit row
normal) and complementarity. Anything not certified to :data:`KKT_TOL` is
status 2, for the caller to hand to PIQP.

Status: 0 optimal, 1 infeasible (certified), 2 uncertain.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from . import jitcache
from .rows import gather_blocks, offsets, scatter_blocks  # noqa: F401 (offsets: for callers)

KKT_TOL = 1e-9
"""Largest certified KKT measure of an optimal answer (relative)."""
_VIOL = 1e-13    # a row is violated beyond this (relative): Seidel's test
_PAR = 1e-12     # |a_j.d| <= _PAR |a_j|: row j parallel to the line
_ACT = 1e-9      # slack below this (relative): a candidate active row
_GAP = 1e-9      # Farkas gap needed for an infeasibility verdict (relative)
_NEWTON = 60     # iteration guard of the unconstrained minimisation


@numba.njit(cache=True)
def sort_head(x, n):
    """Sort ``x[:n]`` (no nan) in place, by insertion: a line's few breakpoints
    (``np.sort``: ~0.15 us a call and a new array, more than the sorting)."""
    for a in range(1, n):
        y = x[a]
        b = a - 1
        while b >= 0 and x[b] > y:
            x[b + 1] = x[b]
            b -= 1
        x[b + 1] = y


@numba.njit(cache=True)
def _slope(px, py, dx, dy, t, rx, ry, k, G, h, w):
    """Half the derivative of ``f(p + t d)`` at ``t``."""
    s = k * (dx * (px + t * dx - rx) + dy * (py + t * dy - ry))
    for j in range(h.shape[0]):
        beta = G[j, 0] * dx + G[j, 1] * dy
        res = G[j, 0] * px + G[j, 1] * py - h[j] + t * beta
        if res > 0.0:
            s += w[j] * beta * res
    return s


@numba.njit(cache=True)
def _line_min(px, py, dx, dy, tlo, thi, rx, ry, k, G, h, w, bp):
    """Exact minimiser ``t`` in ``[tlo, thi]`` of ``f(p + t d)`` (``d != 0``);
    ``bp`` (>= m,) is scratch space for the breakpoints."""
    m = h.shape[0]
    nb = 0
    for j in range(m):
        beta = G[j, 0] * dx + G[j, 1] * dy
        if beta != 0.0:
            tj = -(G[j, 0] * px + G[j, 1] * py - h[j]) / beta
            if tj > tlo and tj < thi:
                bp[nb] = tj
                nb += 1
    sort_head(bp, nb)
    if tlo > -math.inf and _slope(px, py, dx, dy, tlo, rx, ry, k, G, h, w) >= 0.0:
        return tlo
    if thi < math.inf and _slope(px, py, dx, dy, thi, rx, ry, k, G, h, w) <= 0.0:
        return thi
    # First breakpoint where the (non-decreasing) slope is >= 0.
    lo, hi = 0, nb
    while lo < hi:
        mid = (lo + hi) // 2
        if _slope(px, py, dx, dy, bp[mid], rx, ry, k, G, h, w) >= 0.0:
            hi = mid
        else:
            lo = mid + 1
    ta = bp[lo - 1] if lo > 0 else tlo
    tb = bp[lo] if lo < nb else thi
    # A point inside the piece, to read its active rows at.
    tm = 0.5 * (ta + tb) if ta > -math.inf and tb < math.inf else (
        tb - 1.0 - abs(tb) if tb < math.inf else (ta + 1.0 + abs(ta) if ta > -math.inf else 0.0))
    # On (ta, tb) the slope is linear: c1 t + c0 with the piece's active rows.
    c1 = k * (dx * dx + dy * dy)
    c0 = k * (dx * (px - rx) + dy * (py - ry))
    for j in range(m):
        beta = G[j, 0] * dx + G[j, 1] * dy
        alpha = G[j, 0] * px + G[j, 1] * py - h[j]
        if alpha + tm * beta > 0.0:
            c1 += w[j] * beta * beta
            c0 += w[j] * beta * alpha
    t = -c0 / c1
    return min(max(t, ta), tb)


@numba.njit(cache=True)
def _free_min(rx, ry, k, G, h, w, bp):
    """Minimiser of ``f`` over the plane: Newton steps on the active set of
    the current point, each followed by an exact line search (a descent
    method, so it cannot cycle but by round-off), until the step vanishes
    or the point repeats; the KKT check judges the result."""
    ux, uy = rx, ry
    px, py = math.nan, math.nan      # the point before (ux, uy)
    for it in range(_NEWTON):
        a, b, c, r0, r1 = k, 0.0, k, k * rx, k * ry
        for j in range(h.shape[0]):
            if G[j, 0] * ux + G[j, 1] * uy - h[j] > 0.0:
                g0, g1 = G[j, 0], G[j, 1]
                a += w[j] * g0 * g0
                b += w[j] * g0 * g1
                c += w[j] * g1 * g1
                r0 += w[j] * h[j] * g0
                r1 += w[j] * h[j] * g1
        det = a * c - b * b
        nx = (c * r0 - b * r1) / det
        ny = (a * r1 - b * r0) / det
        dx, dy = nx - ux, ny - uy
        if abs(dx) + abs(dy) <= 1e-15 * (1.0 + abs(ux) + abs(uy)):
            break
        t = _line_min(ux, uy, dx, dy, -math.inf, math.inf, rx, ry, k, G, h, w, bp)
        vx, vy = ux + t * dx, uy + t * dy
        # Each step depends on the point alone: a point met one or two steps
        # before repeats the course to the iteration guard, so return what
        # the guard's last step would (the same bits, without the steps).
        if _same(vx, ux) and _same(vy, uy):
            return vx, vy
        if _same(vx, px) and _same(vy, py):
            return (vx, vy) if (_NEWTON - it - 1) % 2 == 0 else (ux, uy)
        px, py = ux, uy
        ux, uy = vx, vy
    return ux, uy


@numba.njit(cache=True, inline="always")
def _same(x, y):
    """``x`` and ``y`` are the same float (signed zeros told apart; nan never)."""
    return x == y and math.copysign(1.0, x) == math.copysign(1.0, y)


@numba.njit(cache=True)
def _farkas(A, b, lam, i, yi, j, yj, l, yl):
    """Status and residual of the certificate ``y`` on rows ``i, j, l`` (-1:
    unused), written into ``lam``: ``(1, res)`` if ``y >= 0``, ``|A'y|`` is
    tiny and ``b'y < 0`` by a margin (all relative), else ``(2, inf)``."""
    sy = 0.0
    rx = 0.0
    ry = 0.0
    gap = 0.0
    for r, y in ((i, yi), (j, yj), (l, yl)):
        if r < 0:
            continue
        if not (y >= 0.0):
            return 2, math.inf
        lam[r] = y
        sy += y * (math.hypot(A[r, 0], A[r, 1]) + abs(b[r]))
        rx += y * A[r, 0]
        ry += y * A[r, 1]
        gap += y * b[r]
    if not (sy > 0.0):
        return 2, math.inf
    res = math.hypot(rx, ry) / sy
    if res <= 1e-12 and -gap > _GAP * sy:
        return 1, res
    return 2, math.inf


@numba.njit(cache=True)
def _kkt(ux, uy, rx, ry, k, G, h, w, A, b, lam):
    """Multipliers of the active hard rows (into ``lam``) and the KKT measure."""
    gx = 2.0 * k * (ux - rx)
    gy = 2.0 * k * (uy - ry)
    gs = 1.0 + math.hypot(gx, gy)
    for j in range(h.shape[0]):
        res = G[j, 0] * ux + G[j, 1] * uy - h[j]
        if res > 0.0:
            fx, fy = 2.0 * w[j] * res * G[j, 0], 2.0 * w[j] * res * G[j, 1]
            gx += fx
            gy += fy
            gs += math.hypot(fx, fy)
    nu_ = 1.0 + math.hypot(ux, uy)
    R = b.shape[0]
    act = np.empty(R, dtype=np.int64)
    na = 0
    primal = 0.0
    for i in range(R):
        lam[i] = 0.0
        an = math.hypot(A[i, 0], A[i, 1])
        s = A[i, 0] * ux + A[i, 1] * uy - b[i]
        scale = an * nu_ + abs(b[i])
        if scale > 0.0:
            primal = max(primal, s / scale)
        if an > 0.0 and s >= -_ACT * scale:
            act[na] = i
            na += 1
    best = math.hypot(gx, gy)
    bi, bj, bmi, bmj = -1, -1, 0.0, 0.0
    for p in range(na):
        i = act[p]
        ai0, ai1 = A[i, 0], A[i, 1]
        mi = -(gx * ai0 + gy * ai1) / (ai0 * ai0 + ai1 * ai1)
        if mi >= 0.0:
            r = math.hypot(gx + mi * ai0, gy + mi * ai1)
            if r < best:
                best, bi, bj, bmi, bmj = r, i, -1, mi, 0.0
        for q in range(p + 1, na):
            j = act[q]
            aj0, aj1 = A[j, 0], A[j, 1]
            det = ai0 * aj1 - ai1 * aj0
            if abs(det) <= 1e-12 * math.hypot(ai0, ai1) * math.hypot(aj0, aj1):
                continue
            mi = (-gx * aj1 + gy * aj0) / det
            mj = (-ai0 * gy + ai1 * gx) / det
            if mi >= 0.0 and mj >= 0.0:
                r = math.hypot(gx + mi * ai0 + mj * aj0, gy + mi * ai1 + mj * aj1)
                if r < best:
                    best, bi, bj, bmi, bmj = r, i, j, mi, mj
    # Stationarity: the residual relative to the gradient's scale, or the
    # distance to the optimum it bounds (f is 2 k_u-strongly convex, also
    # along the active line) relative to 1 + |u|, whichever is smaller: with
    # heavy slack weights the residual's round-off alone is w |g|^2 eps |u|.
    rx_ = gx + (bmi * A[bi, 0] if bi >= 0 else 0.0) + (bmj * A[bj, 0] if bj >= 0 else 0.0)
    ry_ = gy + (bmi * A[bi, 1] if bi >= 0 else 0.0) + (bmj * A[bj, 1] if bj >= 0 else 0.0)
    if bj >= 0:
        step = math.inf        # u is pinned by two rows: the residual alone counts
    elif bi >= 0:
        an = math.hypot(A[bi, 0], A[bi, 1])
        step = abs(-A[bi, 1] * rx_ + A[bi, 0] * ry_) / (an * 2.0 * k)
    else:
        step = math.hypot(rx_, ry_) / (2.0 * k)
    stat = min(best / gs, step / nu_)
    comp = 0.0
    for i, mu in ((bi, bmi), (bj, bmj)):
        if i >= 0:
            lam[i] = mu
            s = b[i] - (A[i, 0] * ux + A[i, 1] * uy)
            comp = max(comp, mu * abs(s) / (gs * nu_))
    kkt = max(stat, max(primal, 0.0), comp)
    return kkt if math.isfinite(kkt) else math.inf


@numba.njit(cache=True)
def solve_exact(u_ref, k_u, Gs, hs, ws, A, b):
    """The QP (module doc) for ``nu = 2``.

    Args:
        u_ref: (2,). k_u: Tracking weight (> 0). Gs: Soft rows (m, 2).
        hs, ws: (m,) right-hand sides and slack weights (> 0). A: Hard rows
        (R, 2). b: (R,).

    Returns:
        ``(status, u, lam, kkt)``: status 0 optimal, 1 infeasible, 2 uncertain;
        ``u`` (2,); ``lam`` (R,): the hard rows' multipliers if optimal
        (``grad f(u) + A'lam = 0``), a Farkas certificate if infeasible
        (``lam >= 0``, ``A'lam = 0``, ``b'lam < 0``); ``kkt``: the KKT measure
        (optimal) or the certificate's relative residual (infeasible).
    """
    R = b.shape[0]
    lam = np.zeros(R)
    u = np.zeros(2)
    rx, ry = u_ref[0], u_ref[1]
    k = k_u
    bp = np.empty(hs.shape[0])     # (_line_min's breakpoints, allocated once)
    ux, uy = _free_min(rx, ry, k, Gs, hs, ws, bp)
    for i in range(R):
        a0, a1 = A[i, 0], A[i, 1]
        an2 = a0 * a0 + a1 * a1
        an = math.sqrt(an2)
        if an == 0.0:
            if b[i] < 0.0:
                st, res = _farkas(A, b, lam, i, 1.0, -1, 0.0, -1, 0.0)
                return st, u, lam, res
            continue
        nuv = 1.0 + abs(ux) + abs(uy)
        if a0 * ux + a1 * uy - b[i] <= _VIOL * (an * nuv + abs(b[i])):
            continue
        px, py = a0 * b[i] / an2, a1 * b[i] / an2
        dx, dy = -a1 / an, a0 / an
        tlo, thi, jlo, jhi = -math.inf, math.inf, -1, -1
        for j in range(i):
            beta = A[j, 0] * dx + A[j, 1] * dy
            alpha = A[j, 0] * px + A[j, 1] * py - b[j]
            aj = math.hypot(A[j, 0], A[j, 1])
            if abs(beta) <= _PAR * aj:
                if alpha > _VIOL * (aj * (1.0 + abs(px) + abs(py)) + abs(b[j])):
                    # Parallel and excluding the line: rows i, j.
                    s = (A[j, 0] * a0 + A[j, 1] * a1) / an2
                    st, res = _farkas(A, b, lam, i, -s, j, 1.0, -1, 0.0)
                    return st, u, lam, res
                continue
            tj = -alpha / beta
            if beta > 0.0:
                if tj < thi:
                    thi, jhi = tj, j
            elif tj > tlo:
                tlo, jlo = tj, j
        if tlo > thi:
            if tlo - thi <= 1e-12 * (1.0 + abs(tlo) + abs(thi)):
                t = 0.5 * (tlo + thi)       # a vertex, up to round-off
            else:
                yl = A[jhi, 0] * dx + A[jhi, 1] * dy
                yh = -(A[jlo, 0] * dx + A[jlo, 1] * dy)
                cx = yl * A[jlo, 0] + yh * A[jhi, 0]
                cy = yl * A[jlo, 1] + yh * A[jhi, 1]
                s = (cx * a0 + cy * a1) / an2
                st, res = _farkas(A, b, lam, i, -s, jlo, yl, jhi, yh)
                return st, u, lam, res
        else:
            t = _line_min(px, py, dx, dy, tlo, thi, rx, ry, k, Gs, hs, ws, bp)
        ux, uy = px + t * dx, py + t * dy
    u[0] = ux
    u[1] = uy
    kkt = _kkt(ux, uy, rx, ry, k, Gs, hs, ws, A, b, lam)
    return (0 if kkt <= KKT_TOL else 2), u, lam, kkt


@numba.njit(cache=True)
def solve_batch(U_ref, k_u, soft_G, soft_h, soft_w, soft_off, hard_G, hard_h, hard_off, todo):
    """:func:`solve_exact` for every agent ``n`` with ``todo[n]``, in one call.

    Row blocks are owner-sorted (:class:`mjcbf.qp.rows.RowBlock`), given as
    tuples (one entry per block) of ``G`` (Q_b, 2), ``h`` (Q_b,), ``w``
    (Q_b,) (soft only) and ``off`` (k + 1,): agent ``n``'s rows of block ``b``
    are ``off[b][n]:off[b][n + 1]``; its soft and hard rows are those of the
    blocks, stacked in order.

    Args:
        U_ref: (k, 2). k_u: (k,). todo: (k,) bool.

    Returns:
        ``(status, U, lam, kkt)``: (k,) int64 (-1 where not ``todo``),
        (k, 2), the hard multipliers (or certificate) of every row of the
        hard blocks stacked (sum_b Q_b,), and (k,).
    """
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
        st, u, la, kk = solve_exact(U_ref[n], k_u[n], Gs, hs, ws, A, bb)
        status[n], U[n], kkt[n] = st, u, kk
        scatter_blocks(lam, la, n, hard_off, hard_h)
    return status, U, lam, kkt


@numba.njit(cache=True)
def certificate(u, u_ref, k_u, Gs, hs, ws, A, b):
    """KKT measure and multipliers ``(kkt, lam (R,))`` of any point ``u`` (2,)
    for the QP :func:`solve_exact` takes (e.g. to judge another solver)."""
    lam = np.zeros(b.shape[0])
    kkt = _kkt(u[0], u[1], u_ref[0], u_ref[1], k_u, Gs, hs, ws, A, b, lam)
    return kkt, lam


jitcache.refresh("exact", jitcache.kernels(globals()), ("exact", "rows"), __file__)


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernels of this module."""
    G, h = np.ones((1, 2)), np.ones(1)
    solve_exact(np.zeros(2), 1.0, G, h, h, G, h)
    certificate(np.zeros(2), np.zeros(2), 1.0, G, h, h, G, h)
    off = np.array([0, 1], dtype=np.int64)
    todo = np.ones(1, dtype=np.bool_)
    # The controller's blocks: braking, speed, input set.
    solve_batch(np.zeros((1, 2)), np.ones(1), (G,), (h,), (h,), (off,), (G, G, G), (h, h, h),
                (off, off, off), todo)
