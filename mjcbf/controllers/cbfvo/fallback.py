"""What the CBF-VO controller does when PIQP does not report the exact QP solved.

1. The **relaxed QP**: the same problem with every row but the input set
   (braking, guard, speed, and VO rows if they are hard) given a slack of
   weight ``params.hard_slack_weight``. It is always feasible (``u = 0`` is
   admissible), so it fails only numerically.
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
from ...qp.solver import SolverPool


def relaxed_solve(pool: SolverPool, u_ref: np.ndarray, k_u: float,
                  soft: tuple[np.ndarray, np.ndarray, np.ndarray],
                  relax: Sequence[tuple[np.ndarray, np.ndarray]],
                  inputs: tuple[np.ndarray, np.ndarray], slack_weight: float
                  ) -> np.ndarray | None:
    """The relaxed QP's input (nu,), or ``None`` if PIQP fails on it too.

    Args:
        pool: The controller's solvers.
        u_ref: Reference input (nu,). k_u: Tracking weight.
        soft: The agent's soft rows ``(G, h, w)`` (VO; empty if VO is hard).
        relax: Hard row blocks ``(G, h)`` to relax, in QP order.
        inputs: The input-set rows ``(G, h)`` (stay hard).
        slack_weight: Weight of each relaxed row's slack.
    """
    G = np.concatenate([b[0] for b in relax], axis=0)
    h = np.concatenate([b[1] for b in relax], axis=0)
    prob = qp.build(u_ref, k_u, [soft, (G, h, np.full(len(h), slack_weight))], [inputs])
    sol = pool.solve(prob)
    return sol.x[:u_ref.shape[0]] if sol.ok else None
