"""The per-agent QP of CBF-VO: assembled as data, solved with PIQP.

Decision variables ``x = (u, lambda)``: the input ``u`` (nu) and one slack
``lambda_j >= 0`` per soft row (the VO rows). The problem is

    min  k_u |u - u_ref|^2 + k_vo sum_j w_j lambda_j^2
    s.t. G_soft u - lambda <= h_soft      (VO guidance, one slack per row)
         G_hard u          <= h_hard      (braking CBF, speed limit, input set)
         lambda >= 0

in PIQP's form ``1/2 x'Px + c'x, Gx <= h_u, x_l <= x <= x_u``.
:func:`assemble` builds it (no solver involved, so it can be tested on its
own); :class:`SolverPool` solves it and keeps one PIQP solver per problem size,
so the setup cost is paid once per size and later solves only ``update``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba
import numpy as np
import piqp


@dataclass(frozen=True)
class Rows:
    """Linear rows ``G u <= h``: ``G`` (r, nu), ``h`` (r,)."""

    G: np.ndarray
    h: np.ndarray

    @staticmethod
    def empty(nu: int) -> "Rows":
        return Rows(np.zeros((0, nu)), np.zeros(0))

    @staticmethod
    def stack(*rows: "Rows") -> "Rows":
        return Rows(np.concatenate([r.G for r in rows], axis=0),
                    np.concatenate([r.h for r in rows], axis=0))

    def __len__(self) -> int:
        return self.h.shape[0]

    def violation(self, u: np.ndarray) -> float:
        """Largest amount by which ``u`` violates a row (0 if none)."""
        if len(self) == 0:
            return 0.0
        return float(max(0.0, np.max(self.G @ u - self.h)))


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


def assemble(u_ref: np.ndarray, k_u: float, soft: Rows, soft_weights: np.ndarray,
             hard: Rows) -> Problem:
    """Build the CBF-VO QP.

    Args:
        u_ref: Reference input (nu,).
        k_u: Tracking weight.
        soft: Soft rows (m, nu); row j becomes ``G_j u - lambda_j <= h_j``.
        soft_weights: Penalty of each slack (m,): ``k_vo * w_j`` (must be > 0).
        hard: Hard rows (r, nu).

    Returns:
        The problem with ``n = nu + m`` variables and ``m + r`` rows.
    """
    return build_problem(u_ref, k_u, soft.G, soft.h, soft_weights, hard.G, hard.h)


def build_problem(u_ref: np.ndarray, k_u: float, G_soft: np.ndarray, h_soft: np.ndarray,
                  soft_weights: np.ndarray, G_hard: np.ndarray, h_hard: np.ndarray) -> Problem:
    """:func:`assemble` on plain arrays (no :class:`Rows`).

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
    ``mjcbf.controllers.pair_rows.agent_problem`` an agent's row groups)."""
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
_SOLVED = piqp.PIQP_SOLVED


def _bounds(nu: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Variable bounds (free inputs, non-negative slacks), shared read-only by
    every problem of that shape."""
    lb = np.zeros(nu + m)
    lb[:nu] = -np.inf
    ub = np.full(nu + m, np.inf)
    lb.flags.writeable = False
    ub.flags.writeable = False
    return lb, ub


@dataclass
class Solution:
    """What a solve returned.

    Attributes:
        x: Primal solution (n,) (meaningless unless ``ok``).
        ok: PIQP reported ``PIQP_SOLVED``.
        status: PIQP's status name.
        seconds: Wall time of setup/update plus solve, in [s].
    """

    x: np.ndarray
    ok: bool
    status: str
    seconds: float


class SolverPool:
    """PIQP dense solvers reused across solves, one per problem size ``(n, r)``.

    Args:
        eps_abs, eps_rel: PIQP's absolute and relative tolerances.
        max_iter: PIQP's iteration limit.
    """

    def __init__(self, eps_abs: float = 1e-8, eps_rel: float = 1e-9, max_iter: int = 200):
        self._solvers: dict[tuple[int, int], piqp.DenseSolver] = {}
        self.eps_abs = eps_abs
        self.eps_rel = eps_rel
        self.max_iter = max_iter

    def _new(self) -> piqp.DenseSolver:
        s = piqp.DenseSolver()
        s.settings.verbose = False
        s.settings.eps_abs = self.eps_abs
        s.settings.eps_rel = self.eps_rel
        s.settings.max_iter = self.max_iter
        return s

    def solve(self, prob: Problem) -> Solution:
        t0 = time.perf_counter()
        key = (prob.P.shape[0], prob.G.shape[0])
        solver = self._solvers.get(key)
        G = np.asfortranarray(prob.G) if prob.G.shape[0] else None
        h = prob.h if prob.G.shape[0] else None
        P = np.asfortranarray(prob.P)
        try:
            if solver is None:
                solver = self._new()
                solver.setup(P, prob.c, None, None, G, None, h, prob.lb, prob.ub)
                self._solvers[key] = solver
            elif G is None:
                solver.update(P=P, c=prob.c, x_l=prob.lb, x_u=prob.ub)
            else:
                solver.update(P=P, c=prob.c, G=G, h_u=h, x_l=prob.lb, x_u=prob.ub)
            status = solver.solve()
        except (ValueError, RuntimeError) as exc:  # malformed data: never crash a run
            self._solvers.pop(key, None)
            return Solution(np.zeros(prob.P.shape[0]), False, f"error: {exc}",
                            time.perf_counter() - t0)
        x = np.array(solver.result.x)
        # Any inf or nan entry makes the sum inf or nan (cheaper than
        # isfinite().all() for these sizes).
        ok = status == _SOLVED and math.isfinite(float(x.sum()))
        return Solution(x, ok, "PIQP_SOLVED" if ok else status.name, time.perf_counter() - t0)


def warm_up() -> float:
    """Compile (or load from numba's cache) the problem builder, which the
    fallback QP uses; returns the time it took, in [s]."""
    t0 = time.perf_counter()
    E2, E1 = np.zeros((0, 2)), np.zeros(0)
    build_problem(np.zeros(2), 1.0, E2, E1, E1, np.ones((1, 2)), np.ones(1))
    return time.perf_counter() - t0
