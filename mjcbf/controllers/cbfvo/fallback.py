"""What the CBF-VO controller does when PIQP does not report the exact QP solved.

1. The **relaxed QP**: the same problem with every row but the input set
   (braking, guard, speed, and VO rows if they are hard) given a slack of
   weight ``params.hard_slack_weight``, times ``FIRM`` (1000) on the rows
   against obstacles and passive agents: a controlled neighbour brakes too,
   a wall does not, so the neighbour's row gives way first. It is always feasible (``u = 0`` is
   admissible), so it fails only numerically. With ``params.qp_solver =
   "exact"`` the exact solver answers it first (a certified optimum only;
   else PIQP, as with the default solver).
2. If that fails too, **maximum braking**
   (:meth:`mjcbf.vehicles.base.Vehicle.brake`).

The controller counts each (``qp_failures``, ``fallback_relaxed``,
``fallback_brake``); a failing QP never ends a run, except for methods that
stop on infeasibility by definition (hVO).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ... import qp
from ...qp.exact import solve_exact
from ...qp.exact3 import solve_exact3
from ...qp.solver import SolverPool

_EMPTY = np.empty(0)
_EMPTY2 = np.empty((0, 2))
FIRM = 1.0e3
"""How much more the relaxed fallback's slack costs on a row against an
obstacle or passive agent than on one against a controlled neighbour."""


def fail(ctrl, veh, X_all, row, i, u_ref, n, hard, soft, speed, inputs,
         certified: bool = False) -> tuple[np.ndarray, int]:
    """The controller ``ctrl``'s answer to a failed exact QP of local agent
    ``n`` (global ``i``, row ``row`` of ``X_all``) of a group: count it, then
    the relaxed QP (:func:`relaxed_of_agent`), else maximum braking.
    ``certified``: the exact solver has already certified its hard rows
    infeasible (status 1). Returns the input (nu,) and its answer code (3
    relaxed, 4 braking)."""
    st = ctrl.stats
    st.qp_failures += 1
    ctrl._failed.append(n)
    # (_hmin_a: every pair's h_c, boxes' and capsules' closest points too.)
    # With VO rows hard the exact solver's certificate may rest on them,
    # which qp_conflicts does not count: then the braking rows are tested.
    if ctrl._hmin_a[n] >= 0.0 and (
            (certified and not ctrl.config.vo_hard) or certified_infeasible(
                u_ref, (hard.rows_of(n)[:2], speed.rows_of(n)[:2], inputs.rows_of(n)[:2]))):
        st.qp_conflicts += 1
    if ctrl.config.stop_on_infeasible:
        st.infeasible_stop = True
        st.infeasible_agents.append(int(i))
    u = relaxed_of_agent(ctrl.pool, u_ref, ctrl.k_u[i], ctrl.slack_w[i], n, hard, soft, speed,
                         inputs, ctrl.config.vo_hard, ctrl.exact)
    if u is not None:
        st.fallback_relaxed += 1
        return u, 3
    st.fallback_brake += 1
    return veh.brake(X_all)[row], 4


def relaxed_of_agent(pool: SolverPool, u_ref: np.ndarray, k_u: float, slack_weight: float,
                     n: int, hard, soft, speed, inputs, vo_hard: bool,
                     exact: bool = False) -> np.ndarray | None:
    """:func:`relaxed_solve` of local agent ``n`` of a group, from the
    group's row blocks (:class:`mjcbf.qp.rows.RowBlock`: braking, VO, speed,
    input set): every row but the input set is relaxed (VO rows too, if
    ``vo_hard``); ``exact`` as :func:`relaxed_solve`'s."""
    nu = u_ref.shape[0]
    E2 = _EMPTY2 if nu == 2 else np.zeros((0, nu))
    vo = soft.rows_of(n)
    gc, hc, share = hard.rows_of(n)
    gs, hs, _ = speed.rows_of(n)
    gi, hi, _ = inputs.rows_of(n)
    relax = [(gc, hc)] + ([vo[:2]] if vo_hard else []) + [(gs, hs)]
    # Rows against objects that do not brake (obstacles, passive agents) are
    # relaxed last: their slack costs FIRM times more than a controlled
    # neighbour's, which takes its own half of the pair's row.
    w = slack_weight
    firm = [np.where(share == 2.0, w, FIRM * w)]
    weights = np.concatenate(firm + [np.full(len(b[1]), w) for b in relax[1:]])
    soft_rows = (E2, _EMPTY, _EMPTY) if vo_hard else vo
    return relaxed_solve(pool, u_ref, k_u, soft_rows, relax, (gi, hi), weights, exact)


def relaxed_solve(pool: SolverPool, u_ref: np.ndarray, k_u: float,
                  soft: tuple[np.ndarray, np.ndarray, np.ndarray],
                  relax: Sequence[tuple[np.ndarray, np.ndarray]],
                  inputs: tuple[np.ndarray, np.ndarray], slack_weight: float | np.ndarray,
                  exact: bool = False) -> np.ndarray | None:
    """The relaxed QP's input (nu,), or ``None`` if PIQP fails on it too.

    With ``exact`` (``params.qp_solver = "exact"``) and 2 or 3 inputs the
    compiled exact solver answers it first: the relaxed QP is in its problem
    class (every relaxed row a soft row, the input set hard), and only a
    certified optimum is taken; an uncertain answer goes to PIQP as before.

    Args:
        pool: The controller's solvers.
        u_ref: Reference input (nu,). k_u: Tracking weight.
        soft: The agent's soft rows ``(G, h, w)`` (VO; empty if VO is hard).
        relax: Hard row blocks ``(G, h)`` to relax, in QP order.
        inputs: The input-set rows ``(G, h)`` (stay hard).
        slack_weight: Weight of each relaxed row's slack: one for all, or
            one per row of ``relax`` (concatenated).
    """
    G = np.concatenate([b[0] for b in relax], axis=0)
    h = np.concatenate([b[1] for b in relax], axis=0)
    w = np.broadcast_to(np.asarray(slack_weight, dtype=float), h.shape)
    if exact and u_ref.shape[0] in (2, 3):
        u = _relaxed_exact(u_ref, k_u, soft, (G, h, w), inputs)
        if u is not None:
            return u
    prob = qp.build(u_ref, k_u, [soft, (G, h, np.ascontiguousarray(w))], [inputs])
    sol = pool.solve(prob)
    return sol.x[:u_ref.shape[0]] if sol.ok else None


def _relaxed_exact(u_ref, k_u, soft, relaxed, inputs) -> np.ndarray | None:
    """The relaxed QP by the exact solver: its input (nu,) if certified
    optimal, else ``None``."""
    status, u = _exact_solve(u_ref, k_u, *(np.concatenate([a, b]) for a, b in zip(soft, relaxed)),
                             *inputs)
    return u if status == 0 else None


def _exact_solve(u_ref, k_u, Gs, hs, ws, A, b) -> tuple[int, np.ndarray]:
    """:func:`~mjcbf.qp.exact.solve_exact` (2 inputs) or
    :func:`~mjcbf.qp.exact3.solve_exact3` (3) on contiguous float arrays:
    ``(status, u)``."""
    f = np.ascontiguousarray
    solve = solve_exact if u_ref.shape[0] == 2 else solve_exact3
    return solve(f(u_ref, dtype=float), float(k_u), f(Gs, dtype=float), f(hs, dtype=float),
                 f(ws, dtype=float), f(A, dtype=float), f(b, dtype=float))[:2]


def certified_infeasible(u_ref: np.ndarray, blocks) -> bool:
    """Do the hard rows ``blocks`` (``(G, h)`` pairs) admit no input at all,
    by a Farkas certificate of the exact solver (:func:`mjcbf.qp.solve_exact`
    for 2 inputs, :func:`mjcbf.qp.exact3.solve_exact3` for 3; ``False`` for
    other input sizes and where it cannot tell)?"""
    nu = u_ref.shape[0]
    if nu not in (2, 3):
        return False
    A = np.concatenate([g for g, _ in blocks])
    b = np.concatenate([h for _, h in blocks])
    return _exact_solve(u_ref, 1.0, np.empty((0, nu)), _EMPTY, _EMPTY, A, b)[0] == 1
