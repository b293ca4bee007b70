"""The one compiled kernel of the controller's fused and whole steps (numba).

:func:`step` runs :func:`mjcbf.qp.step_kernel.group_step` (inlined) for one
vehicle group. The fused step (:mod:`.fused`) passes it the group's points,
reference inputs and speed-row offsets (``whole = False``); the whole step
(:mod:`.whole`) has it read ``MjData``, run the double integrator's PD law
and speed rows, the static cut-off and write ``ctrl`` as well
(``whole = True``), from the same code as before the two shared a kernel:
the same floating-point operations in the same order.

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
NO_STATE = (False, _E, _E, np.empty((0, 4)), NO_IO, _E, _E2, _E2, False, _E2, NO_CUT)
"""The whole mode's arguments ``read .. cut`` in the fused mode."""
EVERY_PAIR = (EVERY, math.inf, _E_I, _E_I)
"""The candidate-pair arguments of the whole mode (every pair)."""
NO_CLOSEST = (_E_I, _E2, _E)
"""Closest points ``(n_s, rel_s, kappa_s)`` where none are given."""


@numba.njit(cache=True)
def step(whole, read, qpos, qvel, X, io, ctrl, goals, prev, has_prev, obs_pos, cut,
         rows, idx, pair_mode, radius, src, dst, smode, n_s, rel_s, kappa_s, distmax,
         obstacles, P_all, V_all, p, v, U_ref, h_spd, pin, consts, tail):
    """One step of a planar vehicle group.

    Args:
        whole: The whole step's mode (else the fused step's: ``read .. cut``
            are :data:`NO_STATE`, and ``P_all .. h_spd``, ``distmax`` are
            given).
        read: Fill ``X`` (k_all, 4) from ``qpos``, ``qvel`` (else ``X`` is
            the state already read).
        qpos, qvel, ctrl: ``MjData``'s arrays (``ctrl`` is written when no
            agent is left to Python: ``result[5] >= 0``).
        io: :class:`~mjcbf.vehicles.double_integrator.CompiledIO`'s fields.
        goals: The group's goals (k_all, 2) [m]. prev, has_prev: The PD
            law's memory (k_all, 2) [m], if it has one.
        obs_pos: Disc obstacles' centres (n_obs, 2) [m].
        cut: With ``smode`` 2 in the whole mode, the cut-off's arguments
            :func:`.static.cutoff` ``(idx, v, *cut)`` (else :data:`NO_CUT`).
        rows .. tail: As :func:`mjcbf.qp.step_kernel.group_step` takes them;
            in the whole mode ``pair_mode .. dst`` are :data:`EVERY_PAIR`,
            ``n_s .. kappa_s`` empty, and ``distmax``, ``P_all .. h_spd``
            empty stand-ins: computed here.

    Returns:
        ``(result, ref, PV)``: ``group_step``'s result; in the whole mode the
        reference inputs and the new PD memory (2, k_all, 2) and every
        object's position and velocity (2, M, 2) (agents, then disc
        obstacles); in the fused mode both (2, 0, 2).
    """
    if whole:
        qadr, vadr, cadr, p_gain, d_gain, v_pref, u_max, h0, normals = io
        k_all = X.shape[0]
        if read:
            for n in range(k_all):
                X[n, 0] = qpos[qadr[n, 0]]
                X[n, 1] = qpos[qadr[n, 1]]
                X[n, 2] = qvel[vadr[n, 0]]
                X[n, 3] = qvel[vadr[n, 1]]
        PV = np.zeros((2, k_all + obs_pos.shape[0], 2))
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
        PV = np.empty((2, 0, 2))
    res = group_step(rows, idx, pair_mode, radius, src, dst, smode, n_s, rel_s, kappa_s,
                     distmax, obstacles, P_all, V_all, p, v, U_ref, h_spd, pin, consts, tail)
    if whole and res[5] >= 0:
        cadr = io[2]
        U = res[0]
        for n in range(rows.shape[0]):
            ctrl[cadr[rows[n], 0]] = U[n, 0]
            ctrl[cadr[rows[n], 1]] = U[n, 1]
    return res, ref, PV


def warm_up() -> float:
    """Compile (or load from numba's cache) :func:`step` with the argument
    types the controller passes, by fused-mode calls on small examples
    (:func:`mjcbf.qp.step_kernel.example_args`; nothing of a run changes);
    returns the seconds."""
    t0 = time.perf_counter()
    for args in step_kernel.example_args():
        res = step(False, *NO_STATE, *args)[0]
        for exempt in (np.zeros(0, dtype=np.bool_), np.zeros(2, dtype=np.bool_)):
            audit(res[1], res[2], 2, res[9], res[0], 1e-6, exempt)
    return time.perf_counter() - t0


_DEPENDS = ("kernel", "static", "../../fma", "../../vehicles/double_integrator") \
    + tuple(f"../../qp/{d}" for d in step_kernel._DEPENDS)
"""Sources whose kernels :func:`step` compiles in (group_step's with theirs)."""

jitcache.refresh("kernel", (step,), _DEPENDS, __file__)
