"""Stretches of steps in one compiled call: the whole CBF-VO step and ``mj_step``.

In the run loop a small scene's step costs more in fixed costs than in the
controller's work: the Python around the compiled whole step
(:mod:`mjcbf.controllers.cbfvo.whole`), the call into it, and caches that
the Python between two steps leaves cold (``results/overhead.md``). Where a
run allows it (:func:`applies`), :func:`mjcbf.sim.loop.run` runs up to
:data:`LENGTH` steps at a time in one ``numba.njit`` loop (:func:`_loop`):
the kernel :func:`mjcbf.controllers.cbfvo.kernel.step` and then ``mj_step``
through MuJoCo's C API, with nothing in Python between them. The loop logs
each step's kernel result, the MuJoCo state after it (``mj_getState``,
``mjSTATE_INTEGRATION``) and its times. A step that leaves an agent to
Python (a failed QP and its fallback) ends the stretch before its
``mj_step``; the run loop does that step as before.

The run loop then does each logged step's bookkeeping, in order, from the
logs (:class:`Stretch`): the controller's (:func:`~mjcbf.controllers.cbfvo.whole.after`,
the same statistics and ``last`` entry as the step in Python), and on a
scratch ``MjData`` put in the condition ``mj_step`` leaves (:meth:`Stretch.data_after`:
the kinematics and contacts of the state the step started from, the state
after it) the contact judge, the snapshot, the recorder and the goal test.
Where that ends the run inside a stretch (the goal), :meth:`Stretch.rewind`
puts ``MjData`` back in the state after that step. A MuJoCo warning in a
stretch (an unstable state, which MuJoCo resets) puts ``MjData`` back at the
stretch's start, and the run loop does those steps one by one.

The trajectory, contacts and statistics are those of the run loop without
stretches, to the bit (tests/test_stretch.py, and every shipped scene with
the exact solver). The controller time of a step is its kernel's, timed in
the loop (``clock_gettime``), plus its share of the stretch call's time
outside the timed kernels and ``mj_step`` calls and of the controller's
bookkeeping of the stretch (:meth:`Stretch.account`). The steps a stretch
ran past the end of the run (the goal inside it) cost wall time, not
controller time: no step of the run is theirs. The first exact-solver run
with an empty numba cache compiles :func:`_loop` (~10 s on the 2-core test
machine, which links the kernel's compiled code in), in the controller's
setup time (``controller_setup_s``).

Scope: Linux (the C library's clock; MuJoCo's library from the ``mujoco``
package); the controller's whole step with the exact solver
(``params.qp_solver = "exact"``: with PIQP most steps leave an agent to
Python); no ``on_step`` hook, no MuJoCo control callback, no perturbation
wrapper (they see every step's ``MjData``).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import glob
import os
import sys
import time
from functools import lru_cache

import mujoco
import numba
import numpy as np
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic

from ..controllers.cbfvo import kernel, rest, whole
from ..qp import jitcache

LENGTH = 64
"""Steps per stretch at most (the bookkeeping of a stretch runs after it)."""

_STATE = int(mujoco.mjtState.mjSTATE_INTEGRATION)
_MONOTONIC = 1   # (Linux's CLOCK_MONOTONIC, perf_counter's clock)
_I8P = ir.IntType(8).as_pointer()


@intrinsic
def _call_pp(typingctx, fn, a, b):
    """``fn(a, b)``: a C function ``void (void*, void*)`` at address ``fn``."""
    sig = types.void(types.int64, types.int64, types.int64)

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.VoidType(), [_I8P, _I8P])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(f, [builder.inttoptr(args[1], _I8P), builder.inttoptr(args[2], _I8P)])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def _call_pppi(typingctx, fn, a, b, c, d):
    """``fn(a, b, c, d)``: a C function ``void (void*, void*, void*, int)``."""
    sig = types.void(types.int64, types.int64, types.int64, types.int64, types.int64)

    def codegen(context, builder, signature, args):
        i32 = ir.IntType(32)
        fnty = ir.FunctionType(ir.VoidType(), [_I8P, _I8P, _I8P, i32])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(f, [builder.inttoptr(args[1], _I8P), builder.inttoptr(args[2], _I8P),
                         builder.inttoptr(args[3], _I8P), builder.trunc(args[4], i32)])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def _call_ip(typingctx, fn, a, b):
    """``fn(a, b)``: a C function ``int (int, void*)`` (``clock_gettime``)."""
    sig = types.void(types.int64, types.int64, types.int64)

    def codegen(context, builder, signature, args):
        i32 = ir.IntType(32)
        fnty = ir.FunctionType(i32, [i32, _I8P])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(f, [builder.trunc(args[1], i32), builder.inttoptr(args[2], _I8P)])
        return context.get_dummy_value()

    return sig, codegen


@numba.njit(cache=True)
def _now(clock, ts):
    """``clock_gettime(CLOCK_MONOTONIC)`` in [s], through the buffer ``ts`` (2,) int64."""
    _call_ip(clock, _MONOTONIC, ts.ctypes.data)
    return ts[0] + ts[1] * 1e-9


@numba.njit(cache=True)
def _grow(buf, used, extra):
    """``buf`` (1-D) with room for ``extra`` more after ``used``."""
    if used + extra <= buf.shape[0]:
        return buf
    out = np.empty(max(2 * buf.shape[0], used + extra), dtype=buf.dtype)
    out[:used] = buf[:used]
    return out


@numba.njit(cache=True)
def _loop(n, fns, maddr, daddr, qpos, qvel, X, ctrl, goals, prev, S, rest, states, timing,
          U_log, ref_log, counts, hmin, f_off, i_off, ts):
    """Up to ``n`` steps of the whole step's kernel and ``mj_step``.

    Args:
        fns: Addresses of ``mj_step``, ``mj_getState`` and ``clock_gettime``.
        maddr, daddr: The ``mjModel*`` and ``mjData*`` (``_address``).
        qpos .. prev, S, rest: As :func:`mjcbf.controllers.cbfvo.whole._call`
            passes them to :func:`~mjcbf.controllers.cbfvo.kernel.step`
            (``prev``: the PD memory, (k, 2)).
        ts: (2,) int64 scratch of the clock.

    The logs of each done step ``s`` [out]: ``states[s]`` the MuJoCo state
    after it; ``timing[s]`` the kernel's time and ``mj_step``'s with
    ``mj_getState``'s [s]; the kernel's result ``(U, fb, ib, *counts)`` as
    ``U_log[s]`` (k, 2), the packed arrays' spans ``f_off[s]:f_off[s + 1]``,
    ``i_off[s]:i_off[s + 1]`` of the returned buffers, ``counts[s]`` its
    integers (results 3-5 and 7-12) and ``hmin[s]`` its smallest ``h_c``;
    ``ref_log[s]`` the kernel's ``ref`` (2, k_all, 2).

    Returns:
        ``(steps done, float buffer, int buffer, broke)``. A step whose
        kernel leaves an agent to Python is not done: it ends the loop before
        its ``mj_step``, with ``broke`` set and its kernel's result and time
        logged (``timing[s, 0]``) for the step in Python to take.
    """
    mj_step, get_state, clock = fns
    fbuf = np.empty(0)
    ibuf = np.empty(0, dtype=np.int64)
    f_off[0] = 0
    i_off[0] = 0
    done = 0
    broke = False
    for s in range(n):
        t0 = _now(clock, ts)
        res, ref = kernel.step(True, True, qpos, qvel, X, ctrl, goals, prev, True, S, *rest)
        t1 = _now(clock, ts)
        timing[s, 0] = t1 - t0
        U_log[s] = res[0]
        ref_log[s] = ref
        fb, ib = res[1], res[2]
        fbuf = _grow(fbuf, f_off[s], fb.shape[0] * (n - s))
        ibuf = _grow(ibuf, i_off[s], ib.shape[0] * (n - s))
        fbuf[f_off[s]:f_off[s] + fb.shape[0]] = fb
        ibuf[i_off[s]:i_off[s] + ib.shape[0]] = ib
        f_off[s + 1] = f_off[s] + fb.shape[0]
        i_off[s + 1] = i_off[s] + ib.shape[0]
        c = counts[s]
        c[0], c[1], c[2] = res[3], res[4], res[5]
        hmin[s] = res[6]
        c[3], c[4], c[5], c[6], c[7], c[8] = res[7], res[8], res[9], res[10], res[11], res[12]
        if res[5] < 0:
            broke = True
            break
        prev = ref[1]
        _call_pp(mj_step, maddr, daddr)
        _call_pppi(get_state, maddr, daddr, states[s].ctypes.data, _STATE)
        timing[s, 1] = _now(clock, ts) - t1
        done += 1
    return done, fbuf, ibuf, broke


# (kernel.step's sources too: numba links its compiled code into _loop's.)
jitcache.refresh("stretch", (_now, _grow, _loop),
                 ("stretch",) + tuple(f"../controllers/cbfvo/{d}" for d in kernel._DEPENDS),
                 __file__)


@lru_cache(maxsize=1)
def _functions() -> tuple[int, int, int] | None:
    """Addresses of MuJoCo's ``mj_step`` and ``mj_getState`` and the C
    library's ``clock_gettime``; ``None`` off Linux or without them."""
    if not sys.platform.startswith("linux"):
        return None
    libs = sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco.so*")))
    libc = ctypes.util.find_library("c")
    if not libs or libc is None:
        return None
    try:
        mj, c = ctypes.CDLL(libs[0]), ctypes.CDLL(libc)
        return tuple(ctypes.cast(f, ctypes.c_void_p).value
                     for f in (mj.mj_step, mj.mj_getState, c.clock_gettime))
    except (OSError, AttributeError):
        return None


def applies(controller, acting, use_callback: bool, on_step) -> bool:
    """May :func:`mjcbf.sim.loop.run` run this controller's steps in
    stretches (module doc: scope)?"""
    return (acting is controller and not use_callback and on_step is None
            and getattr(controller, "_whole", None) is not None
            and getattr(controller, "exact", False) and whole.applies(controller)
            and _functions() is not None
            # (the bindings' struct addresses: tested by MuJoCo, but not documented)
            and isinstance(getattr(controller.world.model, "_address", None), int)
            and isinstance(getattr(controller.world.data, "_address", None), int))


def ready(controller) -> bool:
    """Can a stretch start now (the PD law has a memory, which its first
    step in Python makes; no filter or patch took the whole step away)?"""
    wp = controller._whole
    prev = wp.vehicle.pd_memory
    return prev is not None and prev.shape == wp.no_prev.shape and whole.applies(controller)


class Stretch:
    """One stretch of steps and their logs (module doc): made at the state
    the stretch starts from, then :meth:`run`.

    Args:
        controller: The CBF-VO controller (:func:`applies`, :func:`ready`).
        model, data: The run's (``run`` advances ``data``).
    """

    def __init__(self, controller, model: mujoco.MjModel, data: mujoco.MjData):
        self.controller, self.model, self.data = controller, model, data
        self.start = np.empty(mujoco.mj_stateSize(model, _STATE))
        mujoco.mj_getState(model, data, self.start, _STATE)
        self.warnings = [w.number for w in data.warning]
        self.n = 0
        self.unstable = False

    def run(self, n: int) -> int:
        """Up to ``n`` steps from the start; returns how many were done
        (fewer where a step leaves an agent to Python); sets
        :attr:`unstable` if MuJoCo warned in them."""
        c, model, data = self.controller, self.model, self.data
        wp = c._whole
        self.states = np.empty((n, self.start.shape[0]))
        self.timing = np.zeros((n, 2))
        k, k_all = len(wp.plan.rows), len(wp.no_prev)
        self._U = np.empty((n, k, 2))
        self._ref = np.empty((n, 2, k_all, 2))
        self._counts = np.zeros((n, 9), dtype=np.int64)
        self._hmin = np.empty(n)
        self._f_off = np.zeros(n + 1, dtype=np.int64)
        self._i_off = np.zeros(n + 1, dtype=np.int64)
        t0 = time.perf_counter()
        self.n, self._fb, self._ib, broke = _loop(
            n, _functions(), model._address, data._address, data.qpos, data.qvel, wp.X,
            data.ctrl, c.goal[wp.plan.span], wp.vehicle.pd_memory, wp.S, wp.rest,
            self.states, self.timing, self._U, self._ref, self._counts, self._hmin,
            self._f_off, self._i_off, np.zeros(2, dtype=np.int64))
        wall = time.perf_counter() - t0
        # The call's time outside the timed kernels and mj_step calls, shared out.
        m = self.n + broke
        rest = wall - float(self.timing[:m].sum())
        self.seconds = self.timing[:m, 0] + max(rest, 0.0) / max(m, 1)
        self.unstable = any(w.number != k for w, k in zip(data.warning, self.warnings))
        # (the state the breaking step's kernel read: wp.X is scratch)
        self._X_break = wp.X.copy() if broke else None
        return self.n

    def hand_over(self) -> None:
        """Give the step that ended the stretch (its kernel left an agent to
        Python) to the controller's next step in Python: the kernel's result
        on that same state, and its share of the stretch's time
        (:func:`mjcbf.controllers.cbfvo.whole.preset`), so the step is not
        computed twice. Call only with ``data`` in the state the stretch left
        (not rewound)."""
        if self._X_break is None or self.unstable:
            return
        res, ref = self.result(self.n)
        whole.preset(self.controller, self.time_before(self.n), res, ref, self._X_break,
                     float(self.seconds[self.n]))

    def result(self, j: int) -> tuple[tuple, np.ndarray]:
        """Step ``j``'s ``(result, ref)`` as the kernel returned them."""
        c = self._counts[j].tolist()
        f, i = self._f_off[j:j + 2].tolist(), self._i_off[j:j + 2].tolist()
        res = (self._U[j], self._fb[f[0]:f[1]], self._ib[i[0]:i[1]], c[0], c[1], c[2],
               float(self._hmin[j]), *c[3:])
        return res, self._ref[j]

    def time_before(self, j: int) -> float:
        """``data.time`` before step ``j`` [s]."""
        return float(self._state(j - 1)[0])

    def _state(self, j: int) -> np.ndarray:
        return self.start if j < 0 else self.states[j]

    def account(self, j: int) -> None:
        """The controller's bookkeeping of steps ``0 .. j``, as after each
        step in Python: the counts of all, and for step ``j`` the rest
        (:func:`~mjcbf.controllers.cbfvo.whole.after`: the PD memory and the
        ``last`` entry). Its time is shared among the steps' times."""
        c = self.controller
        t0 = time.perf_counter()
        if j > 0:
            k = self._counts[:j].sum(axis=0).tolist()
            rest.count(c, *k[:5])
            h = self._hmin[:j]
            whole.h_stats(c, float(h.min()), int(np.count_nonzero(h < 0)))
        res, ref = self.result(j)
        commands = whole.after(c, res, ref, c._whole.X, False)
        share = (time.perf_counter() - t0) / (j + 1)
        c._finish_steps((self.seconds[:j + 1] + share).tolist(), self.time_before(j), commands)
        c.stats.stretch_steps += j + 1

    def data_after(self, j: int, scratch: mujoco.MjData) -> mujoco.MjData:
        """``scratch`` as ``mj_step`` of step ``j`` left ``data``: the
        kinematics and contacts of the state the step started from, and the
        state after it (time, positions, velocities, ``ctrl``)."""
        mujoco.mj_setState(self.model, scratch, self._state(j - 1), _STATE)
        mujoco.mj_fwdPosition(self.model, scratch)
        mujoco.mj_setState(self.model, scratch, self.states[j], _STATE)
        return scratch

    def rewind(self, j: int) -> None:
        """Put ``data`` in the state after step ``j`` (-1: before the
        stretch), with MuJoCo's warning counters of the stretch's start."""
        # (mj_step recomputes everything else from this state.)
        mujoco.mj_setState(self.model, self.data, self._state(j), _STATE)
        for w, k in zip(self.data.warning, self.warnings):
            w.number = k


def warm_up(controller, model: mujoco.MjModel, data: mujoco.MjData) -> float:
    """Compile (or load) :func:`_loop` by a call of no steps on ``data``
    (a scratch ``MjData`` of ``model``: nothing of it is read or written);
    returns the seconds."""
    t0 = time.perf_counter()
    wp = controller._whole
    k, k_all = len(wp.plan.rows), len(wp.no_prev)
    z = np.zeros(1, dtype=np.int64)
    _loop(0, _functions(), model._address, data._address, data.qpos, data.qvel,
          wp.X.copy(), data.ctrl, controller.goal[wp.plan.span], wp.no_prev, wp.S, wp.rest,
          np.empty((0, mujoco.mj_stateSize(model, _STATE))), np.zeros((0, 2)),
          np.empty((0, k, 2)), np.empty((0, 2, k_all, 2)), np.zeros((0, 9), dtype=np.int64),
          np.empty(0), z, z.copy(), np.zeros(2, dtype=np.int64))
    return time.perf_counter() - t0
