"""PIQP solvers for the CBF-VO QP (:mod:`mjcbf.qp.problem`), reused across
solves: one dense solver per problem size, so the setup cost is paid once per
size and later solves only ``update``."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import piqp

from .problem import Problem

_SOLVED = piqp.PIQP_SOLVED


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

    Attributes:
        piqp_seconds: Wall time spent inside PIQP's own ``setup``/``update``
            and ``solve`` calls, summed over the pool's solves, in [s] (a
            solve's ``seconds`` also count the Python around them).
    """

    def __init__(self, eps_abs: float = 1e-8, eps_rel: float = 1e-9, max_iter: int = 200):
        self._solvers: dict[tuple[int, int], piqp.DenseSolver] = {}
        # The variable bounds each solver holds: problems share one read-only
        # (lb, ub) pair per shape (qp.variable_bounds), which needs no update.
        self._bounds: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
        self.eps_abs = eps_abs
        self.eps_rel = eps_rel
        self.max_iter = max_iter
        self.piqp_seconds = 0.0

    def _new(self) -> piqp.DenseSolver:
        s = piqp.DenseSolver()
        s.settings.verbose = False
        s.settings.eps_abs = self.eps_abs
        s.settings.eps_rel = self.eps_rel
        s.settings.max_iter = self.max_iter
        return s

    def solve(self, prob: Problem) -> Solution:
        """Solve ``prob`` (its arrays are not written to)."""
        return Solution(*self.solve_arrays(prob.P, prob.c, prob.G, prob.h, prob.lb, prob.ub))

    def solve_arrays(self, P: np.ndarray, c: np.ndarray, G: np.ndarray, h: np.ndarray,
                     lb: np.ndarray, ub: np.ndarray) -> tuple[np.ndarray, bool, str, float]:
        """:meth:`solve` on a :class:`~mjcbf.qp.problem.Problem`'s arrays, without
        building it or the :class:`Solution` (the controller's per-agent solves:
        ~2 us of the ~40 of a solve); returns the solution's fields ``(x, ok,
        status, seconds)``."""
        t0 = time.perf_counter()
        r = G.shape[0]
        key = (P.shape[0], r)
        solver = self._solvers.get(key)
        if r:
            G = G if G.flags.f_contiguous else np.asfortranarray(G)
        else:
            G = h = None
        P = P if P.flags.f_contiguous else np.asfortranarray(P)
        try:
            held = self._bounds.get(key)
            # (identity is sameness only for arrays nobody can write to)
            same = held is not None and held[0] is lb and held[1] is ub \
                and not (lb.flags.writeable or ub.flags.writeable)
            t1 = time.perf_counter()
            if solver is None:
                solver = self._new()
                solver.setup(P, c, None, None, G, None, h, lb, ub)
                self._solvers[key] = solver
            # (Positional: keywords cost ~1 us more a call; the order is
            # update's, P, c, A, b, G, h_l, h_u, x_l, x_u.)
            elif G is None:
                solver.update(P, c, None, None, None, None, None, lb, ub)
            elif same:   # (the same answers to the bit, ~2 us less per solve)
                solver.update(P, c, None, None, G, None, h)
            else:
                solver.update(P, c, None, None, G, None, h, lb, ub)
            status = solver.solve()
            self.piqp_seconds += time.perf_counter() - t1
            self._bounds[key] = (lb, ub)
        except (ValueError, RuntimeError) as exc:  # malformed data: never crash a run
            self._solvers.pop(key, None)
            self._bounds.pop(key, None)
            return (np.zeros(P.shape[0]), False, f"error: {exc}", time.perf_counter() - t0)
        x = np.array(solver.result.x)
        # (Python floats: cheaper than isfinite().all() or a sum for these sizes.)
        ok = status == _SOLVED and all(map(math.isfinite, x.tolist()))
        return x, ok, "PIQP_SOLVED" if ok else status.name, time.perf_counter() - t0
