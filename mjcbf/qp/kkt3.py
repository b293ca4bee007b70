"""The certificates of the exact 3-D solver (:mod:`mjcbf.qp.exact3`): the
KKT measure of a point and the check of a Farkas certificate.

KKT: multipliers ``mu >= 0`` of at most three active hard rows (Caratheodory
in R^3), the best non-negative least-squares fit of ``-grad f(u)`` over every
one, two and three active row normals (singular pairs and triples skipped);
the measure is the largest of

* stationarity: ``|grad f + A'mu|`` relative to ``1 + |grad of each term|``,
  or, if smaller, the distance to the optimum that the residual's component
  in the active rows' subspace bounds (``f`` is ``2 k_u``-strongly convex
  there) relative to ``1 + |u|`` (three independent rows pin ``u``: none);
* primal violation ``max (a_i.u - b_i) / (|a_i| (1 + |u|) + |b_i|)``;
* complementarity ``mu_i |b_i - a_i.u| / (gradient scale (1 + |u|))``.

Farkas: ``y >= 0`` with ``|A'y| <= 1e-12 sum y (|a| + |b|)`` and
``-b'y > _GAP sum y (|a| + |b|)``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from . import jitcache
from .exact import _ACT, _GAP


@numba.njit(cache=True)
def _d(x, y):
    """``x.y`` of two 3-vectors (no BLAS call for three products)."""
    return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]


@numba.njit(cache=True)
def _farkas3(A, b, lam):
    """``(1, res)`` if ``lam`` is a Farkas certificate of ``A u <= b``
    (``lam >= 0``, ``|A'lam|`` tiny and ``b'lam < 0`` by a margin, both
    relative to ``sum lam (|a| + |b|)``), else ``(2, inf)``."""
    sy, s0, s1, s2, gap = 0.0, 0.0, 0.0, 0.0, 0.0
    for r in range(b.shape[0]):
        y = lam[r]
        if y == 0.0:
            continue
        if not (y > 0.0):
            return 2, math.inf
        sy += y * (math.sqrt(A[r, 0] ** 2 + A[r, 1] ** 2 + A[r, 2] ** 2) + abs(b[r]))
        s0 += y * A[r, 0]
        s1 += y * A[r, 1]
        s2 += y * A[r, 2]
        gap += y * b[r]
    if not (sy > 0.0):
        return 2, math.inf
    res = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2) / sy
    if res <= 1e-12 and -gap > _GAP * sy:
        return 1, res
    return 2, math.inf


@numba.njit(cache=True)
def _det3(a0, a1, a2, b0, b1, b2, c0, c1, c2):
    """``det [a b c]`` (columns), the triple product ``a.(b x c)``."""
    return a0 * (b1 * c2 - b2 * c1) - a1 * (b0 * c2 - b2 * c0) + a2 * (b0 * c1 - b1 * c0)


@numba.njit(cache=True)
def _kkt3(u, r, k, G, h, w, A, b, lam):
    """Multipliers of the active hard rows (into ``lam``) and the KKT measure
    of ``u`` (module doc)."""
    g = 2.0 * k * (u - r)
    gs = 1.0 + math.sqrt(g[0] ** 2 + g[1] ** 2 + g[2] ** 2)
    for j in range(h.shape[0]):
        res = G[j, 0] * u[0] + G[j, 1] * u[1] + G[j, 2] * u[2] - h[j]
        if res > 0.0:
            c = 2.0 * w[j] * res
            g[0] += c * G[j, 0]
            g[1] += c * G[j, 1]
            g[2] += c * G[j, 2]
            gs += abs(c) * math.sqrt(G[j, 0] ** 2 + G[j, 1] ** 2 + G[j, 2] ** 2)
    nu_ = 1.0 + math.sqrt(u[0] ** 2 + u[1] ** 2 + u[2] ** 2)
    R = b.shape[0]
    act = np.empty(R, dtype=np.int64)
    na = 0
    primal = 0.0
    for i in range(R):
        lam[i] = 0.0
        an = math.sqrt(A[i, 0] ** 2 + A[i, 1] ** 2 + A[i, 2] ** 2)
        s = A[i, 0] * u[0] + A[i, 1] * u[1] + A[i, 2] * u[2] - b[i]
        scale = an * nu_ + abs(b[i])
        if scale > 0.0:
            primal = max(primal, s / scale)
        if an > 0.0 and s >= -_ACT * scale:
            act[na] = i
            na += 1
    best = math.sqrt(g[0] ** 2 + g[1] ** 2 + g[2] ** 2)
    sel = np.full(3, -1, dtype=np.int64)
    mus = np.zeros(3)
    res = g.copy()
    for p in range(na):
        i = act[p]
        ai = A[i]
        aii = _d(ai, ai)
        gi = _d(g, ai)
        mi = -gi / aii
        if mi >= 0.0:
            v = g + mi * ai
            rn = math.sqrt(_d(v, v))
            if rn < best:
                best, res[:] = rn, v
                sel[:], mus[:] = (i, -1, -1), (mi, 0.0, 0.0)
        for q in range(p + 1, na):
            j = act[q]
            aj = A[j]
            aij, ajj, gj = _d(ai, aj), _d(aj, aj), _d(g, aj)
            det = aii * ajj - aij * aij          # Gram determinant: |a_i x a_j|^2
            if det <= 1e-24 * aii * ajj:
                continue
            m1 = (-gi * ajj + gj * aij) / det
            m2 = (-gj * aii + gi * aij) / det
            if m1 >= 0.0 and m2 >= 0.0:
                v = g + m1 * ai + m2 * aj
                rn = math.sqrt(_d(v, v))
                if rn < best:
                    best, res[:] = rn, v
                    sel[:], mus[:] = (i, j, -1), (m1, m2, 0.0)
            for t in range(q + 1, na):
                l_ = act[t]
                al = A[l_]
                D = _det3(ai[0], ai[1], ai[2], aj[0], aj[1], aj[2], al[0], al[1], al[2])
                if abs(D) <= 1e-12 * math.sqrt(aii * ajj * _d(al, al)):
                    continue
                # Cramer: [a_i a_j a_l] mu = -g.
                x1 = -_det3(g[0], g[1], g[2], aj[0], aj[1], aj[2], al[0], al[1], al[2]) / D
                x2 = -_det3(ai[0], ai[1], ai[2], g[0], g[1], g[2], al[0], al[1], al[2]) / D
                x3 = -_det3(ai[0], ai[1], ai[2], aj[0], aj[1], aj[2], g[0], g[1], g[2]) / D
                if x1 >= 0.0 and x2 >= 0.0 and x3 >= 0.0:
                    v = g + x1 * ai + x2 * aj + x3 * al
                    rn = math.sqrt(_d(v, v))
                    if rn < best:
                        best, res[:] = rn, v
                        sel[:], mus[:] = (i, j, l_), (x1, x2, x3)
    # The distance bound of the residual's component in the active rows'
    # subspace (with heavy slack weights the residual's round-off alone is
    # w |g|^2 eps |u|); three independent rows pin u: the residual counts.
    if sel[2] >= 0:
        step = math.inf
    elif sel[1] >= 0:
        ai, aj = A[sel[0]], A[sel[1]]
        c = np.array([ai[1] * aj[2] - ai[2] * aj[1], ai[2] * aj[0] - ai[0] * aj[2],
                      ai[0] * aj[1] - ai[1] * aj[0]])
        step = abs(_d(c, res)) / (math.sqrt(_d(c, c)) * 2.0 * k)
    elif sel[0] >= 0:
        ai = A[sel[0]]
        v = res - _d(res, ai) / _d(ai, ai) * ai
        step = math.sqrt(_d(v, v)) / (2.0 * k)
    else:
        step = best / (2.0 * k)
    stat = min(best / gs, step / nu_)
    comp = 0.0
    for t in range(3):
        i = sel[t]
        if i >= 0:
            lam[i] = mus[t]
            s = b[i] - (A[i, 0] * u[0] + A[i, 1] * u[1] + A[i, 2] * u[2])
            comp = max(comp, mus[t] * abs(s) / (gs * nu_))
    kkt = max(stat, max(primal, 0.0), comp)
    return kkt if math.isfinite(kkt) else math.inf


@numba.njit(cache=True)
def certificate3(u, u_ref, k_u, Gs, hs, ws, A, b):
    """KKT measure and multipliers ``(kkt, lam (R,))`` of any point ``u`` (3,)
    for the QP :func:`solve_exact3` takes (e.g. to judge another solver)."""
    lam = np.zeros(b.shape[0])
    kkt = _kkt3(u, u_ref, k_u, Gs, hs, ws, A, b, lam)
    return kkt, lam


jitcache.refresh("kkt3", jitcache.kernels(globals()), ("exact", "kkt3"), __file__)
