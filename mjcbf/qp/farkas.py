"""Certificates that no admissible input satisfies a set of rows (Farkas' lemma).

The controller's joint QP (:mod:`mjcbf.controllers.cbfvo.joint`) can fail for
two reasons: its rows ``G x <= h`` admit no input of the members' input
polygons at all (a genuine conflict: no controller could keep every barrier
condition this step), or the solver failed on a feasible problem. Only the
first is a limit of the barrier; this module tells them apart with a
certificate that is checked in exact terms, not trusted from a solver status.

A multiplier ``y >= 0`` (r,) with ``h . y = -1`` proves that no ``x`` in the
product ``X = X_1 x ... x X_q`` of the members' polygons satisfies the rows
when

    L(y) = sum_m min_{v in vertices(X_m)} (G^T y)_m . v  >  -1,

because every ``x`` with ``G x <= h`` has ``(G^T y) . x = y . G x <= y . h = -1``
while every ``x`` in ``X`` has ``(G^T y) . x >= L(y)`` (a linear function's
minimum over a polygon is at a vertex). For a system without an admissible
point such a ``y`` exists (Farkas' lemma, with the polygons' own rows among
``G``); for one with an admissible point none does, so a certificate can never
be wrong, only missing.

``y`` is found by one PIQP solve of the linear program

    max  sum_m t_m   s.t.  t_m <= (G_n^T y)_m . v  for every vertex v of X_m,
                           h_n . y = -1,  y >= 0

over the rows normalised to unit normals (``G_n``, ``h_n``), with a tiny
quadratic regularisation so that PIQP has a unique optimum (the polygons hold
the origin, so the objective is bounded by 0). The check above is then done
on the original rows, whatever PIQP's status (its iterate is only a
candidate).
"""

from __future__ import annotations

import numpy as np
import piqp

_REG = 1e-12
"""Regularisation ``eps`` of the multiplier problem (relative to unit rows)."""
_MARGIN = 1e-9
"""``L(y)`` must exceed ``h . y`` (about -1) by this much (rounding in ``G^T y``)."""


def certificate(G: np.ndarray, h: np.ndarray, vertices: list[np.ndarray]) -> np.ndarray | None:
    """A Farkas multiplier proving that no admissible input satisfies ``G x <= h``.

    Args:
        G: (r, n) rows over the stacked inputs ``x = (x_1, ..., x_q)``, each
            ``x_m`` of the same size ``nu = n / q``.
        h: (r,) offsets.
        vertices: The members' input polygons, ``q`` arrays (nv_m, nu) of
            vertices; ``x_m`` is admissible when it lies in their convex hull.

    Returns:
        ``y`` (r,) ``>= 0`` with ``h . y = -1`` (up to rounding) and
        ``L(y) > h . y`` (module doc), or ``None`` when none was found (the rows may be feasible, or
        the multiplier problem did not give one).
    """
    G = np.asarray(G, dtype=float)
    h = np.asarray(h, dtype=float)
    r, n = G.shape
    q = len(vertices)
    if r == 0 or q == 0 or n % q:
        return None
    # A row 0 . x <= h < 0 is its own certificate.
    norms = np.linalg.norm(G, axis=1)
    zero = norms <= 0.0
    if np.any(zero & (h < 0.0)):
        y = np.zeros(r)
        t = int(np.nonzero(zero & (h < 0.0))[0][0])
        y[t] = -1.0 / h[t]
        return y
    keep = ~zero
    Gn = G[keep] / norms[keep, None]
    hn = h[keep] / norms[keep]
    if not np.any(hn < 0.0):   # (y >= 0 with hn . y = -1 needs a negative offset)
        return None
    z = _multiplier(Gn, hn, vertices)
    if z is None:
        return None
    y = np.zeros(r)
    y[keep] = np.maximum(z, 0.0) / norms[keep]
    s = float(h @ y)
    if not s < 0.0:
        return None
    y /= -s
    # (h . y is -1 up to rounding; the proof needs L(y) > h . y.)
    return y if lower_bound(G, y, vertices) > float(h @ y) + _MARGIN else None


def lower_bound(G: np.ndarray, y: np.ndarray, vertices: list[np.ndarray]) -> float:
    """``L(y)``: the smallest value of ``(G^T y) . x`` over the product of the
    polygons ``vertices`` (module doc)."""
    g = np.asarray(G, dtype=float).T @ np.asarray(y, dtype=float)
    nu = g.shape[0] // len(vertices)
    return float(sum(np.min(np.asarray(V, dtype=float) @ g[m * nu:(m + 1) * nu])
                     for m, V in enumerate(vertices)))


def _multiplier(Gn: np.ndarray, hn: np.ndarray, vertices: list[np.ndarray]
                ) -> np.ndarray | None:
    """PIQP's iterate ``y`` (r,) of the module doc's linear program."""
    r, n = Gn.shape
    q = len(vertices)
    nu = n // q
    # Variables (y, t); rows  t_m - (G_n,m v)^T y <= 0  for each member m, vertex v.
    blocks = []
    for m, V in enumerate(vertices):
        V = np.asarray(V, dtype=float)
        B = np.zeros((V.shape[0], r + q))
        B[:, :r] = -(V @ Gn[:, m * nu:(m + 1) * nu].T)
        B[:, r + m] = 1.0
        blocks.append(B)
    A = np.asfortranarray(np.vstack(blocks))
    P = np.asfortranarray(_REG * np.eye(r + q))
    c = np.concatenate([np.zeros(r), -np.ones(q)])
    Aeq = np.asfortranarray(np.concatenate([hn, np.zeros(q)])[None, :])
    lb = np.concatenate([np.zeros(r), np.full(q, -np.inf)])
    s = piqp.DenseSolver()
    s.settings.verbose = False
    s.settings.eps_abs = 1e-10
    s.settings.eps_rel = 1e-10
    s.settings.max_iter = 200
    s.setup(P, c, Aeq, np.array([-1.0]), A, None, np.zeros(A.shape[0]), lb,
            np.full(r + q, np.inf))
    s.solve()
    # Whatever PIQP's status, its iterate is only a candidate: certificate()
    # checks it in exact terms.
    y = np.array(s.result.x)[:r]
    return y if np.all(np.isfinite(y)) else None
