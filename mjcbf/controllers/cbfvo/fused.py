"""The CBF-VO step of a vehicle group in one compiled call, where the group allows it.

:func:`mjcbf.qp.step_kernel.group_step` (compiled inside
:func:`.kernel.step`, the fused mode) does a group's candidate pairs (all
pairs, when the query radius is infinite), rows, ``u_ref`` checks,
slack-eliminated shortcut, exact solver (``params.qp_solver = "exact"``) and
hard-row audit in one call, with the compiled functions the unfused path
(:meth:`.controller.CbfVoController._group`) calls one by one: the same
floating-point operations in the same order, so the same inputs, answers and
statistics. Only the agents that need PIQP or the fallback go through the
controller's Python path, with the same row blocks.

The Python around the call is kept to a few microseconds a step (issue 17):
constants of a group are built once (:class:`Plan`, and :meth:`Args.consts`
while the vehicle returns the same frozen arrays), the closest points of
boxes and capsules are found inside the compiled call, and the row blocks of
:attr:`~.controller.CbfVoController.last` are views of the packed results,
made when first read (:class:`mjcbf.qp.rows.LazyRowBlock`).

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
from . import neighbours as nb_mod
from . import kernel, rest
from . import static as static_mod
from .step import GroupInputs

_EMPTY = np.empty(0)
_EMPTY_I = np.empty(0, dtype=np.int64)
_EMPTY2 = np.empty((0, 2))
_EMPTY22 = np.empty((0, 0))


class Plan(NamedTuple):
    """A fused group's constants (per controlled agent (k,) unless noted)."""

    rows: np.ndarray
    idx: np.ndarray
    gidx: np.ndarray
    every_pair: bool            # the query radius is always infinite
    full: bool                  # every agent of the group is controlled (rows = 0..k-1)
    span: slice | np.ndarray    # the group's rows of the goals and of the snapshot's P, V
                                # (Group.span: a slice where they are a run)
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
    tail: tuple                 # group_step's last arguments (per object, per agent, flags)
    query: tuple | None         # the compiled step finds the closest points (_query)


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
        # (So have the discs' pairs with cars of the shared barrier: share 0.)
        if len(rows) == 0 or not eligible(ctrl, g.vehicle) or ctrl.modes[gi] == "bicycle" \
                or not ctrl.group_objects[gi][0].all():
            out.append(None)
            continue
        idx = g.index[rows]
        C = np.ascontiguousarray
        sampled = ctrl.modes[gi] == "sampled"
        per_agent = [C(a[idx], dtype=float) for a in (ctrl.u_max, ctrl.alpha_c, ctrl.alpha_vo,
                                                      ctrl.horizon, ctrl.sensing, ctrl.k_vo,
                                                      ctrl.k_u)]
        # (use_vo, with_guard, sampled, stopping)
        flags = (cfg.use_vo and bool(ctrl.k_vo[idx].max() > 0 or cfg.vo_hard),
                 bool(ctrl.use_guard[idx].any()) and not sampled, sampled,
                 ctrl.modes[gi] == "stopping")
        share, cap = ctrl.group_objects[gi]
        tail = (ctrl.R, ctrl.R_guard, share, ctrl.use_guard, cap, *per_agent,
                cfg.use_brake, flags[1], flags[0], *flags[2:], cfg.vo_all_pairs, ctrl.exact,
                ctrl.dt, ctrl.ROW_TOL)
        out.append(Plan(
            C(rows, dtype=np.int64), C(idx, dtype=np.int64), g.index, always_infinite(ctrl, idx),
            len(rows) == len(g.index), g.span, np.empty((len(g.index), 0, 2)),
            np.full(len(idx), np.inf), *per_agent, *flags, tail, _query(ctrl, idx)))
    return out


def _query(ctrl, idx: np.ndarray) -> tuple | None:
    """The closest-point query of boxes and capsules as the compiled step runs
    it (:meth:`.static.StaticRows.compiled_query`), or ``None`` (no such
    obstacle, a plug-in shape, or pins: they need the points first). (A fused
    group is never a bicycle group, the one case where the cut-off of
    ``StaticRows`` does more.)"""
    if ctrl.pinning and ctrl.config.use_brake:
        return None
    return ctrl.static.compiled_query(idx)


def prepare(ctrl, gi: int, veh, X_all: np.ndarray, plan: Plan) -> GroupInputs:
    """What the unfused ``_prepare`` computes that the fused step needs: the
    reference inputs, and with boxes or capsules the closest points and the
    pins' ``static_h`` (in the same order of calls)."""
    # (A slice of the goals is a view: reference laws and filters only read them.)
    U_ref = ctrl.reference(gi, X_all, ctrl.goal[plan.span], ctrl.dt)
    if not plan.full:
        U_ref = U_ref[plan.rows]
    if not ctrl.static.active:
        return GroupInputs(plan.idx, None, None, None, None, None, U_ref, None, plan.inf)
    idx = plan.idx
    p, v, a, B = veh.point_dynamics(X_all)
    if plan.full:   # (contiguous copies; group_step takes these dynamics as they are)
        p_i, v_i = _points(ctrl, plan, p, v)
    else:
        p_i, v_i, a, B = p[plan.rows], v[plan.rows], None, None
    if plan.query is not None:   # (group_step's kernel finds the closest points)
        return GroupInputs(idx, p_i, v_i, a, B, None, U_ref, None, plan.inf)
    static = ctrl.static.closest(idx, p_i, v_i)
    static_h = ctrl.static.barrier_min(static, idx, v_i) if ctrl.pinning \
        and ctrl.config.use_brake else plan.inf
    return GroupInputs(idx, p_i, v_i, a, B, None, U_ref, static, static_h)


class Args:
    """Arrays as the compiled step takes them: C-contiguous, writable float64.

    Read-only arrays that own their data (vehicles' frozen constants) cannot
    change, so their writable copy is kept and reused while the vehicle
    returns the same object; so are the step's constants built from them
    (:meth:`consts`).
    """

    def __init__(self):
        self._copies: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._consts: dict[int, tuple[tuple, tuple]] = {}
        self._best: dict[int, tuple[tuple, tuple]] = {}
        self._step: dict[int, tuple[tuple, kernel.Consts]] = {}

    def step_consts(self, gi: int, plan: Plan, obstacles: tuple, consts: tuple) -> kernel.Consts:
        """The kernel's :class:`~.kernel.Consts` of group ``gi``'s fused
        step: made again only when ``obstacles`` or ``consts`` is another
        tuple than the last step's (:meth:`consts` returns the same one while
        the vehicle's arrays are frozen)."""
        hit = self._step.get(gi)
        if hit is not None and hit[0][0] is obstacles and hit[0][1] is consts:
            return hit[1]
        S = kernel.fused_consts(plan.rows, plan.idx, obstacles, consts, plan.tail)
        self._step[gi] = ((obstacles, consts), S)
        return S

    def polygon(self, gi: int, rows: np.ndarray, G_spd: np.ndarray,
                verts: np.ndarray) -> tuple[np.ndarray, bool]:
        """For the unfused path (the fused step has :meth:`consts`): the
        controlled ``rows``' speed rows' :func:`mjcbf.qp.rows.polygon_best`
        over their input polygons (the part of ``polygon_keep`` that does not
        depend on the state), and whether all those polygons are one; computed
        once while group ``gi``'s vehicle returns the same frozen ``G_spd``
        and ``verts``."""
        hit = self._best.get(gi)
        if hit is not None and hit[0][0] is G_spd and hit[0][1] is verts:
            return hit[1]
        C = np.ascontiguousarray
        uniform, best = step_kernel.polygon_consts(C(verts[rows], dtype=float), True,
                                                   C(G_spd[rows], dtype=float))
        out = (best, bool(uniform))
        if _frozen(G_spd) and _frozen(verts):
            self._best[gi] = ((G_spd, verts), out)
        return out

    def __call__(self, x: np.ndarray) -> np.ndarray:
        fl = x.flags
        if fl.writeable:
            if fl.c_contiguous and x.dtype == np.float64:
                return x
            return np.ascontiguousarray(x, dtype=np.float64)   # (a copy: writable)
        if fl.owndata:
            hit = self._copies.get(id(x))
            if hit is not None and hit[0] is x:
                return hit[1]
            y = np.array(x, dtype=np.float64, order="C")
            if len(self._copies) > 64:   # (a vehicle returning new constants each step)
                self._copies.clear()
            self._copies[id(x)] = (x, y)
            return y
        return np.array(x, dtype=np.float64, order="C")

    def consts(self, gi: int, plan: Plan, a, B, verts, G_in, h_in, G_spd) -> tuple:
        """:func:`mjcbf.qp.step_kernel.group_step`'s arguments from ``a`` to
        ``uniform`` for group ``gi``: the vehicle's arrays converted, and while
        it returns the same frozen ``a``, ``B``, ``verts``, ``G_in``, ``h_in``,
        ``G_spd`` (the double integrator's are state-independent) the same
        tuple, with the speed rows' :func:`~mjcbf.qp.step_kernel.polygon_consts`
        computed once; else a new tuple every step (the kernel computes those)."""
        hit = self._consts.get(gi)
        if hit is not None:
            key = hit[0]
            if key[0] is a and key[1] is B and key[2] is verts and key[3] is G_in \
                    and key[4] is h_in and key[5] is G_spd:
                return hit[1]
        have = verts is not None
        out = (self(a), self(B), self(verts) if have else plan.no_verts, have, self(G_in),
               self(h_in), self(G_spd))
        key = (a, B, verts, G_in, h_in, G_spd)
        if not all(x is None or _frozen(x) for x in key):
            return out + (False, _EMPTY22, False)
        rows = plan.rows
        uniform, best = step_kernel.polygon_consts(
            np.ascontiguousarray(out[2][rows]), have, np.ascontiguousarray(out[6][rows]))
        self._consts[gi] = (key, out + (True, best, uniform))
        return self._consts[gi][1]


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
        return kernel.NO_CLOSEST
    c_ = np.ascontiguousarray
    return (c_(static.n, dtype=np.int64), c_(static.p, dtype=float),
            c_(static.kappa, dtype=float))


def _points(ctrl, plan: Plan, p: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The group's reference points and velocities ``p``, ``v`` (k, 2) as
    C-contiguous float64: the snapshot's rows of the group where they are its
    copies of the same values (World.snapshot; not with observation filters
    or a subclass's own observe), else copies."""
    if isinstance(plan.span, slice) and ctrl.snapshot_points and not ctrl.observation_filters:
        P, V = ctrl._PV
        return P[plan.span], V[plan.span]
    return ctrl._args(p), ctrl._args(v)


def group_step(ctrl, gi, veh, X_all, pr, plan: Plan, allP, allV, pin):
    """One fused group's inputs (k, 2) and smallest ``h_c`` (the unfused
    ``_group``'s results, answers, statistics and ``last`` entry)."""
    arg = ctrl._args
    rows, idx = plan.rows, plan.idx
    k = len(idx)
    U_ref = np.ascontiguousarray(pr.U_ref, dtype=float)
    if pr.a is None:
        p, v, a, B = veh.point_dynamics(X_all)
        p, v = _points(ctrl, plan, p, v)
    else:   # (prepare's, of the whole group: every agent is controlled)
        p, v, a, B = pr.p_i, pr.v_i, pr.a, pr.B
    verts = veh.input_vertices(X_all)
    G_in, h_in, G_spd, h_spd = veh.input_rows(X_all, ctrl.dt)
    consts = arg.consts(gi, plan, a, B, verts, G_in, h_in, G_spd)
    mode, radius, src, dst = step_kernel.EVERY, math.inf, _EMPTY_I, _EMPTY_I
    if not plan.every_pair:
        nb = ctrl.neighbours
        # (a, B, verts are read only for accel, which is given, or without vertices.)
        radius = nb.query_radius(idx, v[rows], a, B, verts, ctrl.modes[gi],
                                 _accel(ctrl, gi, a, B, verts, rows))
        # As Neighbours.pairs: every pair, a dense distance matrix, or the grid's edges.
        if not math.isfinite(radius):
            mode = step_kernel.EVERY
        elif k * nb.M <= nb_mod.DENSE_PAIRS:
            mode = step_kernel.DENSE
        else:
            mode = step_kernel.EDGES
            src, dst = nb.tree_edges(allP, radius)
    static = pr.static
    if plan.query is not None:   # (in the kernel, as StaticRows.closest would)
        smode, obstacles = 2, plan.query[1]
        distmax = static_mod.cutoff(idx, pr.v_i, *plan.query[0])
    else:
        smode, distmax, obstacles = (0 if static is None else 1), _EMPTY, kernel.NO_OBSTACLES
    res = kernel.step(False, *kernel.NO_STATE, arg.step_consts(gi, plan, obstacles, consts),
                      mode, radius, src, dst, smode, *_static_args(static), distmax, allP,
                      allV, p, v, U_ref, arg(h_spd), pin)[0]
    return rest.finish(ctrl, gi, veh, X_all, pr.U_ref, plan, res)
