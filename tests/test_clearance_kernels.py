"""The contact monitor's compiled clearance (mjcbf.sim.clearance): the same
floats as the numpy expressions they replace, a bounding-box bound that never
exceeds MuJoCo's distance, and a pruned search that finds the minimum of
asking MuJoCo for every pair."""

import mujoco
import numpy as np
import pytest

from mjcbf import load_scene
from mjcbf.sim import clearance
from mjcbf.sim.contacts import ContactMonitor
from mjcbf.world import World


@pytest.mark.parametrize("dim", [2, 3])
def test_dense_gap_is_the_numpy_expression_to_the_bit(dim):
    rng = np.random.default_rng(dim)
    for _ in range(400):
        n = int(rng.integers(2, 40))
        P3 = rng.normal(size=(n, 3)) * rng.choice([0.1, 1.0, 10.0, 100.0])
        r = rng.uniform(0.05, 1.0, n)
        pos = P3[:, :dim]
        d = pos[:, None, :] - pos[None, :, :]
        gap = np.sqrt(np.einsum("ijk,ijk->ij", d, d)) - (r[:, None] + r[None, :])
        np.fill_diagonal(gap, np.inf)
        assert clearance.min_gap_dense(P3, r, dim) == float(gap.min())
    assert clearance.min_gap_dense(np.zeros((1, 3)), np.ones(1), dim) == np.inf


@pytest.mark.parametrize("dim", [2, 3])
def test_gap_to_sphere_obstacles_is_the_numpy_expression_to_the_bit(dim):
    rng = np.random.default_rng(10 + dim)
    for _ in range(400):
        n, m = int(rng.integers(1, 30)), int(rng.integers(1, 6))
        P3, C = rng.normal(size=(n, 3)) * 5.0, rng.normal(size=(m, 3)) * 5.0
        r, R = rng.uniform(0.05, 1.0, n), rng.uniform(0.1, 2.0, m)
        want = min(float((np.linalg.norm(P3[:, :dim] - C[k, :dim], axis=1) - r - R[k]).min())
                   for k in range(m))
        assert clearance.min_gap_to_spheres(P3, r, C, R, dim) == want


def _shapes_world():
    """Sphere agents among a box, a capsule, a cylinder and an ellipsoid
    (MuJoCo's distance for the last two is its convex search)."""
    scene = load_scene({
        "name": "shapes", "timestep": 0.05, "duration": 1.0,
        "agents": [{"position": [-6.0 + 2.0 * i, -4.0], "goal": [0.0, 4.0], "radius": 0.3}
                   for i in range(7)],
        "obstacles": [
            {"shape": "box", "position": [-3.0, 0.0], "size": [1.0, 0.4], "yaw": 0.5},
            {"shape": "capsule", "position": [0.5, 0.0], "radius": 0.3, "length": 2.0,
             "yaw": 1.1},
            {"shape": "disc", "position": [3.0, 0.0], "radius": 0.6},
        ]})
    return World(scene)


def test_bounding_box_bound_never_exceeds_mujocos_distance():
    world = _shapes_world()
    model, data = world.model, world.data
    mujoco.mj_forward(model, data)
    extra = []
    # (the scene's geoms plus a cylinder and an ellipsoid, turned: MuJoCo's
    # convex search, not a primitive formula)
    spec = mujoco.MjSpec()
    body = spec.worldbody
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.5, 0.7, 0],
                  pos=[1.0, 2.0, 0.3], quat=[0.9, 0.3, 0.2, 0.1])
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_ELLIPSOID, size=[0.8, 0.3, 0.5],
                  pos=[-1.0, 2.5, 0.2], quat=[0.7, 0.1, 0.6, 0.2])
    probe = body.add_body(pos=[0, 0, 0], mocap=True)
    probe.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.3, 0, 0])
    m2 = spec.compile()
    d2 = mujoco.MjData(m2)
    rng = np.random.default_rng(3)
    fromto = np.zeros(6)
    for _ in range(300):
        p = rng.uniform(-4.0, 4.0, 3)
        d2.mocap_pos[0] = p
        mujoco.mj_forward(m2, d2)
        for g in (0, 1):
            lb = clearance.sphere_gap_lower(d2.geom_xpos[2], 0.3, d2.geom_xpos[g],
                                            d2.geom_xmat[g], m2.geom_aabb[g])
            dist = mujoco.mj_geomDistance(m2, d2, 2, g, 1.0e3, fromto)
            extra.append(dist - lb)
    for i, ag in enumerate(world.agent_geoms):
        for g in world.obstacle_geoms:
            lb = clearance.sphere_gap_lower(data.geom_xpos[ag[0]], model.geom_size[ag[0], 0],
                                            data.geom_xpos[g], data.geom_xmat[g],
                                            model.geom_aabb[g])
            extra.append(mujoco.mj_geomDistance(model, data, int(ag[0]), int(g), 1.0e3, fromto)
                         - lb)
    assert min(extra) >= -1e-9
    assert max(extra) > 0.01   # (a bound, not the distance: the boxes hold rounder shapes)


def test_pruned_search_finds_the_minimum_of_every_pair():
    world = _shapes_world()
    model, data = world.model, world.data
    mon = ContactMonitor(model, world.agent_geoms, world.obstacle_geoms)
    rng = np.random.default_rng(5)
    fromto = np.zeros(6)
    want = np.inf
    original = mujoco.mj_geomDistance
    for _ in range(60):
        data.qpos[:] = rng.uniform(-5.0, 5.0, model.nq)   # (planar slide joints)
        mujoco.mj_forward(model, data)
        for ag in world.agent_geoms:
            for g in world.obstacle_geoms:
                want = min(want, original(model, data, int(ag[0]), int(g), 1.0e3, fromto))
        mon.update(data)
        assert mon.report.min_obstacle_clearance == want


def test_pruned_search_asks_mujoco_for_few_pairs(monkeypatch):
    world = _shapes_world()
    model, data = world.model, world.data
    mon = ContactMonitor(model, world.agent_geoms, world.obstacle_geoms)
    calls = []
    original = mujoco.mj_geomDistance
    monkeypatch.setattr(mujoco, "mj_geomDistance",
                        lambda *a: calls.append(a[2:4]) or original(*a))
    mujoco.mj_forward(model, data)
    mon.update(data)
    first = len(calls)
    n_box = sum(model.geom_type[g] != mujoco.mjtGeom.mjGEOM_SPHERE for g in world.obstacle_geoms)
    # (the disc obstacle's gap comes first and already bounds the search)
    assert 1 <= first <= len(world.agent_geoms) * n_box
    calls.clear()
    for _ in range(10):
        mon.update(data)   # (the same state: only the pair that set the minimum is near it)
    assert len(calls) == 10 and len(set(calls)) == 1
    g_a, g_o = calls[0]
    fromto = np.zeros(6)
    assert original(model, data, g_a, g_o, 1.0e3, fromto) == mon.report.min_obstacle_clearance
