"""[perturbation] in 3-D scenes: every perturbation reaches sphere agents and
quadrotors in x, y and z; one that an agent cannot take is refused in one
line; planar scenes draw exactly what they drew before."""

from __future__ import annotations

import types

import mujoco
import numpy as np
import pytest

import mjcbf  # noqa: F401
from mjcbf.controllers import Controller
from mjcbf.errors import ParameterError
from mjcbf.scenefile import load_scene
from mjcbf.sim import run
from mjcbf.sim.perturbation import Perturbation, Perturbed, _check_3d, apply
from mjcbf.world import World


class Probe(Controller):
    """Records what it sees; commands a fixed input (or the step count on x)."""

    name = "probe3"
    dims = (2, 3)

    def __init__(self, world, u=None, count=False):
        super().__init__(world)
        self.u = None if u is None else np.asarray(u, dtype=float)
        self.count = count
        self.seen_P: list[np.ndarray] = []
        self.seen_V: list[np.ndarray] = []

    def compute(self, data):
        _, P, V = self.observe(data)
        self.seen_P.append(P.copy())
        self.seen_V.append(V.copy())
        out = []
        for g, rows in zip(self.world.groups, self._ctrl_rows):
            U = np.zeros((len(rows), g.vehicle.nu)) if self.u is None \
                else np.tile(self.u, (len(rows), 1))
            if self.count:
                U[:, 0] = 0.01 * self.stats.steps
            out.append(U)
        return out


def _spheres(perturbation=None, passive=False):
    doc = {"name": "p3", "duration": 5.0, "stop_at_goal": False, "timestep": 0.05,
           "dynamics": "double_integrator_3d",
           "agents": [{"position": [0.0, 0.0, 2.0], "goal": [5.0, 0.0, 2.0]},
                      {"position": [0.0, 3.0, 4.0], "goal": [5.0, 3.0, 4.0]},
                      {"position": [0.0, -3.0, 3.0], "goal": [0.0, -3.0, 3.0],
                       "passive": passive,
                       "velocity": [0.0, 0.0, 0.5] if passive else [0.0, 0.0, 0.0]}]}
    if perturbation is not None:
        doc["perturbation"] = perturbation
    return load_scene(doc)


def _quads(perturbation=None, duration=1.0):
    doc = {"name": "q3", "dynamics": "quadrotor", "timestep": 0.01, "duration": duration,
           "seed": 0, "formation": {"kind": "quad", "agents": 2, "radius": 1.0,
                                    "agent_radius": 0.1, "altitude": 1.0}}
    if perturbation is not None:
        doc["perturbation"] = perturbation
    return load_scene(doc)


def _step(world, ctrl, steps):
    for _ in range(steps):
        ctrl(world.model, world.data)
        mujoco.mj_step(world.model, world.data)


@pytest.mark.parametrize("key, std", [("position_noise", 0.05), ("velocity_noise", 0.2)])
def test_observation_noise_in_space_has_three_components_and_spares_the_physics(key, std):
    scene = _spheres({key: std, "seed": 1}, passive=True)
    world = World(scene)
    probe = Probe(world)
    ctrl = apply(scene, world, probe)
    errors = []
    for _ in range(100):
        qpos, qvel = world.data.qpos.copy(), world.data.qvel.copy()
        _, P, V = world.read()
        ctrl(world.model, world.data)
        assert np.array_equal(world.data.qpos, qpos) and np.array_equal(world.data.qvel, qvel)
        errors.append((probe.seen_P[-1] - P) if key == "position_noise"
                      else (probe.seen_V[-1] - V))
        mujoco.mj_step(world.model, world.data)
    err = np.array(errors)                                   # (steps, N, 3)
    assert err.shape[2] == 3
    assert np.all(np.abs(err).max(axis=0) > 0)               # every agent, every axis
    assert err[..., 2].std() == pytest.approx(std, rel=0.2)
    assert abs(err.mean()) < 0.2 * std


def test_quadrotor_velocity_noise_reaches_its_observed_velocity():
    scene = _quads({"velocity_noise": 0.1, "seed": 4})
    world = World(scene)
    probe = Probe(world)
    ctrl = apply(scene, world, probe)
    _, _, V = world.read()
    ctrl(world.model, world.data)
    dv = probe.seen_V[-1] - V
    assert dv.shape == (2, 3) and np.all(np.abs(dv) > 0)
    # The draw is the generator's first, of shape (N, 3).
    expect = np.random.default_rng([4, 0x9E57]).normal(0.0, 0.1, (2, 3))
    assert np.allclose(dv, expect, atol=1e-12)


@pytest.mark.parametrize("quad", [False, True])
def test_disturbance_force_pushes_in_three_dimensions(quad):
    scene = _quads({"disturbance_force": 0.02, "seed": 2}) if quad \
        else _spheres({"disturbance_force": 0.5, "seed": 2})
    world = World(scene)
    probe = Probe(world)
    ctrl = apply(scene, world, probe)
    ctrl(world.model, world.data)
    push = ctrl._push
    force = world.data.xfrc_applied[push]
    assert np.all(force[:, 2] != 0.0) and np.all(force[:, 3:] == 0.0)
    if not quad:
        _step(world, ctrl, 40)
        _, P, V = world.read()
        # Zero commands and no gravity: only the force moves the spheres, z included.
        assert np.abs(V[:, 2]).min() > 1e-4
        assert np.abs(P[:, 2] - np.array([2.0, 4.0, 3.0])).min() > 1e-5


def test_delay_in_space_acts_k_steps_late():
    k = 2
    scene = _spheres({"delay_steps": k})
    world = World(scene)
    ctrl = apply(scene, world, Probe(world, count=True))
    ax = world.groups[0].vehicle.act[0, 0]
    applied = []
    for _ in range(6):
        ctrl(world.model, world.data)
        applied.append(float(world.data.ctrl[ax]))
        mujoco.mj_step(world.model, world.data)
    assert applied == pytest.approx([0.0] * k + [0.01 * (s - k) for s in range(k, 6)])


def test_mass_scale_scales_the_quadrotor_body():
    scene = _quads({"mass_scale": 1.25})
    world = World(scene)
    body = [int(world.model.geom_bodyid[g[0]]) for g in world.agent_geoms]
    before = world.model.body_mass[body].copy()
    apply(scene, world, Probe(world))
    assert world.model.body_mass[body] == pytest.approx(1.25 * before)


def test_quadrotors_and_spheres_run_with_every_perturbation():
    every = {"position_noise": 0.01, "velocity_noise": 0.02, "delay_steps": 1,
             "disturbance_force": 0.005, "mass_scale": 1.1, "seed": 5}
    plain = run(_quads(duration=1.5))
    a = run(_quads(every, duration=1.5))
    b = run(_quads(every, duration=1.5))
    assert np.array_equal(a.trajectory["pos"], b.trajectory["pos"])
    assert not np.allclose(plain.trajectory["pos"], a.trajectory["pos"])
    # The quadrotors still take off (z well above the floor) despite everything.
    assert a.trajectory["pos"][-1, :, 2].min() > 0.3
    s = run(load_scene({"name": "s", "dynamics": "double_integrator_3d", "duration": 2.0,
                        "formation": {"kind": "sphere", "agents": 4, "radius": 3.0},
                        "perturbation": dict(every, disturbance_force=0.1)}))
    assert s.trajectory["pos"].shape[2] == 3 and s.metrics["collisions"] == 0


def test_planar_draws_are_unchanged():
    """The planar velocity noise is still (N, 2) draws, the force still (x, y)."""
    doc = {"name": "p", "duration": 1.0, "stop_at_goal": False,
           "agents": [{"position": [0.0, 0.0], "goal": [5.0, 0.0]},
                      {"position": [0.0, 3.0], "goal": [5.0, 3.0]}],
           "perturbation": {"velocity_noise": 0.1, "disturbance_force": 0.3, "seed": 9}}
    scene = load_scene(doc)
    world = World(scene)
    probe = Probe(world)
    ctrl = apply(scene, world, probe)
    assert isinstance(ctrl, Perturbed) and ctrl.dim == 2
    _, _, V = world.read()
    ctrl(world.model, world.data)
    rng = np.random.default_rng([9, 0x9E57])
    dv = rng.normal(0.0, 0.1, (2, 2))
    force = rng.normal(0.0, 0.3, (2, 2))
    assert np.allclose(probe.seen_V[-1] - V, dv, rtol=0.0, atol=1e-15)
    assert np.array_equal(world.data.xfrc_applied[ctrl._push, :2], force)
    assert np.all(world.data.xfrc_applied[ctrl._push, 2:] == 0.0)


def test_a_perturbation_an_agent_cannot_take_is_refused_in_one_line():
    world = World(_spheres())
    # A vehicle without slide joints or collision geoms (the world body stands in).
    fake = types.SimpleNamespace(dim=3, scene=world.scene, model=world.model,
                                 agent_bodies=lambda: [np.array([0])] * 3,
                                 agent_geoms=[np.zeros(0, dtype=np.int64)] * 3,
                                 controlled=np.arange(3))
    for key in ("position_noise", "disturbance_force"):
        with pytest.raises(ParameterError, match=rf"^perturbation\.{key}: agent 0 "
                                                 r"\(double_integrator_3d\) has no") as exc:
            _check_3d(fake, Perturbation(**{key: 0.1}))
        assert "\n" not in str(exc.value)
    _check_3d(fake, Perturbation(velocity_noise=0.1, delay_steps=1, mass_scale=2.0))
    # Planar scenes are not checked (their behaviour is unchanged).
    _check_3d(types.SimpleNamespace(dim=2), Perturbation(position_noise=0.1))
