"""Wheeled car with Ackermann steering and rear-wheel drive (models/ackermann_car.xml).

A real rigid-body car on a free joint: a chassis, two steered front wheels
(steering hinges driven by position actuators) and two driven rear wheels
(torque motors), all rolling on the floor through MuJoCo's tyre friction
(``needs_gravity = True``: the scene gets gravity). Nothing constrains it to
the bicycle model; MuJoCo integrates the rigid-body dynamics with contacts.

**The controller still plans with the kinematic bicycle** (the same rows,
reference law and input set as :class:`~mjcbf.vehicles.bicycle.BicycleCar`),
reading its state from ``MjData``:

* ``p`` = the midpoint of the rear axle (chassis frame origin, where the
  bicycle model has no side slip), ``theta`` = yaw of the chassis quaternion,
  ``v`` = chassis velocity along the heading (forward speed; may be slightly
  negative when the car rolls back);
* the wheelbase ``L`` used by the planner is the car's geometric wheelbase
  (0.7 x radius, read from the compiled model; ``params.wheelbase`` is not
  used by this vehicle).

**Commands to ctrl**: ``tan(phi)`` becomes the two front-wheel angles of the
Ackermann geometry about the rear axle (inner wheel turns more):
``delta_l,r = atan2(L tan(phi), L -+ (w/2) tan(phi))``; ``a`` becomes the rear
motors' torque, ``gear = (r / 2) (M + sum_wheels I_spin / r^2)`` per wheel so that
the car accelerates at ``a`` while its tyres do not slip.

The mismatch with the planning model is real: steering lag of the servos,
tyre slip (side slip at speed and full lock exceeds the friction limit:
``v^2 tan(phi) / L`` reaches 8 m/s^2 at 2 m/s vs ``mu g = 9.8 m/s^2``
shared by four wheels), roll and pitch, and a drive that is open-loop in
torque. Collisions are counted on the chassis hull only (the geom
``collision``); wheels touch the floor and other wheels but are inside the
hull's plan-view footprint.
"""

from __future__ import annotations

import warnings
from typing import Sequence

import mujoco
import numpy as np
from dm_control import mjcf

from ..params import Params
from ..spec import AgentSpec
from . import car_laws
from .base import InputRows, Vehicle, as_f64, as_i64
from .bicycle import BicycleCar, car_params, heading_of

DESIGN_RADIUS = 1.0
"""Agent radius the MJCF file is drawn for, in [m]; lengths scale with the radius."""
WHEEL_RADIUS = 0.2
"""Wheel radius at the design radius, in [m]."""
STEER_MAX = 1.0
"""Default bound on tan(phi) of the wheeled car (dimensionless)."""
SMALL_RADIUS = 0.7
"""Below this agent radius, in [m], the builder warns: at 0.5 m, 8 cars on the
5 m circle diverged with dt = 0.05 s and swapped cleanly with dt = 0.01 s."""
MAX_WHEEL_ANGLE = 1.5
"""Range of the steering joints, in [rad]."""


class AckermannCar(BicycleCar):
    """Wheeled cars planned with the bicycle model (see the module docstring)."""

    name = "ackermann"
    nu = 2
    model_file = "ackermann_car.xml"
    collision_geoms = ("collision",)
    needs_gravity = True
    forward_only = False    # its measured speed may be slightly negative (rolling back)

    def __init__(self, model: mujoco.MjModel, prefixes: Sequence[str],
                 params: Sequence[Params]):
        Vehicle.__init__(self, model, prefixes, params)
        self.dt = float(model.opt.timestep)
        self.qx, self.qy, self.qz = (self.joint_qpos(n) for n in ("x", "y", "z"))
        self.dx, self.dy, self.dz = (self.joint_qvel(n) for n in ("x", "y", "z"))
        self.qrot = self.joint_qpos("rot")                  # (k,) quaternion w x y z
        self.drot = self.joint_qvel("rot")                  # (k,) angular velocity (3)
        self.a_fl = self.actuator("steer_fl")
        self.a_fr = self.actuator("steer_fr")
        self.a_rl = self.actuator("drive_rl")
        self.a_rr = self.actuator("drive_rr")
        self.spin = [self.joint_qvel(f"spin_{w}") for w in ("fl", "fr", "rl", "rr")]
        self._init_params()
        # Geometry from the compiled model (scaled by the radius at build time).
        chassis = self._ids(mujoco.mjtObj.mjOBJ_BODY, "chassis")
        front = self._ids(mujoco.mjtObj.mjOBJ_BODY, "front_left")
        wheel = self._ids(mujoco.mjtObj.mjOBJ_GEOM, "wheel_rl")
        self.L = model.body_pos[front, 0].copy()               # wheelbase (k,)
        self.half_track = model.body_pos[front, 1].copy()      # (k,)
        self.r_wheel = model.geom_size[wheel, 0].copy()        # (k,)
        # Subtree mass of the car and the wheels' spin inertia (about their axle).
        total = model.body_subtreemass[chassis]
        spin_inertia = np.zeros(self.k)
        for w in ("fl", "fr", "rl", "rr"):
            body = self._ids(mujoco.mjtObj.mjOBJ_BODY, f"wheel_{w}")
            spin_inertia += model.body_inertia[body, 1]
        gear = 0.5 * self.r_wheel * (total + spin_inertia / self.r_wheel ** 2)
        for act in (self.a_rl, self.a_rr):
            model.actuator_gear[act, 0] = gear
        i64 = as_i64
        self._state_io = tuple(i64(x) for x in (self.qx, self.qy, self.qrot, self.dx, self.dy))
        self._ctrl_io = tuple(i64(x) for x in (self.a_fl, self.a_fr, self.a_rl, self.a_rr))

    @classmethod
    def default_params(cls) -> Params:
        """The authors' car configuration, but ``steer_max = 1`` (45 degrees of
        bicycle steering): at 2 the inner front wheel of this geometry would
        have to turn 90 degrees (turning radius = half the track)."""
        return car_params().replace(steer_max=STEER_MAX)

    @classmethod
    def build_mjcf(cls, spec: AgentSpec, params: Params, *, rgba: Sequence[float],
                   z: float) -> mjcf.RootElement:
        root = mjcf.from_path(str(cls.model_path()))
        s = spec.radius / DESIGN_RADIUS
        for body in root.find_all("body"):
            if body.pos is not None:
                body.pos = [c * s for c in body.pos]
        for geom in root.find_all("geom"):
            if geom.size is not None:
                geom.size = [c * s for c in geom.size]
            if geom.pos is not None:
                geom.pos = [c * s for c in geom.pos]
        # Lengths scale with s; the chassis mass with s^3 and its inertia with
        # s^5. The wheels and steering parts keep their mass and inertia: scaled
        # down too (s^3, s^5) they made the contact solver unstable at radius
        # 0.5 m (the car rolled over braking in a turn, measured at dt = 0.01
        # and 0.05 s). Gravity and contact softness do not scale at all, so the
        # car is validated at the design radius; see SMALL_RADIUS.
        if s < SMALL_RADIUS / DESIGN_RADIUS:
            warnings.warn(f"ackermann: agent radius {spec.radius:g} m; the wheeled car is "
                          f"validated at {DESIGN_RADIUS:g} m; below {SMALL_RADIUS:g} m use "
                          f"timestep <= 0.01 s (unstable at 0.05 s, measured at 0.5 m)",
                          stacklevel=2)
        for body in root.find_all("body"):
            if body.inertial is not None and body.name == "chassis":
                body.inertial.mass = body.inertial.mass * s ** 3
                body.inertial.diaginertia = [c * s ** 5 for c in body.inertial.diaginertia]
        wheel_class = root.find("default", "wheel")
        wheel_class.geom.size = [c * s for c in wheel_class.geom.size]
        chassis_z = WHEEL_RADIUS * s
        hull = root.find("geom", "collision")
        # Hull centred at the shared collision height z, from 5 cm x s above the floor.
        half_h = max(z - 0.05 * s, 0.1 * s)
        hull.pos = [hull.pos[0], hull.pos[1], z - chassis_z]
        hull.size = [hull.size[0], hull.size[1], half_h]
        hull.rgba = [rgba[0], rgba[1], rgba[2], 0.2]
        root.find("geom", "body").rgba = list(rgba)
        for name in ("drive_rl", "drive_rr"):
            root.find("actuator", name).ctrlrange = [-params.u_max, params.u_max]
        return root

    # -- state ----------------------------------------------------------------------

    def set_initial_state(self, data: mujoco.MjData, specs: Sequence[AgentSpec]) -> None:
        for n, spec in enumerate(specs):
            th = heading_of(spec)
            c, s = np.cos(th), np.sin(th)
            v0 = max(0.0, spec.velocity[0] * c + spec.velocity[1] * s)
            data.qpos[[self.qx[n], self.qy[n], self.qz[n]]] = [spec.position[0],
                                                               spec.position[1],
                                                               0.0]
            q = self.qrot[n]
            data.qpos[q:q + 4] = [np.cos(th / 2), 0.0, 0.0, np.sin(th / 2)]
            data.qvel[[self.dx[n], self.dy[n], self.dz[n]]] = [v0 * c, v0 * s, 0.0]
            data.qvel[self.drot[n]:self.drot[n] + 3] = 0.0
            for dof in self.spin:
                data.qvel[dof[n]] = v0 / self.r_wheel[n]
        self.write_ctrl(data, np.zeros((self.k, 2)), np.arange(self.k))
        self._prev_dist = None

    def read_state(self, data: mujoco.MjData) -> np.ndarray:
        """``(x, y, yaw, forward speed)`` (k, 4) of the chassis
        (:func:`mjcbf.vehicles.car_laws.wheeled_state`)."""
        return car_laws.wheeled_state(data.qpos, data.qvel, *self._state_io)

    def input_rows(self, X: np.ndarray, dt: float) -> InputRows:
        # A car rolling back slightly (v < 0) may still be asked for a >= 0.
        Xc = X.copy()
        Xc[:, 3] = np.maximum(X[:, 3], 0.0)
        return super().input_rows(Xc, dt)

    # -- commands ---------------------------------------------------------------------

    def steering_angles(self, tan_phi: np.ndarray, rows: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
        """Front-left and front-right wheel angles (k',) each, in [rad], for
        ``tan(phi)`` (k',) of the group's agents ``rows`` (k',)."""
        f = as_f64
        out = car_laws.wheel_angles(f(tan_phi), f(self.L[rows]), f(self.half_track[rows]),
                                    MAX_WHEEL_ANGLE)
        return out[0], out[1]

    def write_ctrl(self, data: mujoco.MjData, U: np.ndarray, rows: np.ndarray) -> None:
        """``U`` (k', 2) = ``(tan phi, a)`` becomes the two front-wheel angles
        and the rear motors' torque (see the module docstring)."""
        f = as_f64
        car_laws.wheeled_ctrl(data.ctrl, as_i64(rows), f(U), *self._ctrl_io,
                              f(self.steer_max), f(self.u_max), f(self.L), f(self.half_track),
                              MAX_WHEEL_ANGLE)

    def brake(self, X: np.ndarray) -> np.ndarray:
        """Straight wheels, full braking torque while rolling forward."""
        self._check_group(X)
        a = -np.where(X[:, 3] > 0.0, self.u_max, 0.0)
        return np.stack([np.zeros(X.shape[0]), a], axis=1)

