"""Kinematic bicycle car (paper, eq. car_dynamics) on planar MuJoCo joints.

State ``x = (p1, p2, theta, v)`` in [m, m, rad, m/s], input
``u = (tan(phi), a)`` (dimensionless, [m/s^2]), wheelbase ``L``::

    p' = v (cos theta, sin theta),  theta' = v tan(phi) / L,  v' = a.

The reference point (the disc centre) is the point ``p`` of these equations.

**How MuJoCo integrates it** (models/bicycle_car.xml). MuJoCo has no
non-holonomic joint, so the car is a body on slide x, slide y and hinge yaw
whose joint velocities are *commanded*:

* the speed ``v`` is the activation of an integrator actuator (``act' = a``,
  clamped to [0, v_max]): MuJoCo integrates ``v' = a`` itself and ``v`` is
  read back from ``MjData.act``;
* x, y and yaw are driven by velocity actuators whose gains are set here to
  ``mass / dt`` and ``Izz / dt``. With MuJoCo's (semi-implicit) Euler
  integrator, no joint damping and a diagonal mass matrix, one step then
  takes the joint velocity exactly to the command and ``qpos += dt * qvel``
  integrates the pose. The commands are the *step-average* velocities of the
  bicycle under a zero-order-hold input: the yaw rate
  ``(v + a dt/2) tan(phi) / L`` is exact, the planar velocity is the
  Simpson-rule average of ``v(s) (cos theta(s), sin theta(s))`` over the step
  (error O(dt^5) per step). MuJoCo's trajectory is therefore the bicycle's
  (``tests/test_cars.py`` checks it against an independent RK4 integration).
* Contacts are MuJoCo's: the sphere ``collision`` of the true radius. A
  contact impulse perturbs the pose for one step; the stiff velocity servos
  then resume the bicycle motion (cars do not bounce off each other; zero
  contacts is the target anyway).

Why not a force-driven body with a lateral damper? Explicit forces cannot
hold the no-side-slip constraint at dt = 0.05 s: the speed then grows or
decays by a factor ``sqrt(1 + (omega dt)^2)`` or ``cos(omega dt)`` per step
(2 % per step at full steer and 2 m/s).

**Reference-point dynamics** (what the CBF-VO rows use):
``v_world = v (cos theta, sin theta)`` and
``dv_world/dt = a (cos, sin) + (v^2 / L) tan(phi) (-sin, cos)``, i.e. drift 0
and ``B = [[-(v^2/L) sin, cos], [(v^2/L) cos, sin]]``: every row is linear in
``(tan(phi), a)``. At ``v = 0`` the steering column of ``B`` is zero (steering
has no effect); nothing divides by ``v``, so no NaN, and the reference law
accelerates before it can turn, so a car starting at rest is never stuck.

**Forward only**: the speed rows keep ``0 <= v + a dt <= v_max`` (the
authors' cars drive forward); ``brake`` stops at ``v = 0``.
"""

from __future__ import annotations

import math
from typing import Sequence

import mujoco
import numpy as np
from dm_control import mjcf

from ..params import CarModel, CarReference, Limits, Params, Task
from ..spec import AgentSpec
from . import car_laws
from .base import InputRows, PointDynamics, Vehicle, as_f64, as_i64, frozen, params_array

MASS = 1.0
"""Mass of a bicycle car body, in [kg] (irrelevant to its motion: the servos
are dead-beat; it only scales the contact impulses)."""
IZZ = 0.1
"""Yaw inertia of the body, in [kg m^2]."""
_NO_PREV = np.empty(0)


def car_params() -> Params:
    """The authors' car configuration (reference notes, section 4)."""
    return Params(v_pref=2.0, v_max=10.0, u_max=3.0, steer_max=2.0, alpha_vo=100.0,
                  alpha_c=10.0, k_u=1.0, k_vo=1.0, p_steer=0.2, p_speed=0.5, d_speed=0.1,
                  goal_tolerance=1.0, wheelbase=1.0, barrier="continuous")


def heading_of(spec: AgentSpec) -> float:
    """Initial heading in [rad]: ``spec.heading``, else pointing at the goal."""
    if spec.heading is not None:
        return float(spec.heading)
    d = np.asarray(spec.goal, dtype=float) - np.asarray(spec.position, dtype=float)
    return float(math.atan2(d[1], d[0])) if np.hypot(*d) > 1e-12 else 0.0


def bicycle_rhs(x: np.ndarray, u: np.ndarray, wheelbase: float) -> np.ndarray:
    """``xdot`` (..., 4) of the bicycle for states ``x`` (..., 4), inputs ``u`` (..., 2)."""
    th, v = x[..., 2], x[..., 3]
    return np.stack([v * np.cos(th), v * np.sin(th), v * u[..., 0] / wheelbase, u[..., 1]],
                    axis=-1)


def step_average_velocity(theta: np.ndarray, v: np.ndarray, tan_phi: np.ndarray,
                          a: np.ndarray, wheelbase: np.ndarray | float, dt: float
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Step-average velocities of the bicycle under constant ``(tan phi, a)``.

    Args:
        theta, v, tan_phi, a: Heading [rad], speed [m/s], input (k,) each.
        wheelbase: L, in [m] (scalar or (k,)).
        dt: Step, in [s].

    Returns:
        ``(vx, vy, omega)`` (k,) each: ``(p(t+dt) - p(t)) / dt`` (Simpson's
        rule on ``v(s) (cos theta(s), sin theta(s))`` at ``s = 0, dt/2, dt``)
        and the exact ``(theta(t+dt) - theta(t)) / dt``
        (:func:`mjcbf.vehicles.car_laws.step_average`).
    """
    f = as_f64
    theta = f(theta)
    L = f(np.broadcast_to(wheelbase, theta.shape))
    out = car_laws.step_average(theta, f(v), f(tan_phi), f(a), L, float(dt))
    return out[0], out[1], out[2]


class BicycleCar(Vehicle):
    """Kinematic bicycle cars (see the module docstring)."""

    name = "bicycle"
    param_sections = (Limits, Task, CarModel, CarReference)
    nu = 2
    model_file = "bicycle_car.xml"
    forward_only: bool = True
    """Speeds are >= 0 (:meth:`with_velocity_noise` keeps them so)."""
    bicycle_barrier = True

    def __init__(self, model: mujoco.MjModel, prefixes: Sequence[str],
                 params: Sequence[Params]):
        super().__init__(model, prefixes, params)
        self.qx = self.joint_qpos("x")
        self.qy = self.joint_qpos("y")
        self.qth = self.joint_qpos("yaw")
        self.dx = self.joint_qvel("x")
        self.dy = self.joint_qvel("y")
        self.dth = self.joint_qvel("yaw")
        self.a_vx = self.actuator("vx")
        self.a_vy = self.actuator("vy")
        self.a_wz = self.actuator("wz")
        self.a_speed = self.actuator("speed")
        self.act_speed = model.actuator_actadr[self.a_speed]
        self.dt = float(model.opt.timestep)
        i64 = as_i64
        self._io = tuple(i64(x) for x in (self.qth, self.act_speed, self.a_speed, self.a_vx,
                                          self.a_vy, self.a_wz))
        # Dead-beat velocity servos for this world's time step (see module doc).
        body = model.jnt_bodyid[self._ids(mujoco.mjtObj.mjOBJ_JOINT, "x")]
        for act, gain in ((self.a_vx, model.body_mass[body]), (self.a_vy, model.body_mass[body]),
                          (self.a_wz, model.body_inertia[body, 2])):
            model.actuator_gainprm[act, 0] = gain / self.dt
            model.actuator_biasprm[act, 2] = -gain / self.dt
        self._init_params()

    def _init_params(self) -> None:
        """Per-agent parameter arrays (k,) of the car laws."""
        self.u_max = params_array(self.params, "u_max")
        self.v_max = params_array(self.params, "v_max")
        self.v_pref = params_array(self.params, "v_pref")
        self.steer_max = params_array(self.params, "steer_max")
        self.L = params_array(self.params, "wheelbase")
        self.p_steer = params_array(self.params, "p_steer")
        self.p_speed = params_array(self.params, "p_speed")
        self.d_speed = params_array(self.params, "d_speed")
        self._prev_dist: np.ndarray | None = None
        f = as_f64
        self._law_params = tuple(f(x) for x in (self.steer_max, self.u_max, self.p_steer,
                                                self.v_pref, self.p_speed, self.d_speed))
        # The input set's constants (the parameters do not change after this).
        box = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
        self._G_in = frozen(np.broadcast_to(box, (self.k, 4, 2)))
        self._h_in = frozen(np.stack([self.steer_max, self.steer_max, self.u_max, self.u_max],
                                      axis=1))
        self._G_spd: dict[float, np.ndarray] = {}
        signs = np.array([[1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0]])
        scale = np.stack([self.steer_max, self.u_max], axis=1)
        self._verts = frozen(signs[None, :, :] * scale[:, None, :])

    @classmethod
    def default_params(cls) -> Params:
        return car_params()

    @classmethod
    def build_mjcf(cls, spec: AgentSpec, params: Params, *, rgba: Sequence[float],
                   z: float) -> mjcf.RootElement:
        root = mjcf.from_path(str(cls.model_path()))
        body = root.find("body", "body")
        body.pos = [0.0, 0.0, z]
        body.inertial.mass = MASS
        body.inertial.diaginertia = [IZZ, IZZ, IZZ]
        geom = root.find("geom", "collision")
        geom.size = [spec.radius]
        geom.rgba = [rgba[0], rgba[1], rgba[2], 0.25]
        scale_visual(root, spec.radius, z, rgba)
        speed = root.find("actuator", "speed")
        speed.ctrlrange = [-params.u_max, params.u_max]
        speed.actrange = [0.0, params.v_max]
        return root

    # -- state ----------------------------------------------------------------------

    def set_initial_state(self, data: mujoco.MjData, specs: Sequence[AgentSpec]) -> None:
        pos = np.array([s.position for s in specs])
        th = np.array([heading_of(s) for s in specs])
        vel = np.array([s.velocity for s in specs])
        # The initial speed is the velocity's component along the heading (forward only).
        v0 = np.clip(vel[:, 0] * np.cos(th) + vel[:, 1] * np.sin(th), 0.0, self.v_max)
        data.qpos[self.qx] = pos[:, 0]
        data.qpos[self.qy] = pos[:, 1]
        data.qpos[self.qth] = th
        data.qvel[self.dx] = v0 * np.cos(th)
        data.qvel[self.dy] = v0 * np.sin(th)
        data.qvel[self.dth] = 0.0
        data.act[self.act_speed] = v0
        self._prev_dist = None
        # A passive car has no controller: zero input holds its speed and heading.
        self.write_ctrl(data, np.zeros((self.k, 2)), np.arange(self.k))

    def read_state(self, data: mujoco.MjData) -> np.ndarray:
        X = np.empty((self.k, 4))
        X[:, 0] = data.qpos[self.qx]
        X[:, 1] = data.qpos[self.qy]
        X[:, 2] = data.qpos[self.qth]
        X[:, 3] = data.act[self.act_speed]
        return X

    def point_dynamics(self, X: np.ndarray) -> PointDynamics:
        """``p`` (k, 2), ``v = v (cos, sin)``, drift 0 and
        ``B = [[-(v^2/L) sin, cos], [(v^2/L) cos, sin]]`` (the module
        docstring; compiled: :func:`mjcbf.vehicles.car_laws.point_dynamics`)."""
        self._check_group(X)
        f = as_f64
        p, V, B = car_laws.point_dynamics(f(X), f(self.L))
        return PointDynamics(p, V, np.zeros((X.shape[0], 2)), B)

    def with_velocity_noise(self, X: np.ndarray, dv: np.ndarray) -> np.ndarray:
        """Heading and speed of the velocity ``w = v (cos, sin) + dv``.

        A car has no side slip, so its velocity fixes its heading: the state
        gets ``theta' = atan2(w)`` (unwrapped next to ``theta``) and speed
        ``|w|``, i.e. exactly ``w``. A forward-only car (:attr:`forward_only`)
        always takes ``|w| >= 0``; otherwise the pair ``(theta', +-|w|)``
        closer to ``theta`` (a car rolling back keeps facing forward). For
        ``w = 0`` the heading stays. Rows with ``dv = 0`` are returned as given.
        """
        X = np.asarray(X, dtype=float)
        th, v = X[:, 2], X[:, 3]
        w = np.stack([v * np.cos(th), v * np.sin(th)], axis=1) + dv
        norm = np.hypot(w[:, 0], w[:, 1])
        phi = np.arctan2(w[:, 1], w[:, 0])
        speed = norm
        if not self.forward_only:
            back = w[:, 0] * np.cos(th) + w[:, 1] * np.sin(th) < 0.0
            phi = np.where(back, phi + np.pi, phi)
            speed = np.where(back, -norm, norm)
        turn = np.angle(np.exp(1j * (phi - th)))                 # in (-pi, pi]
        Y = X.copy()
        moved = np.any(np.broadcast_to(dv, w.shape) != 0.0, axis=1)
        Y[:, 2] = np.where(moved & (norm > 0.0), th + turn, th)
        Y[:, 3] = np.where(moved, speed, v)
        return Y

    # -- inputs ---------------------------------------------------------------------

    def input_rows(self, X: np.ndarray, dt: float) -> InputRows:
        """The steering and acceleration box, and ``0 <= v + a dt <= v_max``
        on the next-step speed (the box and the speed rows' normals are
        shared read-only arrays)."""
        self._check_group(X)
        G_spd = self._G_spd.get(dt)
        if G_spd is None:
            G_spd = self._G_spd[dt] = frozen(
                np.broadcast_to(np.array([[0.0, dt], [0.0, -dt]]), (self.k, 2, 2)))
        v = X[:, 3]
        h_spd = np.empty((X.shape[0], 2))
        h_spd[:, 0] = self.v_max - v
        h_spd[:, 1] = v
        return InputRows(self._G_in, self._h_in, G_spd, h_spd)

    def input_vertices(self, X: np.ndarray) -> np.ndarray:
        """The box's corners (k, 4, 2) (shared, read-only)."""
        self._check_group(X)
        return self._verts

    def reference(self, X: np.ndarray, goals: np.ndarray, dt: float) -> np.ndarray:
        """The authors' car law (reference notes, section 4), made explicit.

        * Steering: ``tan(phi_ref) = p_steer * tan(angle)`` with ``angle`` the
          signed angle from the heading to the goal direction; for
          ``|angle| >= pi/2`` (goal behind) full lock toward the goal instead
          of ``tan``'s sign flip; clipped to ``+-steer_max``.
        * Speed: target ``v_t = min(v_pref, p_speed * dist)`` and
          ``a_ref = (v_t - v) [1/s] + d_speed * d(dist)/dt``, clipped to
          ``+-u_max``. The D term (``d(dist)/dt`` is about ``-v`` when driving
          at the goal) damps, so the cruise speed settles near
          ``v_pref / (1 + d_speed)``. The first step has no D kick.
        """
        self._check_group(X)
        f = as_f64
        prev = self._prev_dist
        has_prev = prev is not None and prev.shape == (X.shape[0],)
        U, dist = car_laws.reference(f(X), f(goals), f(prev) if has_prev else _NO_PREV,
                                     has_prev, *self._law_params, float(dt))
        self._prev_dist = dist
        return U

    def brake(self, X: np.ndarray) -> np.ndarray:
        """Straight wheels, strongest deceleration that stops at ``v = 0``."""
        self._check_group(X)
        a = -np.minimum(self.u_max, np.maximum(X[:, 3], 0.0) / self.dt)
        return np.stack([np.zeros(self.k), a], axis=1)

    def write_ctrl(self, data: mujoco.MjData, U: np.ndarray, rows: np.ndarray) -> None:
        """``U`` (k', 2) = ``(tan phi, a)`` becomes the speed actuator's ``a`` and
        the step-average velocity commands of the pose servos."""
        f = as_f64
        car_laws.write_ctrl(data.qpos, data.act, data.ctrl, as_i64(rows), f(U), *self._io,
                            f(self.u_max), f(self.v_max), f(self.steer_max), f(self.L), self.dt)


def scale_visual(root: mjcf.RootElement, radius: float, z: float,
                 rgba: Sequence[float]) -> None:
    """Scale the car drawing of a car MJCF to ``radius`` and put it near the floor.

    The drawing's geoms (``chassis``, ``heading``, ``wheel_*``) are visual only;
    they sit at height ``0.3 radius`` above the floor while the collision
    sphere's centre is at ``z``.
    """
    lift = min(0.3 * radius, z) - z
    for g in root.find_all("geom"):
        if g.name == "collision":
            continue
        g.size = [s * radius for s in g.size]
        g.pos = [g.pos[0] * radius, g.pos[1] * radius, g.pos[2] * radius + lift]
        if g.name == "chassis":
            g.rgba = list(rgba)
