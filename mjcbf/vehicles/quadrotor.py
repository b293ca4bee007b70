"""A Crazyflie-class quadrotor: CBF-VO plans a point, a geometric controller flies it.

**Class** (``models/quadrotor.xml``): mass :data:`MASS` = 0.03 kg, inertia
:data:`INERTIA` = diag(1.4e-5, 1.4e-5, 2.2e-5) kg m^2, X frame with 0.046 m
arms, four rotors of at most :data:`F_MAX` = 0.15 N each (thrust-to-weight
2.04), yaw reaction torque :data:`K_YAW` = 0.006 m times the thrust. Gravity
is on (:attr:`Quadrotor.needs_gravity`); the frame box rests on the floor.

**Cascade**: CBF-VO sees the 3-D double integrator of the centre of mass
(``p, v`` (k, 3), ``a = 0``, ``B = I``): the input ``u`` (k, 3) is the
commanded acceleration in [m/s^2]. :meth:`Quadrotor.write_ctrl` turns it into
rotor thrusts with the geometric attitude controller on SO(3) of T. Lee,
M. Leok and N. H. McClamroch, "Geometric tracking control of a quadrotor UAV
on SE(3)", CDC 2010 (their eqs. (15)-(16) with ``Omega_d = 0``): thrust vector
``F = m (u + g e3)``, desired attitude from ``b3d = F / |F|`` and yaw 0,
moment ``-kR eR - kW Omega + Omega x J Omega``, collective ``F . R e3``, then
the X mixer inverted and each rotor clipped to ``[0, F_MAX]``. The loop has no
control decimation (one controller call per MuJoCo step), so the attitude
loop runs at the scene's timestep: the gains give a 20 rad/s roll/pitch
bandwidth. The quad scenes use 0.01 s (``omega dt = 0.2``); quad8 also flies
at 0.02 and 0.03 s, and at 0.05 s (``omega dt = 1``) the attitude loop is
unstable (tilts past 90 degrees, floor crashes). ``zoh_exact`` is False: the rigid body lags the point model,
and the mismatch is measured (:func:`quadrotor_metrics`).

**Input set**: the geodesic polyhedron of :mod:`.double_integrator_3d`
inscribed in the ball ``|u| <= a_max`` with
``a_max = min(u_max, g sin(tilt_max), (1 - HEADROOM) 4 F_MAX / m - g)``: for
every ``u`` in that ball the thrust vector ``u + g e3`` is tilted by at most
``asin(a_max / g) <= tilt_max`` and needs at most ``g + a_max`` of thrust per
unit mass, which leaves :data:`HEADROOM` of the rotors' total for the attitude
moments. So the polytope lies inside the thrust- and tilt-achievable set
(conservative: the true set is a cone cut by a sphere around ``-g e3``).

**Take-off**: an agent that starts on the floor climbs vertically
(reference ``P (v_pref e3 - v)``) until it is :data:`TAKEOFF_HEIGHT` above its
start, then follows the double integrator's PD law to its goal; from then on
any contact of its frame with the floor is a *crash*.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import mujoco
import numpy as np
from dm_control import mjcf

from ..errors import ParameterError
from ..params import Params
from ..spec import AgentSpec
from . import quad_laws
from .base import Vehicle, as_f64, as_i64, params_array
from .double_integrator_3d import DoubleIntegrator3D

G = 9.81
"""Gravity, in [m/s^2] (the scene's gravity when a vehicle needs it)."""
MASS = 0.03
"""Mass, in [kg]."""
INERTIA = np.array([1.4e-5, 1.4e-5, 2.2e-5])
"""Principal inertia, in [kg m^2]."""
ARM = 0.046
"""Distance of a rotor from the centre, in [m]."""
F_MAX = 0.15
"""Largest thrust of one rotor, in [N]."""
K_YAW = 0.006
"""Yaw reaction torque per unit thrust, in [m]."""
HEADROOM = 0.2
"""Share of the total thrust kept for the attitude moments."""
TAKEOFF_HEIGHT = 0.3
"""Vertical climb before heading for the goal, in [m]."""
BOX_CORNER = math.sqrt(2 * 0.06 ** 2 + 0.02 ** 2)
"""Distance of the frame box's corners from the centre, in [m]."""
OMEGA_RP, OMEGA_YAW, ZETA = 20.0, 6.0, 0.9
"""Attitude loop natural frequencies (roll/pitch, yaw) in [rad/s] and damping."""


def rotations(quat: np.ndarray) -> np.ndarray:
    """Rotation matrices (k, 3, 3) of unit quaternions ``(w, x, y, z)`` (k, 4)
    (:func:`mjcbf.vehicles.quad_laws.rotations`)."""
    return quad_laws.rotations(as_f64(quat))


def mixer() -> np.ndarray:
    """``A`` (4, 4) with ``(T, Mx, My, Mz) = A f`` for rotor thrusts ``f`` (4,)
    in [N] (rotor sites and gears of ``models/quadrotor.xml``)."""
    d = ARM / math.sqrt(2.0)
    x = np.array([d, -d, -d, d])
    y = np.array([d, d, -d, -d])
    spin = np.array([1.0, -1.0, 1.0, -1.0])
    return np.stack([np.ones(4), y, -x, K_YAW * spin])


MIX_INV = np.linalg.inv(mixer())
_INERTIA = as_f64(INERTIA)


def achievable_accel(tilt_max: float, u_max: float = math.inf) -> float:
    """``a_max`` in [m/s^2]: the radius of the ball of commanded accelerations
    kept inside the tilt limit ``tilt_max`` [rad] and the thrust budget."""
    return min(u_max, G * math.sin(tilt_max), (1 - HEADROOM) * 4 * F_MAX / MASS - G)


class Quadrotor(DoubleIntegrator3D):
    """Quadrotors (see the module docstring). State ``X`` (k, 13):
    position (3), velocity (3) in the world frame, attitude quaternion
    ``(w, x, y, z)`` (4), body angular velocity (3).

    Class attributes ``tilt_max`` (the planner's tilt limit, sets the input
    polytope) and ``tilt_ctrl`` (the attitude controller's clip on the
    commanded tilt; ``None``: ``tilt_max``), in [deg]. A subclass registered
    under another name with a smaller ``tilt_ctrl`` flies a planner that
    believes in more acceleration than the vehicle delivers."""

    name = "quadrotor"
    dim = 3
    nu = 3
    zoh_exact = False
    within_radius = True  # the frame box's corners are BOX_CORNER < radius from the centre
    needs_gravity = True
    model_file = "quadrotor.xml"
    tilt_max: float = 30.0
    tilt_ctrl: float | None = None

    def __init__(self, model: mujoco.MjModel, prefixes: Sequence[str],
                 params: Sequence[Params]):
        Vehicle.__init__(self, model, prefixes, params)
        self.q = np.stack([self.joint_qpos(a) for a in "xyz"], axis=1)    # (k, 3)
        self.dq = np.stack([self.joint_qvel(a) for a in "xyz"], axis=1)   # (k, 3)
        self.qrot = self.joint_qpos("rot")[:, None] + np.arange(4)        # (k, 4)
        self.drot = self.joint_qvel("rot")[:, None] + np.arange(3)        # (k, 3)
        self.act = np.stack([self.actuator(f"rotor{i}") for i in range(1, 5)], axis=1)
        self.box = self._ids(mujoco.mjtObj.mjOBJ_GEOM, "collision")
        self.floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        tilt = math.radians(self.tilt_max)
        self.u_max = np.array([achievable_accel(tilt, u) for u in
                               params_array(self.params, "u_max")])
        self.tan_ctrl = math.tan(math.radians(self.tilt_ctrl if self.tilt_ctrl is not None
                                              else self.tilt_max))
        self._point_model()
        k = self.k
        self.kR = INERTIA * np.array([OMEGA_RP, OMEGA_RP, OMEGA_YAW]) ** 2
        self.kW = INERTIA * 2 * ZETA * np.array([OMEGA_RP, OMEGA_RP, OMEGA_YAW])
        self._qrot, self._drot, self._dq = as_i64(self.qrot), as_i64(self.drot), as_i64(self.dq)
        self.z_start = np.zeros(k)
        self.airborne = np.zeros(k, dtype=bool)
        self._reset_stats()

    def _reset_stats(self) -> None:
        k = self.k
        self.stats: dict[str, np.ndarray] = {
            "track_sum": np.zeros(k), "track_n": np.zeros(k, dtype=np.int64),
            "track_max": np.zeros(k), "tilt_max_deg": np.zeros(k),
            "crashes": np.zeros(k, dtype=np.int64), "thrust_saturated": np.zeros(k, dtype=np.int64)}
        self.track_errors: list[np.ndarray] = []
        self._u_prev = np.full((k, 3), np.nan)
        self._v_prev = np.zeros((k, 3))
        self._t_prev = np.full(k, -np.inf)
        self._on_floor = np.zeros(k, dtype=bool)

    @classmethod
    def default_params(cls) -> Params:
        return Params(u_max=4.0, v_max=1.0, v_pref=0.6, p_gain=3.0, d_gain=0.5,
                      goal_tolerance=0.1)

    @classmethod
    def build_mjcf(cls, spec: AgentSpec, params: Params, *, rgba: Sequence[float],
                   z: float) -> mjcf.RootElement:
        """The quadrotor; ``z`` is not used (the z slide sets the height)."""
        if spec.radius < BOX_CORNER:
            raise ParameterError(f"radius: a quadrotor's frame needs radius >= "
                                 f"{BOX_CORNER:.3f} m, got {spec.radius}")
        root = mjcf.from_path(str(cls.model_path()))
        root.find("geom", "collision").rgba = [rgba[0], rgba[1], rgba[2], 0.15]
        root.find("geom", "hub").rgba = list(rgba)
        return root

    def set_initial_state(self, data: mujoco.MjData, specs: Sequence[AgentSpec]) -> None:
        data.qpos[self.q] = np.array([s.position for s in specs], dtype=float)
        data.qvel[self.dq] = np.array([s.velocity for s in specs], dtype=float)
        data.qpos[self.qrot] = [1.0, 0.0, 0.0, 0.0]
        data.qvel[self.drot] = 0.0
        self.z_start = np.array([s.position[2] for s in specs], dtype=float)
        # On the floor the box's centre is 0.02 m up; higher starts are in flight.
        self.airborne = self.z_start > 0.05
        self._prev_err = None
        self._reset_stats()

    def read_state(self, data: mujoco.MjData) -> np.ndarray:
        X = np.empty((self.k, 13))
        X[:, 0:3] = data.qpos[self.q]
        X[:, 3:6] = data.qvel[self.dq]
        X[:, 6:10] = data.qpos[self.qrot]
        X[:, 10:13] = data.qvel[self.drot]
        return X

    def reference(self, X: np.ndarray, goals: np.ndarray, dt: float) -> np.ndarray:
        """The double integrator's PD law, after a vertical take-off climb."""
        X = np.asarray(X, dtype=float)
        self.airborne |= X[:, 2] >= self.z_start + TAKEOFF_HEIGHT
        u = super().reference(X, goals, dt)
        climb = ~self.airborne
        if climb.any():
            v = X[climb, 3:6]
            up = np.zeros_like(v)
            up[:, 2] = self.v_pref[climb]
            u[climb] = np.clip(self.p_gain[climb, None] * (up - v),
                               -self.u_max[climb, None], self.u_max[climb, None])
        return u

    def attitude(self, data: mujoco.MjData, U: np.ndarray, rows: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Rotor thrusts (k', 4) in [N] tracking accelerations ``U`` (k', 3),
        and the rotation matrices (k', 3, 3) they were computed from."""
        # (compiled: the numpy form's operations, quad_laws; the mixer's product is numpy's)
        TM, R = quad_laws.attitude(data.qpos, data.qvel, self._qrot, self._drot, as_i64(rows),
                                   as_f64(U), self.tan_ctrl, as_f64(self.kR), as_f64(self.kW),
                                   _INERTIA, MASS, G)
        return TM @ MIX_INV.T, R

    def write_ctrl(self, data: mujoco.MjData, U: np.ndarray, rows: np.ndarray) -> None:
        """Rotor thrusts from the commanded accelerations ``U`` (k', 3) in
        [m/s^2] (module docstring); also updates :attr:`stats`."""
        rows = np.asarray(rows, dtype=np.int64)
        f, R = self.attitude(data, U, rows)
        fc = np.clip(f, 0.0, F_MAX)
        data.ctrl[self.act[rows]] = fc
        self._update_stats(data, np.asarray(U, dtype=float), rows, R,
                           np.any(np.abs(fc - f) > 1e-12, axis=1))

    def _update_stats(self, data: mujoco.MjData, U: np.ndarray, rows: np.ndarray,
                      R: np.ndarray, saturated: np.ndarray) -> None:
        """Tracking error in flight (the achieved acceleration over the last
        step against its command; the floor's reaction is not the rotors'
        doing), tilt, crashes and saturations (:func:`.quad_laws.flight_stats`)."""
        st = self.stats
        sat = np.ascontiguousarray(saturated, dtype=np.bool_)
        err = quad_laws.flight_stats(
            data.qvel, self._dq, rows, as_f64(U), R, sat, self._floor_contacts(data),
            float(data.time), float(self.model.opt.timestep),
            self.airborne, self._on_floor, self._t_prev, self._u_prev, self._v_prev,
            st["track_sum"], st["track_n"], st["track_max"], st["tilt_max_deg"], st["crashes"],
            st["thrust_saturated"])
        if err.shape[0]:
            self.track_errors.append(err)

    def _floor_contacts(self, data: mujoco.MjData) -> np.ndarray:
        """Mask (k,) of agents whose frame touches the floor."""
        out = np.zeros(self.k, dtype=bool)
        if self.floor < 0 or data.ncon == 0:
            return out
        g = data.contact.geom[:data.ncon]
        other = np.where(g[:, 0] == self.floor, g[:, 1],
                         np.where(g[:, 1] == self.floor, g[:, 0], -1))
        out[np.isin(self.box, other)] = True
        return out


def quadrotor_metrics(record: Any) -> dict[str, Any] | None:
    """``metrics.json["quadrotor"]`` of a run with quadrotors, else ``None``:
    tracking error between commanded and achieved acceleration in flight
    (``track_err_mean``, ``track_err_p95``, ``track_err_max``, in [m/s^2]), ``tilt_max_deg``,
    ``crashes`` (floor contact onsets after take-off), ``thrust_saturated_steps``
    (agent-steps with a rotor clipped), ``a_max`` (the input ball's radius)."""
    quads = [g.vehicle for g in record.world.groups if isinstance(g.vehicle, Quadrotor)]
    if not quads:
        return None
    s = {key: np.concatenate([q.stats[key] for q in quads]) for key in quads[0].stats}
    n = int(s["track_n"].sum())
    errs = np.concatenate([e for q in quads for e in q.track_errors] or [np.zeros(0)])
    return {"track_err_mean": float(s["track_sum"].sum() / n) if n else None,
            "track_err_p95": float(np.percentile(errs, 95)) if errs.size else None,
            "track_err_max": float(s["track_max"].max()),
            "tilt_max_deg": float(s["tilt_max_deg"].max()),
            "crashes": int(s["crashes"].sum()),
            "thrust_saturated_steps": int(s["thrust_saturated"].sum()),
            "a_max": float(min(q.u_max.min() for q in quads))}


__all__ = ["Quadrotor", "quadrotor_metrics", "achievable_accel", "mixer", "rotations",
           "MASS", "INERTIA", "F_MAX", "K_YAW", "TAKEOFF_HEIGHT"]
