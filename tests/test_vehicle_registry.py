"""A new vehicle from outside the package: one module plus one MJCF file beside it.

The toy is a unicycle (differential drive): state (x, y, theta, v), input
u = (a, omega), so the reference point's acceleration is
dv/dt = a (cos, sin) + v omega (-sin, cos): linear in u with
B = [[cos, -v sin], [sin, v cos]]. MuJoCo integrates it with dead-beat
velocity actuators on slide x, slide y and hinge yaw, as the bicycle car does.

The test writes the module and its MJCF into a temporary directory, imports
it (the module registers itself), and runs a scene with it: nothing in mjcbf
is edited, and the MJCF is found beside the module.
"""

from __future__ import annotations

import importlib
import sys

import mujoco
import numpy as np
import pytest

import mjcbf
from mjcbf.vehicles import VEHICLES, vehicle_names

MODULE = "mjcbf_toy_unicycle"

TOY_XML = """
<mujoco model="unicycle">
  <worldbody>
    <body name="body">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <joint name="yaw" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.1 0.1 0.1"/>
      <geom name="collision" type="sphere" size="0.5" contype="1" conaffinity="1" condim="1"/>
      <site name="toy_marker" size="0.01"/>
    </body>
  </worldbody>
  <actuator>
    <velocity name="vx" joint="x" kv="1"/>
    <velocity name="vy" joint="y" kv="1"/>
    <velocity name="wz" joint="yaw" kv="1"/>
  </actuator>
</mujoco>
"""

TOY_MODULE = '''
"""A unicycle vehicle shipped outside mjcbf, with unicycle.xml beside it."""

import numpy as np
from dm_control import mjcf

from mjcbf.params import Params
from mjcbf.vehicles import InputRows, PointDynamics, Vehicle, register_vehicle


@register_vehicle
class Unicycle(Vehicle):
    name = "toy_unicycle"
    nu = 2
    model_file = "unicycle.xml"      # found beside this module

    def __init__(self, model, prefixes, params):
        super().__init__(model, prefixes, params)
        self.q = [self.joint_qpos(n) for n in ("x", "y", "yaw")]
        self.dq = [self.joint_qvel(n) for n in ("x", "y")]
        self.acts = [self.actuator(n) for n in ("vx", "vy", "wz")]
        self.dt = float(model.opt.timestep)
        for act, gain in zip(self.acts, (1.0, 1.0, 0.1)):   # mass, mass, Izz
            model.actuator_gainprm[act, 0] = gain / self.dt
            model.actuator_biasprm[act, 2] = -gain / self.dt
        self.u_max = params[0].u_max
        self.v_max = params[0].v_max

    @classmethod
    def default_params(cls):
        return Params(v_pref=1.0, v_max=2.0, u_max=1.0, k_vo=1000.0)

    @classmethod
    def build_mjcf(cls, spec, params, *, rgba, z):
        root = mjcf.from_path(str(cls.model_path()))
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
        X[:, 3] = np.hypot(data.qvel[self.dq[0]], data.qvel[self.dq[1]])
        return X

    def point_dynamics(self, X):
        c, s, v = np.cos(X[:, 2]), np.sin(X[:, 2]), X[:, 3]
        B = np.stack([np.stack([c, -v * s], 1), np.stack([s, v * c], 1)], 1)
        return PointDynamics(X[:, :2].copy(), np.stack([v * c, v * s], 1),
                             np.zeros((len(X), 2)), B)

    def with_velocity_noise(self, X, dv):
        Y = X.copy()
        w = self.point_dynamics(X).v + dv
        Y[:, 2] = np.where(np.hypot(w[:, 0], w[:, 1]) > 0, np.arctan2(w[:, 1], w[:, 0]), X[:, 2])
        Y[:, 3] = np.hypot(w[:, 0], w[:, 1])
        return Y

    def input_rows(self, X, dt):
        k = len(X)
        box = np.array([[1.0, 0], [-1, 0], [0, 1], [0, -1]])
        h = np.array([self.u_max, self.u_max, 2.0, 2.0])
        G_spd = np.broadcast_to(np.array([[dt, 0.0], [-dt, 0.0]]), (k, 2, 2))
        h_spd = np.stack([self.v_max - X[:, 3], X[:, 3]], 1)
        return InputRows(np.broadcast_to(box, (k, 4, 2)), np.broadcast_to(h, (k, 4)),
                         G_spd, h_spd)

    def reference(self, X, goals, dt):
        err = goals - X[:, :2]
        ang = np.angle(np.exp(1j * (np.arctan2(err[:, 1], err[:, 0]) - X[:, 2])))
        v_t = np.minimum(1.0, 0.5 * np.linalg.norm(err, axis=1))
        return np.stack([np.clip(v_t - X[:, 3], -self.u_max, self.u_max),
                         np.clip(2.0 * ang, -2.0, 2.0)], 1)

    def brake(self, X):
        return np.stack([-np.minimum(self.u_max, X[:, 3] / self.dt), np.zeros(len(X))], 1)

    def write_ctrl(self, data, U, rows):
        X = self.read_state(data)[rows]
        v = np.clip(X[:, 3] + U[:, 0] * self.dt, 0.0, self.v_max)
        th = X[:, 2] + 0.5 * U[:, 1] * self.dt   # midpoint heading of the step
        data.ctrl[self.acts[0][rows]] = v * np.cos(th)
        data.ctrl[self.acts[1][rows]] = v * np.sin(th)
        data.ctrl[self.acts[2][rows]] = U[:, 1]
'''


@pytest.fixture
def toy(tmp_path, monkeypatch):
    """The toy vehicle's class, imported from a module written into ``tmp_path``."""
    (tmp_path / f"{MODULE}.py").write_text(TOY_MODULE)
    (tmp_path / "unicycle.xml").write_text(TOY_XML)
    monkeypatch.syspath_prepend(str(tmp_path))
    module = importlib.import_module(MODULE)
    yield module.Unicycle
    VEHICLES.unregister(module.Unicycle.name)
    sys.modules.pop(MODULE, None)


def test_toy_vehicle_from_another_package_finds_its_own_mjcf(toy, tmp_path):
    assert toy.model_path() == (tmp_path / "unicycle.xml").resolve()
    assert "toy_unicycle" in vehicle_names()


def test_toy_vehicle_swaps_two_agents_without_contacts(toy):
    scene = mjcbf.load_scene({
        "name": "toy2", "dynamics": "toy_unicycle", "timestep": 0.05, "duration": 40.0,
        "formation": {"kind": "circle", "agents": 2, "radius": 5.0, "agent_radius": 0.5,
                      "noise_std": 0.01}})
    assert scene.params.k_vo == 1000.0            # the toy's own defaults
    res = mjcbf.run(scene)
    # The compiled agents are the toy's MJCF (its marker site is there).
    assert mujoco.mj_name2id(res.world.model, mujoco.mjtObj.mjOBJ_SITE,
                             "agent0/toy_marker") >= 0
    pos = res.trajectory["pos"]
    assert np.all(np.linalg.norm(pos[-1] - pos[0], axis=1) > 8.0)   # m: it moved across
    m = res.metrics
    assert m["success"], m
    assert m["collisions"] == 0
    assert m["min_clearance"] > 0.0


def test_unknown_vehicle_names_the_valid_ones(toy):
    with pytest.raises(mjcbf.MjcbfError, match="toy_unicycle"):
        mjcbf.load_scene({"name": "x", "dynamics": "no_such_car",
                          "agents": [{"position": [0, 0], "goal": [1, 0]}]})
