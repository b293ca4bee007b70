"""Planar double integrator: a disc on two slide joints, ``p'' = u``.

State ``x = (p1, p2, v1, v2)``, input ``u = (u1, u2)`` in [m/s^2] (paper,
eq. second_integrator). ``ctrl`` is the acceleration: the motors' gear equals
the body mass, so MuJoCo integrates exactly this model.
"""

from __future__ import annotations

from typing import NamedTuple, Sequence

import math

import mujoco
import numba
import numpy as np
from dm_control import mjcf

from ..fma import speed_offsets
from ..params import Limits, Params, PdReference, Task
from ..spec import AgentSpec
from .base import InputRows, PointDynamics, Vehicle, frozen, params_array, polygon_rows

MASS = 1.0
"""Mass of a disc agent, in [kg]."""


@numba.njit(cache=True)
def pd_law(X, goals, prev, p_gain, d_gain, v_pref, u_max, dt):
    """:meth:`DoubleIntegrator.reference` (and the 3-D double integrator's) for
    all agents in one compiled loop, in ``d = goals.shape[1]`` dimensions
    (positions ``X[:, :d]``, velocities ``X[:, d:2d]``), with the same
    expressions and order as the numpy form it replaced (the distance
    ``sqrt((e0^2 + e1^2) + e2^2)``, ``D (e - e_prev) / dt`` left to right);
    returns ``u`` and ``err`` in one array (2, k, d) (one returned array
    costs ~0.35 us to box; its two halves are C-contiguous views)."""
    k, d = goals.shape
    out = np.empty((2, k, d))
    u = out[0]
    err = out[1]
    for n in range(k):
        for c in range(d):
            err[n, c] = goals[n, c] - X[n, c]
        s = err[n, 0] * err[n, 0]
        for c in range(1, d):
            s += err[n, c] * err[n, c]
        dist = math.sqrt(s)
        for c in range(d):
            e = err[n, c]
            unit = e / dist if dist > 1e-12 else 0.0
            u[n, c] = _clip(p_gain[n] * (v_pref[n] * unit - X[n, d + c])
                            + d_gain[n] * (e - prev[n, c]) / dt, u_max[n])
    return out


@numba.njit(cache=True, inline="always")
def _clip(x, bound):
    """``np.clip(x, -bound, bound)``."""
    if x < -bound:
        return -bound
    if x > bound:
        return bound
    return x


def pair_slice(first: np.ndarray, second: np.ndarray) -> slice | None:
    """The slice ``[first[0], first[0] + 2 k)`` when addresses ``first`` and
    ``second`` (k,) interleave as ``f0, s0, f1, s1, ...`` (``second = first +
    1``, agents one after another: the layout of agents built from one MJCF
    file), else ``None``. Such a (2 k,) slice of ``qpos``, ``qvel`` or
    ``ctrl`` is the (k, 2) array of both entries, read or written without
    fancy indexing."""
    first = np.asarray(first, dtype=np.int64)
    second = np.asarray(second, dtype=np.int64)
    k = first.shape[0]
    if k == 0 or first[0] < 0 or second.shape != first.shape:
        return None
    expect = first[0] + 2 * np.arange(k)
    if not (np.array_equal(first, expect) and np.array_equal(second, expect + 1)):
        return None
    return slice(int(first[0]), int(first[0]) + 2 * k)


def pd_reference(veh, X: np.ndarray, goals: np.ndarray, dt: float) -> np.ndarray:
    """One step of :func:`pd_law` for vehicle ``veh`` (a double integrator in
    ``d`` = ``goals.shape[1]`` dimensions, its memory in ``veh._prev_err``):
    the reference inputs (k, d); ``e_prev`` starts at the first error."""
    X = np.ascontiguousarray(X, dtype=float)
    goals = np.ascontiguousarray(goals, dtype=float)
    prev = veh._prev_err
    if prev is None or prev.shape != goals.shape:
        prev = goals - X[:, 0:goals.shape[1]]  # the first error: no derivative kick
    out = pd_law(X, goals, prev, veh.p_gain, veh.d_gain, veh.v_pref, veh.u_max, float(dt))
    veh._prev_err = out[1]
    return out[0]


class CompiledIO(NamedTuple):
    """What a compiled step needs to do :class:`DoubleIntegrator`'s
    :meth:`~DoubleIntegrator.read_state`, :meth:`~DoubleIntegrator.reference`,
    :meth:`~DoubleIntegrator.input_rows` and :meth:`~DoubleIntegrator.write_ctrl`
    itself, with the same results (:mod:`mjcbf.controllers.cbfvo.whole`).
    Agent ``n``'s ``(x, y)`` are ``qpos[qpos_adr[n]]``, ``qvel[qvel_adr[n]]``
    and ``ctrl[ctrl_adr[n]]``; the reference is :func:`pd_law` with the
    gains below and the memory :attr:`DoubleIntegrator.pd_memory`; the speed
    rows' offsets are :func:`mjcbf.fma.speed_offsets` of ``h_spd0`` and
    ``normals``."""

    qpos_adr: np.ndarray    # (k, 2) int64
    qvel_adr: np.ndarray    # (k, 2) int64
    ctrl_adr: np.ndarray    # (k, 2) int64
    p_gain: np.ndarray      # (k,) [1/s]
    d_gain: np.ndarray      # (k,) [1/s] (on the change of the position error)
    v_pref: np.ndarray      # (k,) [m/s]
    u_max: np.ndarray       # (k,) [m/s^2]
    h_spd0: np.ndarray      # (k, r) [m/s]
    normals: np.ndarray     # (r, 2)


class DoubleIntegrator(Vehicle):
    """Planar double integrators (see the module docstring)."""

    name = "double_integrator"
    zoh_exact = True
    param_sections = (Limits, Task, PdReference)
    nu = 2
    model_file = "disc_agent.xml"

    def __init__(self, model: mujoco.MjModel, prefixes: Sequence[str],
                 params: Sequence[Params]):
        super().__init__(model, prefixes, params)
        self.qx = self.joint_qpos("x")
        self.qy = self.joint_qpos("y")
        self.dx = self.joint_qvel("x")
        self.dy = self.joint_qvel("y")
        self.ax = self.actuator("ax")
        self.ay = self.actuator("ay")
        self.u_max = params_array(self.params, "u_max")
        self.v_max = params_array(self.params, "v_max")
        self.v_pref = params_array(self.params, "v_pref")
        self.p_gain = params_array(self.params, "p_gain")
        self.d_gain = params_array(self.params, "d_gain")
        sides = {p.input_sides for p in self.params}
        if len(sides) != 1:
            raise ValueError("agents of one vehicle group must share input_sides")
        normals, unit_b = polygon_rows(sides.pop(), 1.0)
        self._normals = normals                      # (r, 2)
        self._unit_b = unit_b                        # (r,)
        n_sides = normals.shape[0]
        ang = np.arange(n_sides) * (2.0 * np.pi / n_sides)
        self._vertices = np.stack([np.cos(ang), np.sin(ang)], axis=1)  # unit polygon (r, 2)
        self._prev_err: np.ndarray | None = None
        # State-independent arrays, built once (read-only: callers select rows,
        # which copies). They cost more to rebuild every step than to use.
        k = self.k
        self._B = frozen(np.broadcast_to(np.eye(2), (k, 2, 2)))
        self._a = frozen(np.zeros((k, 2)))
        self._G_in = frozen(np.broadcast_to(normals, (k, n_sides, 2)))
        self._h_in = frozen(self.u_max[:, None] * unit_b[None, :])
        self._verts = frozen(self.u_max[:, None, None] * self._vertices[None, :, :])
        self._G_spd: dict[float, np.ndarray] = {}  # per time step
        # v_max cos(pi/r) per row (k, r): the state-independent part of h_spd.
        self._h_spd0 = frozen(self.v_max[:, None] * unit_b[None, :])
        # (2 k,) slices of qpos, qvel, ctrl where the addresses allow (read_state
        # and write_ctrl then copy one slice instead of four fancy indexings).
        self._qpos_xy = pair_slice(self.qx, self.qy)
        self._qvel_xy = pair_slice(self.dx, self.dy)
        self._ctrl_xy = pair_slice(self.ax, self.ay)
        self._every = np.arange(k, dtype=np.int64).tobytes()
        # Compile (or load) the PD and speed-row kernels now, not inside the
        # first timed step (X[:, 2:4] is a strided view: that signature).
        z = np.zeros((1, 2))
        pd_law(np.zeros((1, 4)), z, z, np.ones(1), np.ones(1), np.ones(1), np.ones(1), 1.0)
        speed_offsets(np.zeros((1, 1)), np.zeros((1, 4))[:, 2:4], np.zeros((1, 2)))

    @classmethod
    def build_mjcf(cls, spec: AgentSpec, params: Params, *, rgba: Sequence[float],
                   z: float) -> mjcf.RootElement:
        root = mjcf.from_path(str(cls.model_path()))
        body = root.find("body", "body")
        body.pos = [0.0, 0.0, z]
        geom = root.find("geom", "collision")
        geom.size = [spec.radius]
        geom.rgba = list(rgba)
        body.inertial.mass = MASS
        for act in root.actuator.motor:
            act.gear = [MASS]
            act.ctrlrange = [-params.u_max, params.u_max]
        return root

    def set_initial_state(self, data: mujoco.MjData, specs: Sequence[AgentSpec]) -> None:
        pos = np.array([s.position for s in specs])
        vel = np.array([s.velocity for s in specs])
        data.qpos[self.qx] = pos[:, 0]
        data.qpos[self.qy] = pos[:, 1]
        data.qvel[self.dx] = vel[:, 0]
        data.qvel[self.dy] = vel[:, 1]
        self._prev_err = None

    def read_state(self, data: mujoco.MjData) -> np.ndarray:
        X = np.empty((self.k, 4))
        qs, vs = self._qpos_xy, self._qvel_xy
        if qs is not None and vs is not None:
            X[:, 0:2] = data.qpos[qs].reshape(-1, 2)
            X[:, 2:4] = data.qvel[vs].reshape(-1, 2)
            return X
        X[:, 0] = data.qpos[self.qx]
        X[:, 1] = data.qpos[self.qy]
        X[:, 2] = data.qvel[self.dx]
        X[:, 3] = data.qvel[self.dy]
        return X

    def compiled_io(self) -> CompiledIO:
        """This group's addresses, gains and speed-row constants (C-contiguous)."""
        C = np.ascontiguousarray
        pair = (lambda a, b: C(np.stack([a, b], axis=1), dtype=np.int64))
        return CompiledIO(pair(self.qx, self.qy), pair(self.dx, self.dy),
                          pair(self.ax, self.ay), *(C(x, dtype=float) for x in (
                              self.p_gain, self.d_gain, self.v_pref, self.u_max,
                              self._h_spd0, self._normals)))

    @property
    def pd_memory(self) -> np.ndarray | None:
        """The PD law's previous position errors (k, 2) in [m] (``None``
        before the first :meth:`reference`)."""
        return self._prev_err

    @pd_memory.setter
    def pd_memory(self, err: np.ndarray | None) -> None:
        self._prev_err = err

    def point_dynamics(self, X: np.ndarray) -> PointDynamics:
        """``p = X[:, 0:2]``, ``v = X[:, 2:4]`` (views of ``X``), ``a = 0`` and
        ``B = I`` (shared, read-only)."""
        self._check_group(X)
        return PointDynamics(X[:, 0:2], X[:, 2:4], self._a, self._B)

    def with_velocity_noise(self, X: np.ndarray, dv: np.ndarray) -> np.ndarray:
        """``X`` with ``v + dv`` in its velocity entries (every velocity is
        representable)."""
        Y = X.copy()
        Y[:, 2:4] += dv
        return Y

    def input_rows(self, X: np.ndarray, dt: float) -> InputRows:
        self._check_group(X)
        G_spd = self._G_spd.get(dt)
        if G_spd is None:
            G_spd = self._G_spd[dt] = frozen(np.broadcast_to(self._normals * dt,
                                                              self._G_in.shape))
        # Speed limit on the next-step velocity: n . (v + u dt) <= v_max cos(pi/r).
        # (The dot products rounded as mjcbf.fma says, as the compiled whole step.)
        h_spd = speed_offsets(self._h_spd0, X[:, 2:4], self._normals)
        return InputRows(self._G_in, self._h_in, G_spd, h_spd)

    def input_vertices(self, X: np.ndarray) -> np.ndarray:
        return self._verts

    def reference(self, X: np.ndarray, goals: np.ndarray, dt: float) -> np.ndarray:
        """The authors' PD law (reference notes, section 2).

        ``u_ref = P (v_pref * unit(goal - p) - v) + D (e - e_prev) / dt``,
        clipped to +-u_max per axis. Unlike the authors' code, ``e_prev``
        starts at the first error, so the first step gets no derivative kick.
        """
        return pd_reference(self, X, goals, dt)

    def brake(self, X: np.ndarray) -> np.ndarray:
        v = X[:, 2:4]
        speed = np.linalg.norm(v, axis=1, keepdims=True)
        # Strongest deceleration that stays inside the inscribed input polygon.
        decel = (self.u_max * self._unit_b[0])[:, None]
        return -np.divide(v, speed, out=np.zeros_like(v), where=speed > 1e-12) * decel

    def write_ctrl(self, data: mujoco.MjData, U: np.ndarray, rows: np.ndarray) -> None:
        """``ctrl`` is the acceleration ``U`` (k', 2) in [m/s^2] (gear = mass)."""
        cs = self._ctrl_xy
        if cs is not None and isinstance(rows, np.ndarray) and rows.tobytes() == self._every:
            # rows = 0..k-1 (int64): one slice, in the order of U's entries.
            data.ctrl[cs] = np.reshape(U, -1)
            return
        data.ctrl[self.ax[rows]] = U[:, 0]
        data.ctrl[self.ay[rows]] = U[:, 1]
