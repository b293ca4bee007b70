"""The CBF-VO step of a vehicle group in one compiled call, where the group allows it.

:func:`mjcbf.qp.step_kernel.group_step` does a group's candidate pairs (all
pairs, when the query radius is infinite), rows, ``u_ref`` checks,
slack-eliminated shortcut, exact solver (``params.qp_solver = "exact"``) and
hard-row audit in one call, with the compiled functions the unfused path
(:meth:`.controller.CbfVoController._group`) calls one by one: the same
floating-point operations in the same order, so the same inputs, answers and
statistics. Only the agents that need PIQP or the fallback go through the
controller's Python path, with the same row blocks.

A group is fused (:func:`eligible`) when its vehicle has two inputs in a
planar world and the VO rows are soft (every braking row kind, passive
agents, disc obstacles, boxes and capsules, pins are fine).
``CbfVoController.use_fused = False`` forces the unfused path (tests).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ...qp import step_kernel
from ...qp.rows import RowBlock
from . import neighbours as nb_mod
from .step import GroupInputs, GroupStep

_EMPTY = np.empty(0)
_EMPTY_I = np.empty(0, dtype=np.int64)
_EMPTY2 = np.empty((0, 2))


class Plan(NamedTuple):
    """A fused group's constants (per controlled agent (k,) unless noted)."""

    rows: np.ndarray
    idx: np.ndarray
    gidx: np.ndarray
    every_pair: bool            # the query radius is always infinite
    no_verts: np.ndarray        # (k_all, 0, 2): stands in for missing vertices
    inf: np.ndarray             # (k,) inf: static_h (no boxes or capsules)
    u_max: np.ndarray
    alpha_c: np.ndarray
    alpha_vo: np.ndarray
    horizon: np.ndarray
    sensing: np.ndarray
    k_vo: np.ndarray
    k_u: np.ndarray
    use_vo: bool
    with_guard: bool
    sampled: bool
    stopping: bool


def eligible(ctrl, veh) -> bool:
    """Can the group of vehicle ``veh`` take the fused step?"""
    return ctrl.world.dim == 2 and veh.nu == 2 and not ctrl.config.vo_hard


def always_infinite(ctrl, idx: np.ndarray) -> bool:
    """Is the candidate-pair radius of agents ``idx`` infinite whatever the
    state (VO rows with an infinite sensing radius: every pair)?"""
    return ctrl.config.use_vo and not math.isfinite(float(ctrl.sensing[idx].max()))


def plans(ctrl) -> list[Plan | None]:
    """One :class:`Plan` per group of ``ctrl``'s world (``None``: unfused)."""
    out: list[Plan | None] = []
    cfg = ctrl.config
    for gi, (g, rows) in enumerate(zip(ctrl.world.groups, ctrl._ctrl_rows)):
        # (The bicycle's sampled row has its own builder: the unfused path.)
        if len(rows) == 0 or not eligible(ctrl, g.vehicle) or ctrl.modes[gi] == "bicycle":
            out.append(None)
            continue
        idx = g.index[rows]
        C = np.ascontiguousarray
        sampled = ctrl.modes[gi] == "sampled"
        out.append(Plan(
            C(rows, dtype=np.int64), C(idx, dtype=np.int64), g.index, always_infinite(ctrl, idx),
            np.empty((len(g.index), 0, 2)), np.full(len(idx), np.inf),
            *(C(a[idx], dtype=float) for a in (ctrl.u_max, ctrl.alpha_c, ctrl.alpha_vo,
                                                ctrl.horizon, ctrl.sensing, ctrl.k_vo,
                                                ctrl.k_u)),
            cfg.use_vo and bool(ctrl.k_vo[idx].max() > 0 or cfg.vo_hard),
            bool(ctrl.use_guard[idx].any()) and not sampled, sampled,
            ctrl.modes[gi] == "stopping"))
    return out


def prepare(ctrl, gi: int, veh, X_all: np.ndarray, plan: Plan) -> GroupInputs:
    """What the unfused ``_prepare`` computes that the fused step needs: the
    reference inputs, and with boxes or capsules the closest points and the
    pins' ``static_h`` (in the same order of calls)."""
    U_ref = ctrl.reference(gi, X_all, ctrl.goal[plan.gidx], ctrl.dt)[plan.rows]
    if not ctrl.static.active:
        return GroupInputs(plan.idx, None, None, None, None, None, U_ref, None, plan.inf)
    idx = plan.idx
    p, v, _, _ = veh.point_dynamics(X_all)
    p_i, v_i = p[plan.rows], v[plan.rows]
    static = ctrl.static.closest(idx, p_i, v_i)
    static_h = ctrl.static.barrier_min(static, idx, v_i) if ctrl.pinning \
        and ctrl.config.use_brake else plan.inf
    return GroupInputs(idx, p_i, v_i, None, None, None, U_ref, static, static_h)


class Args:
    """Arrays as the compiled step takes them: C-contiguous, writable float64.

    Read-only arrays that own their data (vehicles' frozen constants) cannot
    change, so their writable copy is kept and reused while the vehicle
    returns the same object.
    """

    def __init__(self):
        self._copies: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def __call__(self, x: np.ndarray) -> np.ndarray:
        fl = x.flags
        if fl.writeable and fl.c_contiguous and x.dtype == np.float64:
            return x
        if not fl.writeable and fl.owndata:
            hit = self._copies.get(id(x))
            if hit is not None and hit[0] is x:
                return hit[1]
            y = np.array(x, dtype=np.float64, order="C")
            if len(self._copies) > 64:   # (a vehicle returning new constants each step)
                self._copies.clear()
            self._copies[id(x)] = (x, y)
            return y
        return np.array(x, dtype=np.float64, order="C")


def _frozen(x) -> bool:
    """Is ``x`` an array that cannot change (read-only, owns its data)?"""
    return isinstance(x, np.ndarray) and not x.flags.writeable and x.flags.owndata


def _accel(ctrl, gi, a, B, verts, rows) -> float | None:
    """:func:`.neighbours.input_accel` of the controlled agents, computed once
    while the vehicle returns the same frozen ``a``, ``B``, ``verts`` (the
    batched matmul costs ~0.5 us per agent); ``None`` without vertices."""
    if verts is None:
        return None
    key = (a, B, verts)
    hit = ctrl._accel.get(gi)
    if hit is not None and all(x is y for x, y in zip(hit[0], key)):
        return hit[1]
    accel = nb_mod.input_accel(a[rows], B[rows], verts[rows])
    if all(_frozen(x) for x in key):
        ctrl._accel[gi] = (key, accel)
    return accel


def _static_args(static) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closest points ``(n, rel, kappa)`` for the kernel (empty without)."""
    if static is None:
        return _EMPTY_I, _EMPTY2, _EMPTY
    c_ = np.ascontiguousarray
    return (c_(static.n, dtype=np.int64), c_(static.p, dtype=float),
            c_(static.kappa, dtype=float))


def group_step(ctrl, gi, veh, X_all, pr, plan: Plan, allP, allV, pin):
    """One fused group's inputs (k, 2) and smallest ``h_c`` (the unfused
    ``_group``'s results, answers, statistics and ``last`` entry)."""
    st = ctrl.stats
    arg = ctrl._args
    rows, idx = plan.rows, plan.idx
    k = len(idx)
    U_ref = np.ascontiguousarray(pr.U_ref, dtype=float)
    p, v, a, B = veh.point_dynamics(X_all)
    verts = veh.input_vertices(X_all)
    G_in, h_in, G_spd, h_spd = veh.input_rows(X_all, ctrl.dt)
    mode, radius, src, dst = step_kernel.EVERY, math.inf, _EMPTY_I, _EMPTY_I
    if not plan.every_pair:
        nb = ctrl.neighbours
        # (a, B, verts are read only for accel, which is given, or without vertices.)
        radius = nb.query_radius(idx, v[rows], a, B, verts, ctrl.modes[gi],
                                 _accel(ctrl, gi, a, B, verts, rows))
        # As Neighbours.pairs: every pair, a dense distance matrix, or the k-d tree.
        if not math.isfinite(radius):
            mode = step_kernel.EVERY
        elif k * nb.M <= nb_mod.DENSE_PAIRS:
            mode = step_kernel.DENSE
        else:
            mode = step_kernel.EDGES
            src, dst = nb.tree_edges(allP, radius)
    cfg = ctrl.config
    static = pr.static
    (U, answer, status, closed, n_exact, viols, hmin, hmin_a, n_pairs, Gc, bc, nc, sc, Gv, bv,
     nv, wv, Gs, hs, ns, Gi, hi, ni, jc) = step_kernel.group_step(
        rows, idx, mode, radius, src, dst, static is not None, *_static_args(static), allP,
        allV, arg(p), arg(v), arg(a), arg(B),
        U_ref, plan.no_verts if verts is None else arg(verts), verts is not None, arg(G_in),
        arg(h_in), arg(G_spd), arg(h_spd), ctrl.R, ctrl.R_guard, ctrl.guard_share,
        ctrl.use_guard, ctrl.cap, pin, plan.u_max, plan.alpha_c, plan.alpha_vo, plan.horizon,
        plan.sensing, plan.k_vo, plan.k_u, cfg.use_brake, plan.with_guard, plan.use_vo,
        plan.sampled, plan.stopping, cfg.vo_all_pairs, ctrl.exact, ctrl.dt, ctrl.ROW_TOL)
    ctrl.pairs_considered += n_pairs
    ctrl._hmin_a = hmin_a
    hard = RowBlock(Gc, bc, nc, k, sc, jc)
    soft = RowBlock(Gv, bv, nv, k, wv)
    speed = RowBlock(Gs, hs, ns, k)
    inputs = RowBlock(Gi, hi, ni, k)
    st.exact_solves += n_exact
    if viols < 0:
        # Agents left to Python, in the unfused order: the certified
        # infeasible ones' fallback, then PIQP for the rest.
        for n in np.nonzero(status == 1)[0].tolist():
            U[n], answer[n] = ctrl._fail(veh, X_all, rows[n], idx[n], U_ref[n], n, hard, soft,
                                         speed, inputs)
        ctrl._solve_rest(veh, X_all, rows, idx, U_ref, U, answer, hard, soft, speed, inputs)
        viols = ctrl._audit(gi, veh, X_all, rows, idx, U, answer, hard, speed, inputs)
    ctrl.closed_form_solves += closed
    st.hard_row_violations += viols
    ctrl.last.append(GroupStep(idx, pr.U_ref, U, soft, hard, speed, inputs, answer))
    return U, hmin
