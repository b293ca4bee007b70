"""[perturbation]: each one changes what the controller sees or what its commands do,
the physics never sees the observation noise, and everything is seeded."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

import mjcbf  # noqa: F401
from mjcbf.controllers import Controller
from mjcbf.errors import SceneError
from mjcbf.sim.perturbation import Perturbation, Perturbed, apply, from_scene
from mjcbf.scenefile import load_scene
from mjcbf.sim import run
from mjcbf.world import World


class Probe(Controller):
    """Records the positions and velocities it sees; commands a fixed input
    (or the step count on x, to make delays visible)."""

    name = "probe"

    def __init__(self, world, u=(0.0, 0.0), count=False):
        super().__init__(world)
        self.u = np.array(u, dtype=float)
        self.count = count
        self.seen_P: list[np.ndarray] = []
        self.seen_V: list[np.ndarray] = []

    def compute(self, data):
        _, P, V = self.observe(data)
        self.seen_P.append(P.copy())
        self.seen_V.append(V.copy())
        out = []
        for g, rows in zip(self.world.groups, self._ctrl_rows):
            U = np.tile(self.u, (len(rows), 1))
            if self.count:
                U[:, 0] = 0.01 * self.stats.steps
            out.append(U)
        return out


def _scene(perturbation=None, passive=False):
    doc = {"name": "p", "duration": 5.0, "stop_at_goal": False,
           "agents": [{"position": [0.0, 0.0], "goal": [5.0, 0.0]},
                      {"position": [0.0, 3.0], "goal": [5.0, 3.0]},
                      {"position": [0.0, -3.0], "goal": [0.0, -3.0], "passive": passive,
                       "velocity": [0.5, 0.0] if passive else [0.0, 0.0]}]}
    if perturbation is not None:
        doc["perturbation"] = perturbation
    return load_scene(doc)


def _step(world, ctrl, steps):
    for _ in range(steps):
        ctrl(world.model, world.data)
        mujoco.mj_step(world.model, world.data)


def test_table_defaults_and_validation():
    assert from_scene(_scene()) == Perturbation()
    assert not Perturbation().active
    s = _scene({"position_noise": 0.1, "delay_steps": 2, "seed": 4})
    p = from_scene(s)
    assert p.position_noise == 0.1 and p.delay_steps == 2 and p.seed == 4 and p.active
    for bad, field in [({"position_noise": -0.1}, "position_noise"),
                       ({"velocity_noise": float("nan")}, "velocity_noise"),
                       ({"delay_steps": 1.5}, "delay_steps"),
                       ({"delay_steps": -1}, "delay_steps"),
                       ({"mass_scale": 0.0}, "mass_scale"),
                       ({"disturbance_force": float("inf")}, "disturbance_force"),
                       ({"seed": -3}, "seed"),
                       ({"noise": 0.1}, "noise")]:
        with pytest.raises(SceneError, match=rf"perturbation\.{field}:"):
            _scene(bad)


def test_no_table_leaves_the_controller_and_masses_alone():
    scene = _scene()
    world = World(scene)
    probe = Probe(world)
    mass = world.model.body_mass.copy()
    assert apply(scene, world, probe) is probe
    assert np.array_equal(world.model.body_mass, mass)


@pytest.mark.parametrize("key, std", [("position_noise", 0.05), ("velocity_noise", 0.2)])
def test_observation_noise_reaches_the_controller_not_the_physics(key, std):
    scene = _scene({key: std, "seed": 1}, passive=True)
    world = World(scene)
    probe = Probe(world)
    ctrl = apply(scene, world, probe)
    assert isinstance(ctrl, Perturbed)
    errors = []
    for _ in range(200):
        qpos, qvel = world.data.qpos.copy(), world.data.qvel.copy()
        _, P, V = world.read()
        ctrl(world.model, world.data)
        # Restored exactly: the physics never integrates the noisy state.
        assert np.array_equal(world.data.qpos, qpos) and np.array_equal(world.data.qvel, qvel)
        seen = probe.seen_P[-1] if key == "position_noise" else probe.seen_V[-1]
        true = P if key == "position_noise" else V
        errors.append(seen - true)
        mujoco.mj_step(world.model, world.data)
    err = np.array(errors)                         # (steps, N, 2), passive agent included
    assert np.all(np.abs(err).max(axis=(0, 2)) > 0)
    assert err.std() == pytest.approx(std, rel=0.15)
    assert abs(err.mean()) < 0.2 * std


def test_repeated_call_at_one_time_redraws_nothing():
    scene = _scene({"position_noise": 0.1, "disturbance_force": 1.0})
    world = World(scene)
    probe = Probe(world, u=(0.3, 0.0))
    ctrl = apply(scene, world, probe)
    ctrl(world.model, world.data)
    ctrl_1, force_1 = world.data.ctrl.copy(), world.data.xfrc_applied.copy()
    world.data.ctrl[:] = 0.0
    ctrl(world.model, world.data)                  # same data.time: cached
    assert len(probe.seen_P) == 1
    assert np.array_equal(world.data.ctrl, ctrl_1)
    assert np.array_equal(world.data.xfrc_applied, force_1)


def test_delay_applies_each_command_k_steps_late():
    k = 3
    scene = _scene({"delay_steps": k})
    world = World(scene)
    probe = Probe(world, count=True)
    ctrl = apply(scene, world, probe)
    ax = [g.vehicle.ax for g in world.groups][0]
    applied = []
    for _ in range(10):
        ctrl(world.model, world.data)
        applied.append(float(world.data.ctrl[ax[0]]))
        mujoco.mj_step(world.model, world.data)
    # Undelayed, step s (0-based) commands 0.01 * s; delayed, it applies 0.01 * (s - k).
    expect = [0.0] * k + [0.01 * (s - k) for s in range(k, 10)]
    assert applied == pytest.approx(expect)
    # The agents coast for the first k steps: the state the controller sees changes late.
    assert np.allclose(probe.seen_V[k + 1][0], 0.0)


def test_disturbance_force_pushes_controlled_agents_only():
    scene = _scene({"disturbance_force": 0.5, "seed": 2}, passive=True)
    world = World(scene)
    probe = Probe(world)
    ctrl = apply(scene, world, probe)
    _step(world, ctrl, 40)
    _, P, V = world.read()
    # Zero commands: without the force the controlled agents would stay at rest.
    assert np.linalg.norm(V[:2], axis=1).min() > 1e-3
    assert np.linalg.norm(P[:2] - np.array([[0.0, 0.0], [0.0, 3.0]]), axis=1).min() > 1e-4
    # The passive agent keeps its velocity exactly.
    assert V[2] == pytest.approx([0.5, 0.0], abs=1e-12)
    # And the controller saw that motion (what it sees differs from the unperturbed run).
    assert np.abs(probe.seen_V[-1][:2]).max() > 1e-3


def test_mass_scale_slows_the_response_to_a_command():
    scene = _scene({"mass_scale": 1.3})
    world = World(scene)
    probe = Probe(world, u=(1.0, 0.0))
    ctrl = apply(scene, world, probe)
    assert ctrl is probe                           # mass alone needs no wrapper
    bodies = [world.model.geom_bodyid[g[0]] for g in world.agent_geoms]
    assert world.model.body_mass[bodies] == pytest.approx([1.3] * 3)
    apply(scene, world, probe)                     # a second run on the same world
    assert world.model.body_mass[bodies] == pytest.approx([1.3] * 3)
    _step(world, ctrl, 10)
    _, _, V = world.read()
    # Commanded 1 m/s^2 for 0.5 s; achieved 1/1.3 of it (nominal gear, heavier body).
    assert V[0, 0] == pytest.approx(0.5 / 1.3, rel=1e-6)
    assert probe.seen_V[-1][0, 0] == pytest.approx(0.45 / 1.3, rel=1e-6)


def test_runs_are_deterministic_and_perturbation_changes_the_run():
    base = {"name": "r", "duration": 8.0, "seed": 3,
            "formation": {"kind": "circle", "agents": 4, "radius": 3.0}}
    plain = run(load_scene(base)).trajectory["pos"]
    doc = dict(base, perturbation={"position_noise": 0.05, "velocity_noise": 0.05,
                                   "delay_steps": 1, "disturbance_force": 0.2,
                                   "mass_scale": 1.2})
    a = run(load_scene(doc))
    b = run(load_scene(doc))
    c = run(load_scene(doc), use_callback=True)
    assert np.array_equal(a.trajectory["pos"], b.trajectory["pos"])
    assert np.allclose(a.trajectory["pos"], c.trajectory["pos"])
    n = min(len(plain), len(a.trajectory["pos"]))
    assert not np.allclose(plain[:n], a.trajectory["pos"][:n])
    assert all(math.isfinite(a.metrics[k]) for k in ("min_clearance", "sim_time"))
    assert a.metrics["collisions"] == 0
