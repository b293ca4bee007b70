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
    """

    def __init__(self, eps_abs: float = 1e-8, eps_rel: float = 1e-9, max_iter: int = 200):
        self._solvers: dict[tuple[int, int], piqp.DenseSolver] = {}
        # The variable bounds each solver holds: problems share one read-only
        # (lb, ub) pair per shape (qp.variable_bounds), which needs no update.
        self._bounds: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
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
            held = self._bounds.get(key)
            # (identity is sameness only for arrays nobody can write to)
            same = held is not None and held[0] is prob.lb and held[1] is prob.ub \
                and not (prob.lb.flags.writeable or prob.ub.flags.writeable)
            if solver is None:
                solver = self._new()
                solver.setup(P, prob.c, None, None, G, None, h, prob.lb, prob.ub)
                self._solvers[key] = solver
            elif G is None:
                solver.update(P=P, c=prob.c, x_l=prob.lb, x_u=prob.ub)
            elif same:   # (the same answers to the bit, ~2 us less per solve)
                solver.update(P=P, c=prob.c, G=G, h_u=h)
            else:
                solver.update(P=P, c=prob.c, G=G, h_u=h, x_l=prob.lb, x_u=prob.ub)
            self._bounds[key] = (prob.lb, prob.ub)
            status = solver.solve()
        except (ValueError, RuntimeError) as exc:  # malformed data: never crash a run
            self._solvers.pop(key, None)
            self._bounds.pop(key, None)
            return Solution(np.zeros(prob.P.shape[0]), False, f"error: {exc}",
                            time.perf_counter() - t0)
        x = np.array(solver.result.x)
        # (Python floats: cheaper than isfinite().all() or a sum for these sizes.)
        ok = status == _SOLVED and all(map(math.isfinite, x.tolist()))
        return Solution(x, ok, "PIQP_SOLVED" if ok else status.name, time.perf_counter() - t0)
