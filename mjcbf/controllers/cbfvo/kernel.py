"""The one compiled kernel of the controller's fused and whole steps (numba).

:func:`step` runs :func:`mjcbf.qp.step_kernel.group_step` (inlined) for one
vehicle group. The fused step (:mod:`.fused`) passes it the group's points,
reference inputs and speed-row offsets (``whole = False``); the whole step
(:mod:`.whole`) has it read ``MjData``, run the double integrator's PD law
and speed rows, the static cut-off and write ``ctrl`` as well
(``whole = True``), from the same code as before the two shared a kernel:
the same floating-point operations in the same order.

Why a :class:`Consts` argument: what does not change between a plan's steps
(the vehicle's I/O addresses, the cut-off's and the obstacles' arrays, the
group's rows and constants: 57 arrays and scalars) is one structure, made
once per plan. numba types and unboxes every leaf of a tuple argument on
every call: an empty kernel with the signature of one argument per value
took 5.7 us a call, one with this signature 2.8 us (both timed on this
project's 2-core test machine; a whole circle12 step is about 60 us).

Why one kernel: numba compiles a kernel with every kernel it calls linked in
and optimised again. A whole step calling a separately compiled group step
optimised all of the group step a second time in a cold compile (about a
fifth of a cold circle12 set-up, ``scripts/compile_time.py`` run before and
after on one machine). Both modes take the same argument types, so
one compiled signature serves both paths; each mode's unused arguments are
the empty stand-ins below.
"""

from __future__ import annotations

import math
import time

import numba
import numpy as np
from numba.core import types
from numba.experimental import structref

from ...fma import speed_offsets
from ...qp import jitcache, step_kernel
from ...qp.packed import audit
from ...qp.step_kernel import EVERY, _take2, group_step
from ...vehicles.double_integrator import pd_law
from .static import cutoff


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


_E = np.empty(0)
_E_I = np.empty(0, dtype=np.int64)
_E2 = np.empty((0, 2))
NO_IO = (np.empty((0, 2), dtype=np.int64), np.empty((0, 2), dtype=np.int64),
         np.empty((0, 2), dtype=np.int64), _E, _E, _E, _E, _readonly(np.empty((0, 0))),
         _E2)
"""Stands in for :class:`~mjcbf.vehicles.double_integrator.CompiledIO` in the
fused mode (its types: ``h_spd0`` is the vehicle's read-only array)."""
NO_CUT = (np.zeros(0, dtype=np.bool_), *(np.empty(0) for _ in range(6)), 0.0)
NO_OBSTACLES = (_E, _E_I, _E2, np.empty((0, 2, 2)), _E2, _E)
"""Stand-ins of the cut-off's arguments and the packed obstacles without boxes
or capsules (the types of :meth:`.static.StaticRows.compiled_query`'s)."""
NO_STATE = (False, _E, _E, np.empty((0, 4)), _E, _E2, _E2, False)
"""The whole mode's arguments ``read .. has_prev`` in the fused mode."""
EVERY_PAIR = (EVERY, math.inf, _E_I, _E_I)
"""The candidate-pair arguments of the whole mode (every pair)."""
NO_CLOSEST = (_E_I, _E2, _E)
"""Closest points ``(n_s, rel_s, kappa_s)`` where none are given."""


def whole_args(smode: int) -> tuple:
    """:func:`step`'s arguments after ``S`` in the whole mode, ``pair_mode ..
    pin``: every pair, static mode ``smode``, and empty stand-ins for what
    the kernel computes itself."""
    return (*EVERY_PAIR, smode, *NO_CLOSEST, _E, *(_E2,) * 6, _E)

_NO_PV = np.empty((2, 0, 2))
FIELDS = ("io", "obs_pos", "PV", "cut", "rows", "idx", "obstacles", "consts", "tail")


@structref.register
class ConstsType(types.StructRef):
    """numba's type of :class:`Consts` (its fields' types)."""

    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(t)) for name, t in fields)


class Consts(structref.StructRefProxy):
    """:func:`step`'s arguments that are constant over a plan's steps
    (:data:`FIELDS`; make one with :func:`make_consts`).

    Fields:
        io: :class:`~mjcbf.vehicles.double_integrator.CompiledIO`'s fields
            (the whole mode; else :data:`NO_IO`).
        obs_pos: Disc obstacles' centres (n_obs, 2) [m] (the whole mode).
        PV: The whole mode's output (2, M, 2): every object's position [m]
            and velocity [m/s] (agents, then disc obstacles), written by each
            step (the fused mode's is (2, 0, 2)).
        cut: The cut-off's arguments (the whole mode with ``smode`` 2; else
            :data:`NO_CUT`).
        rows, idx, obstacles, consts, tail: As
            :func:`mjcbf.qp.step_kernel.group_step` takes them.

    The arrays are held, not copied: an array changed in place (a
    controller's parameter array) is seen by the next step, as when they were
    passed one by one. The fields are read in compiled code only (the
    proxy defines no Python attributes for them).
    """


structref.define_proxy(Consts, ConstsType, list(FIELDS))


@numba.njit(cache=True)
def make_consts(io, obs_pos, PV, cut, rows, idx, obstacles, consts, tail):
    """A :class:`Consts` of these fields (compiled and cached: the proxy's
    own constructor compiles anew in every process)."""
    return Consts(io, obs_pos, PV, cut, rows, idx, obstacles, consts, tail)


def fused_consts(rows, idx, obstacles, consts, tail) -> Consts:
    """The :class:`Consts` of a fused-mode call (the whole mode's fields
    their stand-ins)."""
    return make_consts(NO_IO, _E2, _NO_PV, NO_CUT, rows, idx, obstacles, consts, tail)


@numba.njit(cache=True)
def step(whole, read, qpos, qvel, X, ctrl, goals, prev, has_prev, S, pair_mode, radius,
         src, dst, smode, n_s, rel_s, kappa_s, distmax, P_all, V_all, p, v, U_ref, h_spd,
         pin):
    """One step of a planar vehicle group.

    Args:
        whole: The whole step's mode (else the fused step's: ``read ..
            has_prev`` are :data:`NO_STATE`, ``S`` is :func:`fused_consts`'s,
            and ``P_all .. h_spd``, ``distmax`` are given).
        read: Fill ``X`` (k_all, 4) from ``qpos``, ``qvel`` (else ``X`` is
            the state already read).
        qpos, qvel, ctrl: ``MjData``'s arrays (``ctrl`` is written when no
            agent is left to Python: ``result[5] >= 0``).
        goals: The group's goals (k_all, 2) [m]. prev, has_prev: The PD
            law's memory (k_all, 2) [m], if it has one.
        S: The plan's :class:`Consts`; with ``smode`` 2 in the whole mode,
            ``S.cut`` are the cut-off's arguments :func:`.static.cutoff`
            ``(idx, v, *cut)``.
        pair_mode .. pin: As :func:`mjcbf.qp.step_kernel.group_step` takes
            them; in the whole mode ``pair_mode .. dst`` are
            :data:`EVERY_PAIR`, ``n_s .. kappa_s`` empty, and ``distmax``,
            ``P_all .. h_spd`` empty stand-ins: computed here.

    Returns:
        ``(result, ref)``: ``group_step``'s result; in the whole mode the
        reference inputs and the new PD memory (2, k_all, 2) (and ``S.PV``
        written), in the fused mode (2, 0, 2).
    """
    io, obs_pos, PV, cut, rows, idx, obstacles, consts, tail = (
        S.io, S.obs_pos, S.PV, S.cut, S.rows, S.idx, S.obstacles, S.consts, S.tail)
    if whole:
        qadr, vadr, cadr, p_gain, d_gain, v_pref, u_max, h0, normals = io
        k_all = X.shape[0]
        if read:
            for n in range(k_all):
                X[n, 0] = qpos[qadr[n, 0]]
                X[n, 1] = qpos[qadr[n, 1]]
                X[n, 2] = qvel[vadr[n, 0]]
                X[n, 3] = qvel[vadr[n, 1]]
        P_all = PV[0]
        V_all = PV[1]
        p = np.empty((k_all, 2))
        v = np.empty((k_all, 2))
        for n in range(k_all):
            for c in range(2):
                p[n, c] = X[n, c]
                v[n, c] = X[n, 2 + c]
                P_all[n, c] = p[n, c]
                V_all[n, c] = v[n, c]
        for o in range(obs_pos.shape[0]):
            P_all[k_all + o, 0] = obs_pos[o, 0]
            P_all[k_all + o, 1] = obs_pos[o, 1]
        if not has_prev:   # (the first error: no derivative kick, as DoubleIntegrator.reference)
            prev = np.empty((k_all, 2))
            for n in range(k_all):
                prev[n, 0] = goals[n, 0] - X[n, 0]
                prev[n, 1] = goals[n, 1] - X[n, 1]
        ref = pd_law(X, goals, prev, p_gain, d_gain, v_pref, u_max, tail[19])
        U_ref = _take2(ref[0], rows)
        h_spd = speed_offsets(h0, v, normals)
        if smode == 2:
            distmax = cutoff(idx, _take2(v, rows), cut[0], cut[1], cut[2], cut[3], cut[4],
                             cut[5], cut[6], cut[7])
    else:
        ref = np.empty((2, 0, 2))
    res = group_step(rows, idx, pair_mode, radius, src, dst, smode, n_s, rel_s, kappa_s,
                     distmax, obstacles, P_all, V_all, p, v, U_ref, h_spd, pin, consts, tail)
    if whole and res[5] >= 0:
        _write_ctrl(ctrl, io[2], rows, res[0])
    return res, ref


@numba.njit(cache=True, inline="always")
def _write_ctrl(ctrl, cadr, rows, U):
    """``MjData``'s ``ctrl`` of the group's agents ``rows`` (k,): their inputs
    ``U`` (k, 2), at the actuator addresses ``cadr`` (k_all, 2)."""
    for n in range(rows.shape[0]):
        ctrl[cadr[rows[n], 0]] = U[n, 0]
        ctrl[cadr[rows[n], 1]] = U[n, 1]


@numba.njit(cache=True)
def audit_write(S, fb, ib, Qc, U, tol, exempt, ctrl):
    """The end of a whole step that left agents to Python, after them:
    :func:`mjcbf.qp.packed.audit`'s count of the agents ``U`` (k, 2)
    violates a hard row of (``fb``, ``ib``, ``Qc``, ``tol``, ``exempt`` as
    it takes them), and ``U`` written into ``MjData``'s ``ctrl`` as
    :func:`step` writes it when none is left (``S``: the whole step's
    :class:`Consts`). One call for the two: the Python of
    :meth:`~mjcbf.controllers.base.Controller.write_ctrl`'s path was ~5 us
    a step at N = 12."""
    count = audit(fb, ib, S.rows.shape[0], Qc, U, tol, exempt)
    _write_ctrl(ctrl, S.io[2], S.rows, U)
    return count


def warm_up() -> float:
    """Compile (or load from numba's cache) :func:`step` with the argument
    types the controller passes, by fused-mode calls on small examples
    (:func:`mjcbf.qp.step_kernel.example_args`; nothing of a run changes);
    returns the seconds."""
    t0 = time.perf_counter()
    for args in step_kernel.example_args():
        rows, idx, *given, consts, tail = args
        # (group_step's order: pair_mode .. distmax, obstacles, P_all .. pin)
        S = fused_consts(rows, idx, given[9], consts, tail)
        res = step(False, *NO_STATE, S, *given[:9], *given[10:])[0]
        for exempt in (np.zeros(0, dtype=np.bool_), np.zeros(2, dtype=np.bool_)):
            audit(res[1], res[2], 2, res[9], res[0], 1e-6, exempt)
    return time.perf_counter() - t0


_DEPENDS = ("kernel", "static", "../../fma", "../../vehicles/double_integrator") \
    + tuple(f"../../qp/{d}" for d in step_kernel._DEPENDS)
"""Sources whose kernels :func:`step` compiles in (group_step's with theirs)."""

jitcache.refresh("kernel", (step, audit_write), _DEPENDS, __file__)
