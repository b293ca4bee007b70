"""An exact solver of a cluster's joint QP (:mod:`mjcbf.controllers.cbfvo.joint`),
with a KKT certificate: the weighted projection

    min  f(x) = sum_i w_i (x_i - x0_i)^2     s.t.  G x <= h       (x in R^n, w > 0)

With ``z = sqrt(w) x`` it is the Euclidean projection of ``z0 = sqrt(w) x0``
on ``{z : A z <= h}``, ``A = G diag(w)^-1/2``. It is solved by Goldfarb and
Idnani's dual active-set method (Math. Programming 27:1-33, 1983) for the
identity Hessian: start at the unconstrained minimiser ``z0``; while a row
is violated, add the most violated one ``p``: step along the part of
``a_p`` orthogonal to the active normals, lowering the active rows'
multipliers, until ``p`` holds with equality (then it joins the active set)
or an active multiplier reaches zero (that row leaves). The iterates stay
dual feasible (``z - z0 + A'u = 0``, ``u >= 0``) and the active normals
linearly independent; each addition raises the dual objective, so it ends.

Every answer is then certified on the original problem, as the exact
solver's (:mod:`mjcbf.qp.exact`): ``kkt``, the largest of the stationarity
residual (relative to ``1 + |z0|``), the primal violation (per unit row
normal, relative to ``1 + |x|`` and ``|h|``) and the complementarity, must
be at most :data:`~mjcbf.qp.exact.KKT_TOL`. Anything else is status 2, for
the caller to hand to PIQP: an empty polyhedron (``a_p`` in the span of
active normals with no multiplier to lower), the iteration guard or a
round-off failure of the certificate. So a hand-off costs time, never a
wrong answer, and PIQP keeps the verdict on infeasible joint QPs.

Status: 0 optimal (certified), 2 uncertain.
"""

from __future__ import annotations

import math
import time

import numba
import numpy as np

from .exact import KKT_TOL

_VIOL = 1e-13    # a row is violated beyond this (relative): the outer loop's test
_DEP = 1e-12     # |z-step|^2 <= _DEP |a_p|^2: a_p in the span of the active normals


@numba.njit(cache=True)
def _kkt(z, z0, A, h, u, x, G):
    """The KKT measure (module doc) of ``x = z / sqrt(w)`` with multipliers
    ``u`` (R,) of the scaled rows ``A``."""
    n, R = z.shape[0], h.shape[0]
    zs = 1.0
    for i in range(n):
        zs = max(zs, 1.0 + abs(z0[i]))
    stat = 0.0
    for i in range(n):
        g = z[i] - z0[i]
        for j in range(R):
            if u[j] != 0.0:
                g += A[j, i] * u[j]
        stat = max(stat, abs(g) / zs)
    xs = 1.0
    for i in range(n):
        xs += abs(x[i])
    prim, comp = 0.0, 0.0
    for j in range(R):
        gx, gn, an = 0.0, 0.0, 0.0
        for i in range(n):
            gx += G[j, i] * x[i]
            gn += G[j, i] * G[j, i]
            an += A[j, i] * A[j, i]
        gn = math.sqrt(gn)
        scale = gn * xs + abs(h[j])
        if scale == 0.0:
            continue
        res = (gx - h[j]) / scale
        prim = max(prim, res)
        if u[j] != 0.0:
            comp = max(comp, u[j] * math.sqrt(an) * abs(res) / zs)
    kkt = max(stat, prim, comp)
    return kkt if math.isfinite(kkt) else math.inf


@numba.njit(cache=True)
def project(w, x0, G, h):
    """The joint QP (module doc).

    Args:
        w: (n,) weights (> 0). x0: (n,) the point projected. G: (R, n) rows.
        h: (R,) right-hand sides.

    Returns:
        ``(status, x, mu, kkt)``: status 0 optimal (certified) or 2 uncertain
        (hand it to PIQP); ``x`` (n,) the answer and ``mu`` (R,) the rows'
        multipliers (``2 w (x - x0) + G' mu = 0``, ``mu >= 0``), meaningless
        unless 0; ``kkt`` the KKT measure.
    """
    n, R = x0.shape[0], h.shape[0]
    sw = np.sqrt(w)
    A = np.empty((R, n))
    anorm = np.empty(R)
    for j in range(R):
        s = 0.0
        for i in range(n):
            A[j, i] = G[j, i] / sw[i]
            s += A[j, i] * A[j, i]
        anorm[j] = math.sqrt(s)
    z0 = sw * x0
    z = z0.copy()
    u = np.zeros(R)
    act = np.empty(n, dtype=np.int64)
    na = 0
    N = np.empty((n, n))
    r = np.empty(n)
    d = np.empty(n)
    x = np.zeros(n)
    for _ in range(8 * (R + n) + 20):
        # The most violated row, relative to its normal and the point's size.
        p, best = -1, 0.0
        zs = 1.0
        for i in range(n):
            zs += abs(z[i])
        for j in range(R):
            if anorm[j] == 0.0:
                if h[j] < 0.0:
                    return 2, x, u, math.inf
                continue
            s = 0.0
            for i in range(n):
                s += A[j, i] * z[i]
            v = (s - h[j]) / (anorm[j] * zs + abs(h[j]))
            if v > _VIOL and v > best:
                p, best = j, v
        if p < 0:
            break
        uplus = 0.0
        while True:
            # r = (N N')^-1 N a_p over the active normals N (na, n); d = a_p - N'r.
            for i in range(n):
                d[i] = A[p, i]
            if na > 0:
                M = np.empty((na, na))
                rhs = np.empty(na)
                for a in range(na):
                    for b in range(na):
                        s = 0.0
                        for i in range(n):
                            s += N[a, i] * N[b, i]
                        M[a, b] = s
                    s = 0.0
                    for i in range(n):
                        s += N[a, i] * A[p, i]
                    rhs[a] = s
                ra = np.linalg.solve(M, rhs)
                for a in range(na):
                    r[a] = ra[a]
                    for i in range(n):
                        d[i] -= ra[a] * N[a, i]
            dd = 0.0
            for i in range(n):
                dd += d[i] * d[i]
            t1, l = math.inf, -1
            for a in range(na):
                if r[a] > 0.0:
                    q = u[act[a]] / r[a]
                    if q < t1:
                        t1, l = q, a
            if dd <= _DEP * anorm[p] * anorm[p]:
                if l < 0:
                    return 2, x, u, math.inf   # (no point meets the rows: PIQP decides)
                t = t1
                full = False
            else:
                s = 0.0
                for i in range(n):
                    s += A[p, i] * z[i]
                t2 = (s - h[p]) / dd
                full = t2 <= t1
                t = t2 if full else t1
                for i in range(n):
                    z[i] -= t * d[i]
            for a in range(na):
                u[act[a]] -= t * r[a]
            uplus += t
            if full:
                u[p] = uplus
                act[na] = p
                for i in range(n):
                    N[na, i] = A[p, i]
                na += 1
                break
            # Row act[l] leaves the active set.
            u[act[l]] = 0.0
            for a in range(l, na - 1):
                act[a] = act[a + 1]
                r[a] = r[a + 1]
                for i in range(n):
                    N[a, i] = N[a + 1, i]
            na -= 1
    else:
        return 2, x, u, math.inf   # (the iteration guard)
    for i in range(n):
        x[i] = z[i] / sw[i]
    kkt = _kkt(z, z0, A, h, u, x, G)
    return (0 if kkt <= KKT_TOL else 2), x, 2.0 * u, kkt


def warm_up() -> float:
    """Compile (or load from numba's cache) the kernels of this module;
    returns the seconds it took."""
    t0 = time.perf_counter()
    project(np.ones(2), np.zeros(2), np.ones((1, 2)), np.ones(1))
    return time.perf_counter() - t0
