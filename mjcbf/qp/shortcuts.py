"""Exact shortcuts past the solver.

An agent whose reference input ``u_ref`` satisfies all of its rows gets
``u = u_ref``: with zero slacks the objective is 0, its global minimum, so
that is the QP's unique solution. Where the minimiser of the objective with
the slacks eliminated (:func:`soft_minimiser_2d`, :func:`soft_minimiser_3d`;
:func:`soft_minimiser` picks by ``nu``) satisfies every hard row, it is the
solution. Only the remaining agents need PIQP.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, inline="always")
def _residual(G, q, U, n, h):
    """``G_q . U_n - h_q``, summed from the first term (any ``nu``)."""
    s = G[q, 0] * U[n, 0]
    for c in range(1, G.shape[1]):
        s += G[q, c] * U[n, c]
    return s - h[q]


@numba.njit(cache=True)
def _initial_active(U_ref, G, h, owner):
    """The rows ``u_ref`` violates (Q,): the active set the Newton starts from."""
    active = np.empty(h.shape[0], dtype=np.bool_)
    for q in range(h.shape[0]):
        active[q] = _residual(G, q, U_ref, owner[q], h) > 0.0
    return active


@numba.njit(cache=True)
def _update_active(G, h, U, n, q0, q1, active):
    """Residuals of agent ``n``'s rows ``q0:q1`` at ``U[n]``: ``(consistent,
    changed)``, consistent when the set ``U[n]`` was computed with matches
    them; ``active`` becomes the set of rows with a positive residual."""
    consistent = True
    changed = False
    for q in range(q0, q1):
        res = _residual(G, q, U, n, h)
        if (active[q] and res < 0.0) or (not active[q] and res > 0.0):
            consistent = False
        if active[q] != (res > 0.0):
            changed = True
            active[q] = res > 0.0
    return consistent, changed


@numba.njit(cache=True)
def soft_minimiser_2d(U_ref, k_u, G, h, w, owner, max_iter):
    """Slack-eliminated minimiser of each agent's objective, ``nu = 2``.

    With ``lambda_j = max(0, G_j u - h_j)`` the objective is
    ``f(u) = k_u |u - u_ref|^2 + sum_j w_j max(0, G_j u - h_j)^2``, convex and
    C1. For an active set ``S`` its stationary point solves
    ``(k_u I + sum_S w_j G_j G_j^T) u = k_u u_ref + sum_S w_j h_j G_j``; the set
    is updated from the residuals (starting from the rows ``u_ref`` violates)
    until it is consistent (``G_j u >= h_j`` on ``S``, ``<=`` off it), where
    ``grad f(u) = 0``: ``u`` is the global minimiser of ``f``. If it also
    satisfies every hard row it is the QP's unique solution (exact up to
    round-off). Consistency is judged against the set ``u`` was computed with
    (the updated one would pass trivially after the last iteration).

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
    active = _initial_active(U_ref, G, h, owner)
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
            c += k_u[n]
            r0 += k_u[n] * U_ref[n, 0]
            r1 += k_u[n] * U_ref[n, 1]
            det = a * c - b * b                 # > 0: k_u I + a PSD matrix
            u0 = (c * r0 - b * r1) / det
            u1 = (a * r1 - b * r0) / det
            U[n, 0] = u0
            U[n, 1] = u1
            consistent, changed = _update_active(G, h, U, n, q0, q1, active)
            ok[n] = consistent
            if not changed:
                break
        q0 = q1
    return U, ok


@numba.njit(cache=True)
def solve_spd3(a, b, c, d, e, f, r0, r1, r2):
    """``x`` (three floats) solving ``M x = r`` for the symmetric positive
    definite ``M = [[a, b, c], [b, d, e], [c, e, f]]`` (Cholesky, written out)."""
    l11 = math.sqrt(a)
    l21 = b / l11
    l31 = c / l11
    l22 = math.sqrt(d - l21 * l21)
    l32 = (e - l31 * l21) / l22
    l33 = math.sqrt(f - l31 * l31 - l32 * l32)
    y0 = r0 / l11
    y1 = (r1 - l21 * y0) / l22
    y2 = (r2 - l31 * y0 - l32 * y1) / l33
    x2 = y2 / l33
    x1 = (y1 - l32 * x2) / l22
    x0 = (y0 - l21 * x1 - l31 * x2) / l11
    return x0, x1, x2


@numba.njit(cache=True)
def soft_minimiser_3d(U_ref, k_u, G, h, w, owner, max_iter):
    """:func:`soft_minimiser_2d` for ``nu = 3``: the same active-set Newton
    iteration, each step solving the 3x3 system
    ``(k_u I + sum_S w_j G_j G_j^T) u = k_u u_ref + sum_S w_j h_j G_j``
    (:func:`solve_spd3`; the matrix is ``k_u I`` plus a PSD one).

    Args:
        U_ref: (k, 3). k_u: (k,). G: VO rows (Q, 3). h, w: (Q,).
        owner: Agent of each row (Q,), sorted.

    Returns:
        ``(U, ok)``: (k, 3) and (k,), as :func:`soft_minimiser_2d`.
    """
    k = U_ref.shape[0]
    Q = h.shape[0]
    U = np.empty((k, 3))
    ok = np.ones(k, dtype=np.bool_)
    active = _initial_active(U_ref, G, h, owner)
    q0 = 0
    for n in range(k):
        q1 = q0
        while q1 < Q and owner[q1] == n:
            q1 += 1
        for _ in range(max_iter):
            m00 = m01 = m02 = m11 = m12 = m22 = 0.0
            r0 = r1 = r2 = 0.0
            for q in range(q0, q1):
                if not active[q]:
                    continue
                g0, g1, g2, wq = G[q, 0], G[q, 1], G[q, 2], w[q]
                m00 += wq * (g0 * g0)
                m01 += wq * (g0 * g1)
                m02 += wq * (g0 * g2)
                m11 += wq * (g1 * g1)
                m12 += wq * (g1 * g2)
                m22 += wq * (g2 * g2)
                r0 += wq * (h[q] * g0)
                r1 += wq * (h[q] * g1)
                r2 += wq * (h[q] * g2)
            ku = k_u[n]
            u0, u1, u2 = solve_spd3(m00 + ku, m01, m02, m11 + ku, m12, m22 + ku,
                                    r0 + ku * U_ref[n, 0], r1 + ku * U_ref[n, 1],
                                    r2 + ku * U_ref[n, 2])
            U[n, 0] = u0
            U[n, 1] = u1
            U[n, 2] = u2
            consistent, changed = _update_active(G, h, U, n, q0, q1, active)
            ok[n] = consistent
            if not changed:
                break
        q0 = q1
    return U, ok


def soft_minimiser(U_ref, k_u, G, h, w, owner, max_iter):
    """:func:`soft_minimiser_2d` or :func:`soft_minimiser_3d`, by ``U_ref``'s
    columns (k, nu), nu = 2 or 3."""
    nu = U_ref.shape[1]
    if nu == 2:
        return soft_minimiser_2d(U_ref, k_u, G, h, w, owner, max_iter)
    if nu == 3:
        return soft_minimiser_3d(U_ref, k_u, G, h, w, owner, max_iter)
    raise ValueError(f"soft_minimiser: nu = 2 or 3, got {nu}")


def warm_up(inputs: tuple[int, ...] = (2, 3)) -> None:
    """Compile (or load from numba's cache) the kernels for ``inputs``
    inputs per agent (2, 3 or both)."""
    if 2 in inputs:
        soft_minimiser_2d(np.zeros((1, 2)), np.ones(1), np.ones((1, 2)), np.ones(1), np.ones(1),
                          np.zeros(1, dtype=np.int64), 4)
    if 3 in inputs:
        soft_minimiser_3d(np.zeros((1, 3)), np.ones(1), np.ones((1, 3)), np.ones(1), np.ones(1),
                          np.zeros(1, dtype=np.int64), 4)
