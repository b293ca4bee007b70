"""Sphere agents in space: the 3-D double integrator, the ``sphere`` formation,
CBF-VO runs with MuJoCo contacts on the true spheres, and the errors of what
3-D scenes do not support."""

import math

import mujoco
import numpy as np
import pytest

from mjcbf.errors import MjcbfError, SceneError
from mjcbf.scenefile import builtin_scene, load_scene, scene_source
from mjcbf.sim import run
from mjcbf.vehicles import get_vehicle
from mjcbf.vehicles.double_integrator_3d import UNIT_CAPACITY
from mjcbf.world import World


def _scene(n=6, *overrides):
    src, ov = scene_source("sphere", n, list(overrides))
    return load_scene(src, overrides=ov)


def test_vehicle_is_registered_in_3d():
    cls = get_vehicle("double_integrator_3d")
    assert (cls.dim, cls.nu, cls.zoh_exact, cls.needs_gravity) == (3, 3, True, False)


def test_one_mujoco_step_is_the_zero_order_hold_of_the_double_integrator():
    world = World(_scene(4))
    assert world.dim == 3 and world.model.opt.gravity[2] == 0.0
    veh = world.groups[0].vehicle
    X0 = veh.read_state(world.data)
    np.testing.assert_allclose(X0[:, 0:3], [a.position for a in world.scene.agents])
    U = np.random.default_rng(0).uniform(-0.5, 0.5, size=(4, 3))
    veh.write_ctrl(world.data, U, np.arange(4))
    mujoco.mj_step(world.model, world.data)
    X1 = veh.read_state(world.data)
    dt = world.scene.timestep
    np.testing.assert_allclose(X1[:, 3:6], X0[:, 3:6] + dt * U, atol=1e-12)
    np.testing.assert_allclose(X1[:, 0:3], X0[:, 0:3] + dt * X1[:, 3:6], atol=1e-12)


def test_input_rows_are_the_polyhedron_and_brake_is_inside():
    world = World(_scene(3))
    veh = world.groups[0].vehicle
    X = veh.read_state(world.data)
    X[:, 3:6] = [[1.0, 0.0, 0.0], [0.0, -1.5, 0.5], [0.0, 0.0, 0.0]]
    G_in, h_in, G_spd, h_spd = veh.input_rows(X, 0.05)
    verts = veh.input_vertices(X)
    assert G_in.shape == (3, 80, 3) and verts.shape == (3, 42, 3)
    assert np.all(np.einsum("krj,kvj->kvr", G_in, verts) <= h_in[:, None, :] + 1e-12)
    ub = veh.brake(X)
    assert np.all(np.einsum("krj,kj->kr", G_in, ub) <= h_in + 1e-12)
    assert np.linalg.norm(ub[0]) == pytest.approx(UNIT_CAPACITY * world.params[0].u_max)
    # Speed rows: the next-step velocity v + dt u stays in the speed polyhedron.
    v_max = world.params[0].v_max
    v_next = X[:, 3:6] + 0.05 * ub
    lhs = np.einsum("krj,kj->kr", G_spd, ub)
    assert np.all(lhs <= h_spd + 1e-12)
    assert np.all(np.linalg.norm(v_next, axis=1) <= v_max)


def test_sphere_formation_places_agents_on_the_sphere_with_antipodal_goals():
    scene = _scene(12)
    pos = np.array([a.position for a in scene.agents])
    goal = np.array([a.goal for a in scene.agents])
    center = np.array([0.0, 0.0, 5.0 + 1.0])
    np.testing.assert_allclose(np.linalg.norm(pos - center, axis=1), 5.0, atol=0.05)
    np.testing.assert_allclose(pos + goal, 2 * center[None].repeat(12, 0), atol=1e-12)
    assert scene.dynamics == "double_integrator_3d" and scene.name == "sphere12"
    assert builtin_scene("sphere")["formation"]["agents"] == 16
    # Nearly uniform: no two starts closer than half the mean spacing.
    d = np.linalg.norm(pos[:, None] - pos[None], axis=2) + np.eye(12) * 1e9
    assert d.min() > 0.5 * math.sqrt(4 * math.pi * 25 / 12)


@pytest.mark.parametrize("n", [2, 8])
def test_cbfvo_swaps_on_the_sphere_without_contacts(n):
    res = run(_scene(n))
    m = res.metrics
    assert m["success"] and m["collisions"] == 0
    # Every QP failure is a certified conflict of safe rows (several objects'
    # rows; docs/safety.md), answered by the relaxed QP, never by braking.
    assert m["qp_failures"] == m["qp_conflicts"] and m["fallback_brake"] == 0
    assert m["min_h_c"] >= 0.0
    pos = np.asarray(res.trajectory["pos"])
    assert pos.shape[1:] == (n, 3) and res.trajectory["goal"].shape == (n, 3)
    # The recorded clearance is the 3-D one, recomputed from trajectory.npz.
    r = res.trajectory["radius"]
    gap = (np.linalg.norm(pos[:, :, None] - pos[:, None], axis=3)
           - (r[:, None] + r[None])[None] + np.eye(n)[None] * 1e9)
    assert m["min_clearance"] == pytest.approx(gap.min(), abs=1e-9)
    assert gap.min() >= 0.0
    # The agents really use the third dimension.
    assert np.ptp(pos[:, :, 2]) > 5.0


def test_head_on_pair_in_space_brakes_and_passes():
    """Two spheres flying at each other along a slanted line (a symmetric
    conflict the VO term resolves): no contact, both arrive."""
    from dataclasses import replace

    from mjcbf.spec import AgentSpec

    pairs = [((0, 0, 3), (6, 4, 8)), ((6, 4, 8), (0, 0, 3))]
    agents = tuple(AgentSpec(position=tuple(map(float, p)), goal=tuple(map(float, g)),
                             radius=0.5, velocity=(0.0, 0.0, 0.0),
                             dynamics="double_integrator_3d") for p, g in pairs)
    m = run(replace(_scene(2), name="pair3d", agents=agents, duration=30.0)).metrics
    assert m["collisions"] == 0 and m["success"] and m["min_h_c"] >= 0.0


def test_a_3d_scene_with_obstacles_is_refused_in_one_line():
    from dataclasses import replace

    from mjcbf.spec import ObstacleSpec

    scene = replace(_scene(2), obstacles=(ObstacleSpec(position=(20.0, 0.0), radius=1.0),))
    with pytest.raises(SceneError, match="obstacles") as e:
        World(scene)
    assert "\n" not in str(e.value)


def test_mixed_dimensions_and_2d_methods_are_refused():
    from dataclasses import replace

    from mjcbf.spec import AgentSpec

    scene = _scene(2)
    planar = AgentSpec(position=(20.0, 0.0), goal=(25.0, 0.0), radius=0.5)
    with pytest.raises(SceneError, match="dimension"):
        World(replace(scene, agents=scene.agents + (planar,)))
    with pytest.raises(MjcbfError, match="3-D"):
        src, ov = scene_source("sphere", 2, [])
        run(load_scene(src, overrides=ov, method="orca"))


def test_swarm_camera_frames_every_start_and_goal():
    from mjcbf.viz.render.camera import SwarmCamera, TopCamera, framing_camera

    world = World(_scene(16))
    cam = framing_camera(world, (640, 480))
    assert isinstance(cam, SwarmCamera)
    src, ov = scene_source("circle", 4, [])
    assert isinstance(framing_camera(World(load_scene(src, overrides=ov)), (640, 480)),
                      TopCamera)
    # Every start and goal lies within the smaller half field of view seen from the eye.
    az, el = np.radians(cam.azimuth), np.radians(cam.elevation)
    forward = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    eye = cam.center - cam.distance * forward
    pts = np.array([a.position for a in world.scene.agents] + [a.goal for a in world.scene.agents])
    ray = pts - eye
    angle = np.degrees(np.arccos(ray @ forward / np.linalg.norm(ray, axis=1)))
    assert angle.max() < cam.fovy / 2

