"""The per-agent QP of CBF-VO: assembled as data, solved with PIQP.

Decision variables ``x = (u, lambda)``: the input ``u`` (nu) and one slack
``lambda_j >= 0`` per soft row (the VO rows). The problem is

    min  k_u |u - u_ref|^2 + k_vo sum_j w_j lambda_j^2
    s.t. G_soft u - lambda <= h_soft      (VO guidance, one slack per row)
         G_hard u          <= h_hard      (braking CBF, speed limit, input set)
         lambda >= 0

in PIQP's form ``1/2 x'Px + c'x, Gx <= h_u, x_l <= x <= x_u``.
This module builds it (no solver involved, so it can be tested on its own;
:mod:`mjcbf.qp.solver` solves it). One builder serves the exact QP and the
relaxed fallback QP (whose relaxable rows are soft rows with a heavy weight).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numba
import numpy as np

_E2 = np.zeros((0, 2))
_E1 = np.zeros(0)
SOFT_BLOCKS = 3
HARD_BLOCKS = 6
"""Row blocks per problem (padded with empty blocks): one compiled
specialisation of the assembly kernel serves every problem."""


@dataclass(frozen=True)
class Problem:
    """A QP in PIQP's form: ``1/2 x'Px + c'x``, ``G x <= h``, ``lb <= x <= ub``.

    Attributes:
        P: (n, n). c: (n,). G: (r, n). h: (r,). lb, ub: (n,).
        nu: Number of input variables (the first ``nu`` entries of x).
    """

    P: np.ndarray
    c: np.ndarray
    G: np.ndarray
    h: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    nu: int


def build(u_ref: np.ndarray, k_u: float,
          soft: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]],
          hard: Sequence[tuple[np.ndarray, np.ndarray]]) -> Problem:
    """The QP from row blocks, stacked in order.

    Args:
        u_ref: Reference input (nu,). k_u: Tracking weight.
        soft: Up to :data:`SOFT_BLOCKS` blocks ``(G (m_b, nu), h (m_b,), w (m_b,))``;
            row j becomes ``G_j u - lambda_j <= h_j`` with slack weight ``w_j > 0``.
        hard: Up to :data:`HARD_BLOCKS` blocks ``(G (r_b, nu), h (r_b,))``.

    Returns:
        The problem with ``n = nu + m`` variables and ``m + r`` rows.
    """
    nu = u_ref.shape[0]
    e2 = _E2 if nu == 2 else np.zeros((0, nu))
    soft = list(soft) + [(e2, _E1, _E1)] * (SOFT_BLOCKS - len(soft))
    hard = list(hard) + [(e2, _E1)] * (HARD_BLOCKS - len(hard))
    f = _f64
    P, c, G, h = _problem_arrays(f(u_ref), float(k_u), tuple(f(b[0]) for b in soft),
                                 tuple(f(b[1]) for b in soft), tuple(f(b[2]) for b in soft),
                                 tuple(f(b[0]) for b in hard), tuple(f(b[1]) for b in hard))
    m = sum(int(b[1].shape[0]) for b in soft)
    return Problem(P, c, G, h, *variable_bounds(nu, m), nu)


def build_problem(u_ref: np.ndarray, k_u: float, G_soft: np.ndarray, h_soft: np.ndarray,
                  soft_weights: np.ndarray, G_hard: np.ndarray, h_hard: np.ndarray) -> Problem:
    """The QP (module doc) from one soft and one hard block of plain arrays.

    ``P`` and ``G`` are built Fortran-ordered, as PIQP takes them, so the
    solver call copies nothing.

    Args:
        u_ref: (nu,). k_u: Tracking weight. G_soft: (m, nu). h_soft: (m,).
        soft_weights: (m,). G_hard: (r, nu). h_hard: (r,).
    """
    f = _f64
    P, c, G, h = _problem_arrays(f(u_ref), float(k_u), (f(G_soft),), (f(h_soft),),
                                 (f(soft_weights),), (f(G_hard),), (f(h_hard),))
    return Problem(P, c, G, h, *variable_bounds(len(u_ref), len(h_soft)), len(u_ref))


def variable_bounds(nu: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    """``(lb, ub)`` (nu + m,) of a problem with ``nu`` inputs (free) and ``m``
    slacks (``>= 0``); one read-only pair per shape, shared by every problem."""
    bounds = _BOUNDS.get((nu, m))
    if bounds is None:
        bounds = _BOUNDS[(nu, m)] = _bounds(nu, m)
    return bounds


def problem_of(P: np.ndarray, c: np.ndarray, G: np.ndarray, h: np.ndarray, lb: np.ndarray,
               ub: np.ndarray) -> Problem:
    """The :class:`Problem` of the arrays :meth:`mjcbf.qp.SolverPool.solve_arrays`
    takes (scripts that record solves intercept that method): ``nu`` is the
    number of leading variables without a lower bound, the inputs of
    :func:`variable_bounds` (slacks are bounded by 0)."""
    free = np.isneginf(lb)
    nu = int(np.argmin(free)) if not free.all() else int(free.shape[0])
    return Problem(P, c, G, h, lb, ub, nu)


def _f64(a: np.ndarray) -> np.ndarray:
    """C-contiguous, writable float64 (one array type for the compiled kernel)."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    return a if a.flags.writeable else a.copy()


@numba.njit(cache=True)
def _problem_arrays(u_ref, k_u, G_soft, h_soft, w_soft, G_hard, h_hard):
    """``P`` (n, n), ``c`` (n,), ``G`` (m + r, n) Fortran-ordered and ``h``
    (m + r,) of the QP (module doc) from row blocks: tuples of C-contiguous
    float64 arrays (m_b, nu), (m_b,), (m_b,) soft and (r_b, nu), (r_b,) hard,
    stacked in order (:func:`build_problem` passes one block each,
    :func:`build` always the same number of blocks, padded)."""
    nu = u_ref.shape[0]
    m = 0
    for hb in h_soft:
        m += hb.shape[0]
    r = 0
    for hb in h_hard:
        r += hb.shape[0]
    n = nu + m
    P = np.zeros((n, n))                     # diagonal: its own transpose
    c = np.zeros(n)
    for j in range(nu):
        P[j, j] = 2.0 * k_u
        c[j] = (-2.0 * k_u) * u_ref[j]
    Gt = np.zeros((n, m + r))                # G transposed, so G = Gt.T is Fortran-ordered
    h = np.empty(m + r)
    t = 0
    for b in range(len(h_soft)):
        Gb, hb, wb = G_soft[b], h_soft[b], w_soft[b]
        for q in range(hb.shape[0]):
            for j in range(nu):
                Gt[j, t] = Gb[q, j]
            Gt[nu + t, t] = -1.0             # the row's own slack
            P[nu + t, nu + t] = 2.0 * wb[q]
            h[t] = hb[q]
            t += 1
    for b in range(len(h_hard)):
        Gb, hb = G_hard[b], h_hard[b]
        for q in range(hb.shape[0]):
            for j in range(nu):
                Gt[j, t] = Gb[q, j]
            h[t] = hb[q]
            t += 1
    return P.T, c, Gt.T, h


_BOUNDS: dict[tuple[int, int], tuple[np.ndarray, ...]] = {}


def _bounds(nu: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Variable bounds (free inputs, non-negative slacks), shared read-only by
    every problem of that shape."""
    lb = np.zeros(nu + m)
    lb[:nu] = -np.inf
    ub = np.full(nu + m, np.inf)
    lb.flags.writeable = False
    ub.flags.writeable = False
    return lb, ub


@numba.njit(cache=True)
def agent_arrays(u_ref, k_u, vo_hard, Gv, hv, wv, v0, v1, Gss, hss, wss, Gc, hc, c0, c1,
                 Gsr, hsr, Gs, hs, s0, s1, Gi, hi, i0, i1):
    """One agent's QP arrays ``(P, c, G, h)`` straight from its group's
    owner-sorted row blocks (the agent's rows are ``[t0, t1)`` of each), with
    no Python-level slicing: :func:`build` for the controller's hot path.

    Soft rows: the VO rows ``Gv[v0:v1]`` (weights ``wv``), then the static
    soft rows ``Gss``. Hard rows: braking/guard ``Gc[c0:c1]``, static hard
    ``Gsr``, (the soft rows, if ``vo_hard``), speed ``Gs[s0:s1]``, input set
    ``Gi[i0:i1]``.
    """
    nu = Gi.shape[1]
    E2 = np.zeros((0, nu))
    E1 = np.zeros(0)
    C = np.ascontiguousarray
    gv, bv, w = C(Gv[v0:v1]), C(hv[v0:v1]), C(wv[v0:v1])
    gc, bc = C(Gc[c0:c1]), C(hc[c0:c1])
    gs, bs = C(Gs[s0:s1]), C(hs[s0:s1])
    gi, bi = C(Gi[i0:i1]), C(hi[i0:i1])
    if vo_hard:
        return _problem_arrays(u_ref, k_u, (E2, E2, E2), (E1, E1, E1), (E1, E1, E1),
                               (gc, Gsr, gv, Gss, gs, gi), (bc, hsr, bv, hss, bs, bi))
    return _problem_arrays(u_ref, k_u, (gv, Gss, E2), (bv, hss, E1), (w, wss, E1),
                           (gc, Gsr, E2, E2, gs, gi), (bc, hsr, E1, E1, bs, bi))


def warm_up() -> None:
    """Compile (or load from numba's cache) the assembly kernels."""
    build(np.zeros(2), 1.0, [], [(np.ones((1, 2)), np.ones(1))])
    G, h, E2, E1 = np.ones((1, 2)), np.ones(1), np.zeros((0, 2)), np.zeros(0)
    for vo_hard in (False, True):
        agent_arrays(np.zeros(2), 1.0, vo_hard, G, h, h, 0, 1, E2, E1, E1, G, h, 0, 1,
                     E2, E1, G, h, 0, 1, G, h, 0, 1)
