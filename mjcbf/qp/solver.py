"""PIQP solvers for the CBF-VO QP (:mod:`mjcbf.qp.problem`), reused across
solves: one dense solver per problem size, so the setup cost is paid once per
size and later solves only ``update``."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import piqp

from .problem import Problem, variable_bounds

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

    def _run(self, key: tuple[int, int], P, c, G, h, lb, ub) -> tuple:
        """Set up the solver of size ``key`` (the first problem of it) or
        update it with the arrays (``G``, ``h`` ``None`` without rows; bounds
        it holds already are not passed), and solve; PIQP's calls are timed
        into :attr:`piqp_seconds`. Returns ``(solver, status)``, or ``(None,
        exc)`` where PIQP refused the data (the solver is dropped). Every
        solve of the pool goes through here: which call PIQP gets decides its
        answer's last bits."""
        solver = self._solvers.get(key)
        held = self._bounds.get(key)
        # (identity is sameness only for arrays nobody can write to:
        # variable_bounds' pairs)
        same = held is not None and held[0] is lb and held[1] is ub \
            and not (lb.flags.writeable or ub.flags.writeable)
        try:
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
        except (ValueError, RuntimeError) as exc:
            self._solvers.pop(key, None)
            self._bounds.pop(key, None)
            return None, exc
        self._bounds[key] = (lb, ub)
        return solver, status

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
        if r:
            G = G if G.flags.f_contiguous else np.asfortranarray(G)
        else:
            G = h = None
        P = P if P.flags.f_contiguous else np.asfortranarray(P)
        solver, status = self._run(key, P, c, G, h, lb, ub)
        if solver is None:   # (malformed data: never crash a run)
            return (np.zeros(P.shape[0]), False, f"error: {status}", time.perf_counter() - t0)
        x = np.array(solver.result.x)
        # (Python floats: cheaper than isfinite().all() or a sum for these sizes.)
        ok = status == _SOLVED and all(map(math.isfinite, x.tolist()))
        return x, ok, "PIQP_SOLVED" if ok else status.name, time.perf_counter() - t0

    def solve_packed(self, qb: np.ndarray, qi: np.ndarray, U: np.ndarray, answer: np.ndarray,
                     code: int, times: list[float], fail) -> int:
        """:meth:`solve_arrays` on every packed problem (:func:`mjcbf.qp.packed.problems`:
        ``qb``, ``qi``), in the order of the agents, without the Python of a
        call per problem (at N = 12 that was ~5 us a solve): a solved
        problem's first ``U.shape[1]`` variables go to ``U[n]`` (k, nu) and
        ``answer[n]`` becomes ``code``; for another, ``U[n], answer[n] =
        fail(n)``, before the next solve (a fallback may use this pool).
        Each solve's wall time [s] is appended to ``times``. Returns the
        number of problems solved (PIQP called).

        The same calls of PIQP's, in the same order, on the same arrays as
        :meth:`solve_arrays` on :func:`~mjcbf.qp.packed.packed_problem`'s,
        so the same answers to the bit. :meth:`solve_arrays` stays the one
        place every solve goes through: where it is replaced (on the class or
        this pool: scripts that record solves, tests that make them fail),
        nothing is solved here and -1 is returned, for the caller to call it
        per problem."""
        if type(self).solve_arrays is not _SOLVE_ARRAYS or "solve_arrays" in vars(self):
            return -1
        perf = time.perf_counter
        isfinite = math.isfinite
        nu = U.shape[1]
        q = qi.tolist()
        solved = 0
        for i in [i for i in range(0, len(q), 4) if q[i] >= 0]:   # (-1: nothing packed)
            t0 = perf()
            n = i // 4
            o, nn, r, m = q[i:i + 4]
            solved += 1
            e = o + nn * nn
            f = e + r * nn
            # (a C-ordered (b, a) reshape's transpose is the F-ordered (a, b) view, cheaper)
            P = qb[o:e].reshape(nn, nn).T
            G, h = (qb[e:f].reshape(nn, r).T, qb[f + nn:f + nn + r]) if r else (None, None)
            solver, status = self._run((nn, r), P, qb[f:f + nn], G, h, *variable_bounds(nu, m))
            if solver is not None:
                x = solver.result.x.tolist()
                ok = status == _SOLVED and all(map(isfinite, x))
            else:
                ok = False
            times.append(perf() - t0)
            if ok:
                U[n] = x[:nu]
                answer[n] = code
            else:
                U[n], answer[n] = fail(n)
        return solved


_SOLVE_ARRAYS = SolverPool.solve_arrays
"""The method :meth:`SolverPool.solve_packed` stands for (where nobody replaced it)."""
