"""A new vehicle registered from outside the package runs through a scene.

The toy is a unicycle (differential drive): state (x, y, theta, v), input
u = (a, omega), so the reference point's acceleration is
dv/dt = a (cos, sin) + v omega (-sin, cos): linear in u with
B = [[cos, -v sin], [sin, v cos]]. Its MJCF is written inline; MuJoCo
integrates it with dead-beat velocity actuators on slide x, slide y and hinge
yaw, as the bicycle car does.
"""

from __future__ import annotations

import numpy as np
import pytest
from dm_control import mjcf

import mjcbf  # noqa: F401
from mjcbf.vehicles import VEHICLES, Vehicle, register_vehicle, vehicle_names
from mjcbf.params import Params
from mjcbf.scene import load_scene
from mjcbf.sim import run

TOY_XML = """
<mujoco model="unicycle">
  <worldbody>
    <body name="body">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <joint name="yaw" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.1 0.1 0.1"/>
      <geom name="collision" type="sphere" size="0.5" contype="1" conaffinity="1" condim="1"/>
    </body>
  </worldbody>
  <actuator>
    <velocity name="vx" joint="x" kv="1"/>
    <velocity name="vy" joint="y" kv="1"/>
    <velocity name="wz" joint="yaw" kv="1"/>
  </actuator>
</mujoco>
"""


class Unicycle(Vehicle):
    name = "toy_unicycle"
    nx = 4
    nu = 2
    model_file = "<inline>"

    def __init__(self, model, prefixes, params):
        super().__init__(model, prefixes, params)
        self.q = [self.joint_qpos(n) for n in ("x", "y", "yaw")]
        self.acts = [self.actuator(n) for n in ("vx", "vy", "wz")]
        self.dt = float(model.opt.timestep)
        for act, gain in zip(self.acts, (1.0, 1.0, 0.1)):   # mass, mass, Izz
            model.actuator_gainprm[act, 0] = gain / self.dt
            model.actuator_biasprm[act, 2] = -gain / self.dt
        self.speed = np.zeros(self.k)                     # v, also in qvel (read back)
        self.u_max = params[0].u_max
        self.v_max = params[0].v_max

    @classmethod
    def default_params(cls):
        return Params(v_pref=1.0, v_max=2.0, u_max=1.0, k_vo=1000.0)

    @classmethod
    def build_mjcf(cls, spec, params, *, rgba, z):
        root = mjcf.from_xml_string(TOY_XML)
        root.find("body", "body").pos = [0, 0, z]
        root.find("geom", "collision").size = [spec.radius]
        root.find("geom", "collision").rgba = list(rgba)
        return root

    def set_initial_state(self, data, specs):
        for n, s in enumerate(specs):
            d = np.subtract(s.goal, s.position)
            data.qpos[self.q[2][n]] = np.arctan2(d[1], d[0])
            data.qpos[self.q[0][n]], data.qpos[self.q[1][n]] = s.position

    def read_state(self, data):
        X = np.empty((self.k, 4))
        for i in range(3):
            X[:, i] = data.qpos[self.q[i]]
        # Speed from the planar joint velocities (the body never slides sideways).
        vx = data.qvel[self.joint_qvel("x")]
        vy = data.qvel[self.joint_qvel("y")]
        X[:, 3] = np.hypot(vx, vy)
        return X

    def f_g(self, X):
        f = np.zeros_like(X)
        f[:, 0], f[:, 1] = X[:, 3] * np.cos(X[:, 2]), X[:, 3] * np.sin(X[:, 2])
        g = np.zeros((len(X), 4, 2))
        g[:, 3, 0] = 1.0
        g[:, 2, 1] = 1.0
        return f, g

    def point_dynamics(self, X):
        c, s, v = np.cos(X[:, 2]), np.sin(X[:, 2]), X[:, 3]
        B = np.stack([np.stack([c, -v * s], 1), np.stack([s, v * c], 1)], 1)
        return X[:, :2].copy(), np.stack([v * c, v * s], 1), np.zeros((len(X), 2)), B

    def input_rows(self, X, dt):
        k = len(X)
        box = np.array([[1.0, 0], [-1, 0], [0, 1], [0, -1]])
        h = np.array([self.u_max, self.u_max, 2.0, 2.0])
        G_spd = np.broadcast_to(np.array([[dt, 0.0], [-dt, 0.0]]), (k, 2, 2))
        h_spd = np.stack([self.v_max - X[:, 3], X[:, 3]], 1)
        return np.broadcast_to(box, (k, 4, 2)), np.broadcast_to(h, (k, 4)), G_spd, h_spd

    def reference(self, X, goals, dt):
        err = goals - X[:, :2]
        ang = np.angle(np.exp(1j * (np.arctan2(err[:, 1], err[:, 0]) - X[:, 2])))
        v_t = np.minimum(1.0, 0.5 * np.linalg.norm(err, axis=1))
        return np.stack([np.clip(v_t - X[:, 3], -self.u_max, self.u_max),
                         np.clip(2.0 * ang, -2.0, 2.0)], 1)

    def brake(self, X):
        return np.stack([-np.minimum(self.u_max, X[:, 3] / self.dt), np.zeros(len(X))], 1)

    def write_ctrl(self, data, U, rows=None):
        sel = np.arange(self.k) if rows is None else np.asarray(rows)
        X = self.read_state(data)[sel]
        v = np.clip(X[:, 3] + U[:, 0] * self.dt, 0.0, self.v_max)
        th = X[:, 2] + 0.5 * U[:, 1] * self.dt   # midpoint heading of the step
        data.ctrl[self.acts[0][sel]] = v * np.cos(th)
        data.ctrl[self.acts[1][sel]] = v * np.sin(th)
        data.ctrl[self.acts[2][sel]] = U[:, 1]


@pytest.fixture
def toy():
    register_vehicle(Unicycle)
    yield Unicycle
    VEHICLES.unregister(Unicycle.name)


def test_toy_vehicle_swaps_two_agents_without_contacts(toy):
    assert "toy_unicycle" in vehicle_names()
    scene = load_scene({
        "name": "toy2", "dynamics": "toy_unicycle", "timestep": 0.05, "duration": 40.0,
        "formation": {"kind": "circle", "agents": 2, "radius": 5.0, "agent_radius": 0.5,
                      "noise_std": 0.01}})
    assert scene.params.k_vo == 1000.0            # the toy's own defaults
    res = run(scene)
    m = res.metrics
    assert m["success"], m
    assert m["collisions"] == 0
    assert m["min_clearance"] > 0.0


def test_unknown_vehicle_names_the_valid_ones(toy):
    with pytest.raises(mjcbf.MjcbfError, match="toy_unicycle"):
        load_scene({"name": "x", "dynamics": "no_such_car",
                    "agents": [{"position": [0, 0], "goal": [1, 0]}]})
