"""What a fused or whole step does in Python after its compiled call
(:func:`.fused.group_step`, :func:`.whole.step`): the agents it left to
Python (the certified infeasible ones' fallback, PIQP on the problems it
packed, the joint QP of failed clusters), the hard-row audit, the
statistics and the ``last`` entry.

At N = 12 with PIQP this Python was a third of the controller's time (issue
17): the row blocks are made only when a fallback or a joint QP reads them,
PIQP runs over the packed problems in one loop
(:meth:`mjcbf.qp.SolverPool.solve_packed`), and the whole step's audit and
write of ``ctrl`` are one compiled call (:func:`.kernel.audit_write`).
``plan`` below is the group's :class:`.fused.Plan`.
"""

from __future__ import annotations

import functools

import numpy as np

from ...qp import packed
from . import joint, kernel
from .step import packed_blocks, packed_step

_NO_EXEMPT = np.zeros(0, dtype=bool)


def finish(ctrl, gi, veh, X_all, U_ref, plan, res: tuple, write: tuple | None = None):
    """The rest of a fused step after its compiled call: the statistics, the
    agents left to Python (PIQP, the fallback, the joint QP, then the audit)
    and the ``last`` entry. ``res`` is
    :func:`~mjcbf.qp.step_kernel.group_step`'s result, ``U_ref`` (k, 2) the
    reference inputs it was given. ``write``: ``(S, ctrl)``, the whole
    step's :class:`~.kernel.Consts` and ``MjData``'s ``ctrl``, which the
    inputs are then written into (:func:`.kernel.audit_write`; the
    controller's ``_ctrl_written`` is set). Returns the inputs (k, 2) and
    the group's smallest ``h_c``."""
    if res[5] >= 0:   # (no agent left to Python)
        return done(ctrl, plan, U_ref, res, False)
    U, fb, ib, hmin, sizes = res[0], res[1], res[2], res[6], res[9:]
    rows, idx = plan.rows, plan.idx
    k = len(idx)
    # (unpack's block 0, without the status; _hmin_a is read by the fallback)
    ctrl._hmin_a, answer = fb[:k], ib[:k]
    # The row blocks are made only if a fallback or a joint QP reads them
    # (~5 us a step at N = 12 otherwise; the last entry makes its own).
    blocks = []

    def rows_of() -> tuple:
        if not blocks:
            blocks.extend(packed_blocks(k, fb, ib, sizes))
        return blocks

    # Agents left to Python, in the unfused order: the certified
    # infeasible ones' fallback, then PIQP for the rest.
    status = ib[k:2 * k].tolist()
    if 1 in status:
        hard, soft, speed, inputs = rows_of()
        for n in [n for n, s in enumerate(status) if s == 1]:
            U[n], answer[n] = ctrl._fail(veh, X_all, rows[n], idx[n], U_ref[n], n, hard, soft,
                                         speed, inputs, True)
    _piqp_rest(ctrl, veh, X_all, rows, idx, U_ref, U, answer, rows_of,
               *packed.problems_of(fb, ib, k, *sizes))
    joint_set = None
    if ctrl._failed:
        hard, _, speed, inputs = rows_of()
        joint_set = joint.resolve_group(ctrl, gi, veh, X_all, rows, idx, U, answer, hard, speed,
                                        inputs)
    exempt = _NO_EXEMPT if joint_set is None else joint_set
    if write is None:
        viols = packed.audit(fb, ib, k, sizes[0], U, ctrl.ROW_TOL, exempt)
    else:
        viols = kernel.audit_write(write[0], fb, ib, sizes[0], U, ctrl.ROW_TOL, exempt, write[1])
        ctrl._ctrl_written = True
    count(ctrl, res[3], res[4], viols, res[7], res[8])
    # (U and answer are final: packed_step's GroupStep, made when first read, holds them)
    ctrl._last_steps.append(functools.partial(packed_step, idx, U_ref, U, fb, ib, sizes))
    return U, hmin


def done(ctrl, plan, U_ref: np.ndarray, res: tuple, only: bool = True):
    """:func:`finish` of a step that left no agent to Python (``res[5] >= 0``):
    the statistics and a ``last`` entry made when first read, which replaces
    ``ctrl._last_steps`` with ``only`` (the whole step's one group), else is
    appended. Returns the inputs (k, 2) and the smallest ``h_c``."""
    count(ctrl, res[3], res[4], res[5], res[7], res[8])
    entry = functools.partial(packed_step, plan.idx, U_ref, res[0], res[1], res[2], res[9:])
    if only:
        ctrl._last_steps = [entry]
    else:
        ctrl._last_steps.append(entry)
    return res[0], res[6]


def count(ctrl, closed: int, exact: int, viols: int, pairs: int, queries: int) -> None:
    """Add the counts of a step (or several: :mod:`mjcbf.sim.stretch`) to
    the controller's: agents answered by a shortcut, certified exact answers,
    agents violating a hard row, candidate pairs and closest-point queries
    (results 3, 4, 5 and 7, 8 of the compiled step)."""
    if queries:
        ctrl.static.queries += queries
    ctrl.pairs_considered += pairs
    ctrl.closed_form_solves += closed
    st = ctrl.stats
    st.exact_solves += exact
    st.hard_row_violations += viols


def _piqp_rest(ctrl, veh, X_all, rows, idx, U_ref, U, answer, rows_of, qb, qi) -> None:
    """PIQP (then the fallback if it fails) for every agent the compiled step
    packed a problem for (``answer`` -1, not certified infeasible: the
    arrays the controller's unfused step builds, so the same solves);
    ``rows_of()`` gives the group's hard, soft, speed and input-set row
    blocks for the fallback. ``U`` and ``answer`` are updated in place."""

    def fail(n: int):
        hard, soft, speed, inputs = rows_of()
        return ctrl._fail(veh, X_all, rows[n], idx[n], U_ref[n], n, hard, soft, speed, inputs)

    solved = ctrl.pool.solve_packed(qb, qi, U, answer, 2, ctrl.stats.solve_seconds, fail)
    if solved >= 0:
        ctrl.stats.qp_solves += solved
        return
    # (solve_arrays is intercepted: through it, one problem at a time)
    todo = (answer < 0).nonzero()[0].tolist()
    if todo:
        ctrl._solve_qps(veh, X_all, rows, idx, U_ref, U, answer, tuple(rows_of()), todo,
                        functools.partial(packed.packed_problem, qb, qi))
