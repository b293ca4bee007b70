"""Double integrator in space: a sphere on three slide joints, ``p'' = u``.

State ``x = (p1, p2, p3, v1, v2, v3)``, input ``u = (u1, u2, u3)`` in
[m/s^2]. ``ctrl`` is the acceleration: the motors' gear equals the body mass
and the joints have no damping, so MuJoCo's ``Euler`` step integrates exactly
``v+ = v + dt u``, ``p+ = p + dt v+`` (``zoh_exact``). Gravity is off in the
scenes of this vehicle (it does not ask for it, :attr:`Vehicle.needs_gravity`),
so the z slide is a free double integrator like x and y; the MJCF body also
has ``gravcomp = 1`` so that it would stay one with gravity on.

**Input set**: the geodesic polyhedron of :data:`FREQUENCY` (the icosahedron
with each edge cut in ``FREQUENCY`` parts, vertices pushed onto the sphere)
inscribed in the ball ``|u| <= u_max``: 42 vertices and 80 triangular faces
for frequency 2. Its braking capacity (the distance from the origin to the
nearest face plane, :func:`mjcbf.barriers.brake_capacity`) is
:data:`UNIT_CAPACITY` ``u_max`` = 0.934 ``u_max`` (the 16-gon of the planar
double integrator has 0.981). The speed limit is the same polyhedron
inscribed in ``|v| <= v_max``, on the next-step velocity. ``input_sides`` is
not used by this vehicle.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Sequence

import mujoco
import numpy as np
from dm_control import mjcf

from ..params import Limits, Params, PdReference, Task
from ..spec import AgentSpec
from .base import InputRows, PointDynamics, Vehicle, frozen, params_array
from .double_integrator import pd_law, pd_reference

MASS = 1.0
"""Mass of a sphere agent, in [kg]."""
FREQUENCY = 2
"""Subdivision of the icosahedron's edges for the input polyhedron."""


@lru_cache(maxsize=None)
def geodesic_polyhedron(frequency: int = FREQUENCY) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The geodesic polyhedron inscribed in the unit ball.

    Returns:
        ``(vertices, normals, offsets)``: unit vertices (nv, 3), unit outward
        face normals (nf, 3) and face offsets (nf,): the polyhedron is
        ``{u : normals u <= offsets}``. Read-only arrays.
    """
    from scipy.spatial import ConvexHull

    t = (1.0 + 5.0 ** 0.5) / 2.0
    ico = np.array([(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
                    (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)],
                   dtype=float)
    ico /= np.linalg.norm(ico, axis=1)[:, None]
    f = int(frequency)
    pts = []
    for tri in ConvexHull(ico).simplices:
        a, b, c = ico[tri]
        for i in range(f + 1):
            for j in range(f + 1 - i):
                pts.append((i * a + j * b + (f - i - j) * c) / f)
    verts = np.array(pts)
    verts /= np.linalg.norm(verts, axis=1)[:, None]
    verts = np.unique(np.round(verts, 12), axis=0)
    verts /= np.linalg.norm(verts, axis=1)[:, None]
    eq = ConvexHull(verts).equations          # n . x + c <= 0 inside, |n| = 1
    # Coplanar triangles of the hull give one face each.
    _, first = np.unique(np.round(eq, 9), axis=0, return_index=True)
    eq = eq[np.sort(first)]
    normals, offsets = eq[:, :3].copy(), -eq[:, 3].copy()
    for a in (verts, normals, offsets):
        a.flags.writeable = False
    return verts, normals, offsets


UNIT_CAPACITY = float(geodesic_polyhedron()[2].min())
"""Braking capacity of the unit input polyhedron (0.934 for frequency 2)."""


class DoubleIntegrator3D(Vehicle):
    """Double integrators in space (see the module docstring)."""

    name = "double_integrator_3d"
    dim = 3
    nu = 3
    zoh_exact = True
    param_sections = (Limits, Task, PdReference)
    model_file = "sphere_agent.xml"

    def __init__(self, model: mujoco.MjModel, prefixes: Sequence[str],
                 params: Sequence[Params]):
        super().__init__(model, prefixes, params)
        self.q = np.stack([self.joint_qpos(a) for a in "xyz"], axis=1)    # (k, 3)
        self.dq = np.stack([self.joint_qvel(a) for a in "xyz"], axis=1)   # (k, 3)
        self.act = np.stack([self.actuator(f"a{a}") for a in "xyz"], axis=1)
        self.u_max = params_array(self.params, "u_max")
        self._point_model()

    def _point_model(self) -> None:
        """The planning model's parameter arrays, input polyhedron (scaled by
        ``self.u_max``) and the state-independent rows; subclasses that fly
        another body with the same planning model (the quadrotor) call it
        once their ``u_max`` is set."""
        self.v_max = params_array(self.params, "v_max")
        self.v_pref = params_array(self.params, "v_pref")
        self.p_gain = params_array(self.params, "p_gain")
        self.d_gain = params_array(self.params, "d_gain")
        verts, normals, offsets = geodesic_polyhedron()
        self._normals = normals                      # (r, 3)
        self._unit_b = offsets                       # (r,)
        self._prev_err: np.ndarray | None = None
        k = self.k
        self._B = frozen(np.broadcast_to(np.eye(3), (k, 3, 3)))
        self._a = frozen(np.zeros((k, 3)))
        self._G_in = frozen(np.broadcast_to(normals, (k,) + normals.shape))
        self._h_in = frozen(self.u_max[:, None] * offsets[None, :])
        self._verts = frozen(self.u_max[:, None, None] * verts[None, :, :])
        self._G_spd: dict[float, np.ndarray] = {}
        one, z = np.ones(1), np.zeros((1, 3))   # (compile or load the PD kernel now)
        pd_law(np.zeros((1, 6)), z, z, one, one, one, one, 1.0)

    @classmethod
    def build_mjcf(cls, spec: AgentSpec, params: Params, *, rgba: Sequence[float],
                   z: float) -> mjcf.RootElement:
        """The sphere agent; ``z`` is not used (the z slide sets the height)."""
        root = mjcf.from_path(str(cls.model_path()))
        geom = root.find("geom", "collision")
        geom.size = [spec.radius]
        geom.rgba = list(rgba)
        root.find("body", "body").inertial.mass = MASS
        for act in root.actuator.motor:
            act.gear = [MASS]
            act.ctrlrange = [-params.u_max, params.u_max]
        return root

    def set_initial_state(self, data: mujoco.MjData, specs: Sequence[AgentSpec]) -> None:
        data.qpos[self.q] = np.array([s.position for s in specs], dtype=float)
        data.qvel[self.dq] = np.array([s.velocity for s in specs], dtype=float)
        self._prev_err = None

    def read_state(self, data: mujoco.MjData) -> np.ndarray:
        X = np.empty((self.k, 6))
        X[:, 0:3] = data.qpos[self.q]
        X[:, 3:6] = data.qvel[self.dq]
        return X

    def point_dynamics(self, X: np.ndarray) -> PointDynamics:
        """``p = X[:, 0:3]``, ``v = X[:, 3:6]`` (views), ``a = 0``, ``B = I``."""
        self._check_group(X)
        return PointDynamics(X[:, 0:3], X[:, 3:6], self._a, self._B)

    def with_velocity_noise(self, X: np.ndarray, dv: np.ndarray) -> np.ndarray:
        Y = X.copy()
        Y[:, 3:6] += dv
        return Y

    def input_rows(self, X: np.ndarray, dt: float) -> InputRows:
        self._check_group(X)
        G_spd = self._G_spd.get(dt)
        if G_spd is None:
            G_spd = self._G_spd[dt] = frozen(np.broadcast_to(self._normals * dt,
                                                              self._G_in.shape))
        # Speed polyhedron on the next-step velocity: n . (v + u dt) <= v_max b.
        h_spd = self.v_max[:, None] * self._unit_b[None, :] - X[:, 3:6] @ self._normals.T
        return InputRows(self._G_in, self._h_in, G_spd, h_spd)

    def input_vertices(self, X: np.ndarray) -> np.ndarray:
        return self._verts

    def reference(self, X: np.ndarray, goals: np.ndarray, dt: float) -> np.ndarray:
        """The planar double integrator's PD law in 3-D:
        ``u_ref = P (v_pref unit(goal - p) - v) + D (e - e_prev) / dt``,
        clipped to +-u_max per axis; ``e_prev`` starts at the first error."""
        return pd_reference(self, X, goals, dt)

    def brake(self, X: np.ndarray) -> np.ndarray:
        """Deceleration at the capacity along ``-v_hat`` (inside the polyhedron:
        the ball of radius ``UNIT_CAPACITY u_max`` is)."""
        v = X[:, 3:6]
        speed = np.linalg.norm(v, axis=1, keepdims=True)
        decel = (self.u_max * UNIT_CAPACITY)[:, None]
        return -np.divide(v, speed, out=np.zeros_like(v), where=speed > 1e-12) * decel

    def write_ctrl(self, data: mujoco.MjData, U: np.ndarray, rows: np.ndarray) -> None:
        """``ctrl`` is the acceleration ``U`` (k', 3) in [m/s^2] (gear = mass)."""
        data.ctrl[self.act[rows]] = U
