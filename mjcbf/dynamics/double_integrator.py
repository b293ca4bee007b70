"""Planar double integrator: a disc on two slide joints, ``p'' = u``.

State ``x = (p1, p2, v1, v2)``, input ``u = (u1, u2)`` in [m/s^2] (paper,
eq. second_integrator). ``ctrl`` is the acceleration: the motors' gear equals
the body mass, so MuJoCo integrates exactly this model.
"""

from __future__ import annotations

from typing import Sequence

import mujoco
import numpy as np
from dm_control import mjcf

from ..params import Params
from ..scene import AgentSpec
from .base import Vehicle, model_path, polygon_rows

MASS = 1.0
"""Mass of a disc agent, in [kg]."""


def _frozen(a: np.ndarray) -> np.ndarray:
    """A read-only contiguous copy of ``a``."""
    a = np.ascontiguousarray(a)
    a.flags.writeable = False
    return a


class DoubleIntegrator(Vehicle):
    name = "double_integrator"
    nx = 4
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
        self.u_max = np.array([p.u_max for p in self.params])
        self.v_max = np.array([p.v_max for p in self.params])
        self.v_pref = np.array([p.v_pref for p in self.params])
        self.p_gain = np.array([p.p_gain for p in self.params])
        self.d_gain = np.array([p.d_gain for p in self.params])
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
        k, dt = self.k, None
        self._B = _frozen(np.broadcast_to(np.eye(2), (k, 2, 2)))
        self._a = _frozen(np.zeros((k, 2)))
        self._G_in = _frozen(np.broadcast_to(normals, (k, n_sides, 2)))
        self._h_in = _frozen(self.u_max[:, None] * unit_b[None, :])
        self._verts = _frozen(self.u_max[:, None, None] * self._vertices[None, :, :])
        self._G_spd: tuple[float | None, np.ndarray | None] = (dt, None)

    @classmethod
    def build_mjcf(cls, spec: AgentSpec, params: Params, *, rgba: Sequence[float],
                   z: float) -> mjcf.RootElement:
        root = mjcf.from_path(str(model_path(cls.model_file)))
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

    def read_state(self, data: mujoco.MjData) -> np.ndarray:
        X = np.empty((self.k, 4))
        X[:, 0] = data.qpos[self.qx]
        X[:, 1] = data.qpos[self.qy]
        X[:, 2] = data.qvel[self.dx]
        X[:, 3] = data.qvel[self.dy]
        return X

    def f_g(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        f = np.zeros_like(X)
        f[:, 0:2] = X[:, 2:4]
        g = np.zeros((X.shape[0], 4, 2))
        g[:, 2, 0] = 1.0
        g[:, 3, 1] = 1.0
        return f, g

    def point_dynamics(self, X: np.ndarray):
        if X.shape[0] != self.k:
            k = X.shape[0]
            return X[:, 0:2], X[:, 2:4], np.zeros((k, 2)), np.broadcast_to(np.eye(2), (k, 2, 2))
        return X[:, 0:2], X[:, 2:4], self._a, self._B

    def input_rows(self, X: np.ndarray, dt: float):
        if X.shape[0] != self.k:  # the interface passes the whole group
            raise ValueError(f"X has {X.shape[0]} rows; the group has {self.k} agents")
        if self._G_spd[0] != dt:
            self._G_spd = (dt, _frozen(np.broadcast_to(self._normals * dt, self._G_in.shape)))
        # Speed limit on the next-step velocity: n . (v + u dt) <= v_max cos(pi/r).
        h_spd = self.v_max[:, None] * self._unit_b[None, :] - X[:, 2:4] @ self._normals.T
        return self._G_in, self._h_in, self._G_spd[1], h_spd

    def input_vertices(self, X: np.ndarray) -> np.ndarray:
        return self._verts

    def reference(self, X: np.ndarray, goals: np.ndarray, dt: float) -> np.ndarray:
        """The authors' PD law (reference notes, section 2).

        ``u_ref = P (v_pref * unit(goal - p) - v) + D (e - e_prev) / dt``,
        clipped to +-u_max per axis. Unlike the authors' code, ``e_prev``
        starts at the first error, so the first step gets no derivative kick.
        """
        err = goals - X[:, 0:2]
        dist = np.linalg.norm(err, axis=1, keepdims=True)
        direction = np.divide(err, dist, out=np.zeros_like(err), where=dist > 1e-12)
        prev = err if self._prev_err is None or self._prev_err.shape != err.shape \
            else self._prev_err
        self._prev_err = err.copy()
        u = (self.p_gain[:, None] * (self.v_pref[:, None] * direction - X[:, 2:4])
             + self.d_gain[:, None] * (err - prev) / dt)
        return np.clip(u, -self.u_max[:, None], self.u_max[:, None])

    def brake(self, X: np.ndarray) -> np.ndarray:
        v = X[:, 2:4]
        speed = np.linalg.norm(v, axis=1, keepdims=True)
        # Strongest deceleration that stays inside the inscribed input polygon.
        decel = (self.u_max * self._unit_b[0])[:, None]
        return -np.divide(v, speed, out=np.zeros_like(v), where=speed > 1e-12) * decel

    def write_ctrl(self, data: mujoco.MjData, U: np.ndarray, rows: np.ndarray | None = None
                   ) -> None:
        sel = slice(None) if rows is None else rows
        data.ctrl[self.ax[sel]] = U[:, 0]
        data.ctrl[self.ay[sel]] = U[:, 1]
