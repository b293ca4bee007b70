"""The whole CBF-VO step of a double-integrator world in one compiled call.

Where the scene allows it (:func:`plan`), :func:`step` replaces the
controller's per-step Python (reading ``MjData``, the PD reference, the
speed rows' offsets, the fused group step of :mod:`.fused`, writing
``ctrl``) by one call of :func:`.kernel.step` in its whole mode. That
kernel runs the vehicle's own compiled pieces (:func:`mjcbf.vehicles.double_integrator.pd_law`,
:func:`mjcbf.fma.speed_offsets`) and the fused step's
(:func:`mjcbf.qp.step_kernel.group_step`) on the same values, so the
inputs, answers, statistics and ``last`` entries are those of the fused
path to the bit (tests/test_whole_step.py, and the shipped scenes' digests).

At N = 12 the Python around the kernels was over half of the step (issue
17): reading the snapshot, the reference law, the speed rows and writing
``ctrl`` cost ~15 us a step, each a few numpy calls on 12 rows.

Scope: one vehicle group of :class:`~mjcbf.vehicles.double_integrator.DoubleIntegrator`
agents (exactly that class: a subclass may change what it reads or
writes), a fused plan with every pair as a candidate (the VO rows'
sensing radius is infinite), boxes and capsules only where the fused step
finds their closest points itself (no pins, no plug-in shapes), no observation
or reference filters and no vehicle method replaced on the instance
(checked every step: a wrapper may add one). Disc
obstacles and passive agents are fine. Agents left to PIQP or the fallback
go through the same Python as in the fused path; ``ctrl`` is then written
by the controller, after them.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np

from ...vehicles.double_integrator import DoubleIntegrator
from ..base import Controller
from . import fused, kernel, rest

_METHODS = frozenset({"read_state", "point_dynamics", "reference", "input_rows",
                      "input_vertices", "write_ctrl"})
"""The vehicle methods the kernel does itself: one set on the instance (a
test's or a wrapper's patch) hands the step back to the fused path."""


class WholePlan(NamedTuple):
    """The constants of a world's whole step."""

    S: kernel.Consts    # the kernel's constants
    rest: tuple         # kernel.step's arguments after S (the fused mode's: stand-ins)
    PV: tuple           # views of S's PV: every object's positions, velocities (M, 2)
    X: np.ndarray        # (k, 4): the states the kernel reads (used within a step only)
    no_prev: np.ndarray  # (k, 2): stands in for a missing PD memory
    scratch: np.ndarray  # (nu,): the kernel's ctrl outside Controller.act
    vehicle: DoubleIntegrator
    plan: fused.Plan     # the controller's plan of its group (S was made from it)


def _call(wp: WholePlan, read, qpos, qvel, X, ctrl, goals, prev, has_prev):
    """:func:`.kernel.step` in its whole mode (the fused mode's arguments
    empty stand-ins)."""
    return kernel.step(True, read, qpos, qvel, X, ctrl, goals, prev, has_prev, wp.S, *wp.rest)


def plan(ctrl) -> WholePlan | None:
    """The whole step's constants for controller ``ctrl``, or ``None``
    where its scene is out of scope (module docstring)."""
    world = ctrl.world
    if len(world.groups) != 1 or not ctrl.use_fused or ctrl.pinning:
        return None
    g = world.groups[0]
    veh = g.vehicle
    p = ctrl._plans[0]
    if type(veh) is not DoubleIntegrator or p is None or not p.every_pair \
            or not ctrl.snapshot_points or type(ctrl).reference is not Controller.reference \
            or not isinstance(p.span, slice) or (ctrl.static.active and p.query is None):
        return None
    X = np.zeros((len(g.index), 4))   # (the double integrator's constants: any state)
    _, _, a, B = veh.point_dynamics(X)
    G_in, h_in, G_spd, _ = veh.input_rows(X, ctrl.dt)
    consts = ctrl._args.consts(0, p, a, B, veh.input_vertices(X), G_in, h_in, G_spd)
    if not consts[7]:   # (not the vehicle's frozen constants: not cached)
        return None
    smode, cut, obstacles = (2, *p.query) if p.query is not None \
        else (0, kernel.NO_CUT, kernel.NO_OBSTACLES)
    obs_pos = np.ascontiguousarray(ctrl.obs_pos, dtype=float).reshape(-1, 2)
    PV = np.zeros((2, len(g.index) + len(obs_pos), 2))
    S = kernel.make_consts(tuple(veh.compiled_io()), obs_pos, PV, cut, p.rows, p.idx, obstacles,
                           consts, p.tail)
    return WholePlan(S, kernel.whole_args(smode), (PV[0], PV[1]), np.zeros((len(g.index), 4)),
                     np.zeros((len(g.index), 2)), np.zeros(world.model.nu), veh, p)


def warm_up(ctrl, wp: WholePlan) -> float:
    """Compile (or load) :func:`.kernel.step` for ``ctrl``'s argument types by
    one call on copies (nothing of the run changes); returns the seconds."""
    t0 = time.perf_counter()
    p = wp.plan
    data = ctrl.world.data
    out = data.ctrl.copy()
    res = _call(wp, True, data.qpos.copy(), data.qvel.copy(), np.empty((len(wp.no_prev), 4)),
                out, ctrl.goal[p.span], wp.no_prev, False)[0]
    kernel.audit_write(wp.S, res[1], res[2], res[9], res[0], ctrl.ROW_TOL, rest._NO_EXEMPT, out)
    return time.perf_counter() - t0


def applies(ctrl) -> bool:
    """Does this step take :func:`step` (a plan, and no filters now)?"""
    wp = ctrl._whole
    return wp is not None and not ctrl.observation_filters and not ctrl.reference_filters \
        and vars(wp.vehicle).keys().isdisjoint(_METHODS)


def preset(ctrl, now: float, res: tuple, ref: np.ndarray, X: np.ndarray,
           seconds: float) -> None:
    """The kernel's ``(res, ref)`` on the states ``X`` (k, 4) of the step at
    ``data.time`` ``now`` [s], computed already, in ``seconds`` [s], by a
    compiled stretch that this step ended (:meth:`mjcbf.sim.stretch.Stretch.hand_over`).
    The next :func:`step`, if it acts at that time, takes them instead of
    calling the kernel again on the same state (the same call: the same
    result), and its time includes ``seconds``; any other step drops them."""
    ctrl._whole_preset = (now, res, ref, X, seconds)


def step(ctrl, data) -> list[np.ndarray]:
    """This step's inputs of the only group (k, 2), as the fused path's;
    sets ``ctrl._ctrl_written`` when the kernel wrote ``data.ctrl`` (only
    inside :meth:`~mjcbf.controllers.base.Controller.act`)."""
    pre, ctrl._whole_preset = ctrl._whole_preset, None
    if pre is not None and pre[0] == data.time and ctrl.acting:
        ctrl.carried_seconds += pre[4]
        return after(ctrl, pre[1], pre[2], pre[3], True, data.ctrl)
    wp = ctrl._whole
    snap = ctrl._snapshot
    if snap is None or snap.time != data.time:
        X, read = wp.X, True
    else:
        X, read = snap.states[0], False
        if not (X.dtype == np.float64 and X.flags.c_contiguous and X.flags.writeable):
            X, read = wp.X, True
    veh = wp.vehicle
    prev = veh.pd_memory
    has_prev = prev is not None and prev.shape == wp.no_prev.shape
    acting = ctrl.acting
    p = wp.plan
    # (ctrl is written by the kernel only inside act: compute alone has no side effect)
    out = data.ctrl if acting else wp.scratch
    res, ref = _call(wp, read, data.qpos, data.qvel, X, out, ctrl.goal[p.span],
                     prev if has_prev else wp.no_prev, has_prev)
    return after(ctrl, res, ref, X, acting, out)


def after(ctrl, res: tuple, ref: np.ndarray, X: np.ndarray, acting: bool,
          out: np.ndarray | None = None) -> list[np.ndarray]:
    """What :func:`step` does with the kernel's ``(res, ref)`` (its result
    and the reference inputs with the new PD memory, on the states ``X``):
    the PD memory, the statistics, the agents left to Python, if any
    (``acting``: inside :meth:`~mjcbf.controllers.base.Controller.act`, where
    the kernel wrote ``ctrl``, or, after the agents left to Python, the
    fused step's end writes it into ``out``, ``MjData``'s ``ctrl``). Also
    the accounting of each step of a compiled stretch
    (:mod:`mjcbf.sim.stretch`). Returns :func:`step`'s."""
    wp = ctrl._whole
    veh = wp.vehicle
    p = wp.plan
    veh.pd_memory = ref[1]
    ctrl._PV = wp.PV   # (read within this step only: by the joint QP)
    U_ref = ref[0] if p.full else ref[0][p.rows]
    if res[5] >= 0:   # (no agent left to Python: the kernel wrote ctrl if acting)
        ctrl._ctrl_written = acting
        U, hmin = rest.done(ctrl, p, U_ref, res)
    else:
        ctrl._ctrl_written = False
        ctrl._last_steps = []
        ctrl._failed = []
        U, hmin = rest.finish(ctrl, 0, veh, X, U_ref, p, res,
                               (wp.S, out) if acting and out is not None else None)
    h_stats(ctrl, hmin, hmin < 0)
    return [U]


def h_stats(ctrl, hmin: float, negative: int) -> None:
    """Count steps' smallest ``h_c`` ``hmin`` [m] (the least of them) and
    the number of them that were negative (also :mod:`mjcbf.sim.stretch`)."""
    st = ctrl.stats
    if hmin < st.min_h_c:   # (as min(st.min_h_c, hmin))
        st.min_h_c = hmin
    st.negative_h_c_steps += negative
