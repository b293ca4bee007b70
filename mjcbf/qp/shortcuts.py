"""Exact shortcuts past the solver.

An agent whose reference input ``u_ref`` satisfies all of its rows gets
``u = u_ref``: with zero slacks the objective is 0, its global minimum, so
that is the QP's unique solution. Where the minimiser of the objective with
the slacks eliminated (:func:`soft_minimiser_2d`) satisfies every hard row,
it is the solution. Only the remaining agents need PIQP.
"""

from __future__ import annotations

import numba
import numpy as np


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


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernel."""
    X2 = np.zeros((1, 2))
    soft_minimiser_2d(X2, np.ones(1), np.ones((1, 2)), np.ones(1), np.ones(1),
                      np.zeros(1, dtype=np.int64), 4)
