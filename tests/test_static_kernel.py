"""Boxes and capsules through the compiled path: analytic closest points
(mjcbf.shapes.closest) against mujoco.mj_geomDistance, the pair kernel's rows
of closest points against the numpy specification (controllers.cbfvo.static_spec)
in the sampled, continuous and stopping modes, and the cut-off."""

import math

import mujoco
import numpy as np
import pytest

from mjcbf import barriers
from mjcbf.controllers.cbfvo import CbfVoController, static_spec
from mjcbf.scenefile import load_scene
from mjcbf.sim import run
from mjcbf.world import World

R = 0.5
PLANE = [{"shape": "box", "position": [0.0, 0.0], "size": [0.6, 0.3], "yaw": 0.7},
         {"shape": "capsule", "position": [2.5, 1.0], "radius": 0.3, "length": 1.4,
          "yaw": -1.1},
         {"shape": "box", "position": [-2.0, 2.0], "size": [0.2, 1.5], "yaw": 0.0}]
SPACE = [{"shape": "box", "position": [0.0, 0.0, 3.0], "size": [0.6, 0.3, 0.8],
          "quat": [0.9, 0.2, -0.3, 0.25]},
         {"shape": "capsule", "position": [2.5, 1.0, 3.5], "radius": 0.3, "length": 1.4,
          "axis": [0.3, -0.5, 0.8]},
         {"shape": "box", "position": [-2.0, 2.0, 3.0], "size": [0.2, 1.5, 0.4], "yaw": 0.4}]


def world_of(obstacles, dim, start=(-6.0, -5.0), **top):
    dyn = "double_integrator" if dim == 2 else "double_integrator_3d"
    z = [] if dim == 2 else [3.0]
    doc = {"name": "t", "dynamics": dyn, "duration": 10.0, "obstacles": obstacles,
           "agents": [{"position": list(start) + z, "goal": [6.0, 5.0] + z}], **top}
    return World(load_scene(doc))


def mj_distance(world, static, p):
    """Surface distances (K,) of agent 0's sphere at ``p`` to each obstacle geom."""
    d = mujoco.MjData(world.model)
    mujoco.mj_kinematics(world.model, d)
    g = int(world.agent_geoms[0][0])
    d.geom_xpos[g] = (p[0], p[1], static._z[0]) if len(p) == 2 else p
    fromto = np.zeros(6)
    return np.array([mujoco.mj_geomDistance(world.model, d, g, int(o), 50.0, fromto)
                     for o in world.obstacle_geoms])


def sample(rng, obstacles, dim, m):
    """Centres near the obstacles: far, touching, penetrating and inside."""
    out = []
    for _ in range(m):
        c = np.asarray(rng.choice(obstacles)["position"], dtype=float)
        out.append(c + rng.normal(size=dim) * rng.choice([0.3, 0.8, 1.5]))
    return out


@pytest.mark.parametrize("dim", [2, 3])
def test_closest_points_match_mj_geom_distance(dim):
    obstacles = PLANE if dim == 2 else SPACE
    world = world_of(obstacles, dim)
    static = CbfVoController(world).static
    assert static._packed is not None
    rng = np.random.default_rng(dim)
    kinds = {"outside": 0, "penetrating": 0, "inside": 0}
    for p in sample(rng, obstacles, dim, 300):
        near = static.nearby(0, p, 0.0, distmax=50.0)       # compiled, analytic
        ref = static._mj_nearby(0, p, 50.0)                  # one MuJoCo query per pair
        np.testing.assert_array_equal(near.k, ref.k)
        np.testing.assert_allclose(near.p, ref.p, atol=1e-9)
        np.testing.assert_allclose(near.kappa, ref.kappa, rtol=1e-9, atol=1e-9)
        D = np.linalg.norm(near.p, axis=1)
        mj = mj_distance(world, static, p)
        for k, Dk in zip(near.k, D):
            if mj[k] > -R + 1e-6:                             # centre outside
                assert Dk - R == pytest.approx(mj[k], abs=1e-9)
                kinds["outside" if mj[k] > 0 else "penetrating"] += 1
            else:                                             # centre inside: 1e-9 m,
                assert Dk == pytest.approx(1e-9)              # toward the centre
                kinds["inside"] += 1
    assert min(kinds.values()) > 0                            # every case was sampled


def test_plugin_shapes_fall_back_to_mujoco_queries():
    world = world_of(PLANE, 2)
    ctrl = CbfVoController(world)
    static = ctrl.static
    rng = np.random.default_rng(5)
    P = np.array(sample(rng, PLANE, 2, 12))
    V = rng.normal(size=(12, 2))
    idx = np.zeros(12, dtype=np.int64)
    compiled = static.closest(idx, P, V)
    static._packed = None                                     # as for an unknown shape
    queried = static.closest(idx, P, V)
    assert len(compiled.n) > 0
    np.testing.assert_array_equal(compiled.n, queried.n)
    np.testing.assert_array_equal(compiled.k, queried.k)
    np.testing.assert_allclose(compiled.p, queried.p, atol=1e-9)
    np.testing.assert_allclose(compiled.kappa, queried.kappa, atol=1e-9)


def _same_rows(G, h, Gk, hk, verts, tol=1e-6):
    """Every specification row that can bind on the input polygon is one of
    the kernel's, and the kernel has no other (rows ``G u <= h``)."""
    can_bind = (verts @ G.T).max(axis=0) > h - tol if len(h) else np.zeros(0, dtype=bool)
    assert len(hk) == int(can_bind.sum())
    for g, b in zip(G[can_bind], h[can_bind]):
        err = np.abs(Gk - g).max(axis=1) + np.abs(hk - b)
        assert err.min() < 1e-9 * (1.0 + abs(b))


CARS = {"dynamics": "bicycle", "params": {"v_pref": 2.0}}
STOPPING = {"dynamics": "bicycle", "params": {"v_pref": 2.0, "barrier": "stopping"}}


@pytest.mark.parametrize("top,dim,mode", [({}, 2, "sampled"), ({}, 3, "sampled"),
                                          (CARS, 2, "continuous"), (STOPPING, 2, "stopping")])
def test_kernel_rows_of_closest_points_are_the_specification(top, dim, mode):
    """One agent among boxes and capsules (its only rows are theirs), stepped
    with the controller: at every step its hard and soft rows are those of
    static_spec (sampled; continuous with the u_max guard; stopping)."""
    obstacles = PLANE if dim == 2 else SPACE
    world = world_of(obstacles, dim, start=(-2.2, -1.8), **top)
    ctrl = CbfVoController(world)      # its path crosses the first obstacle
    assert ctrl.modes == [mode]
    veh = world.groups[0].vehicle
    checked = 0
    for _ in range(120):
        ctrl(world.model, world.data)
        step = ctrl.last[0]
        X = veh.read_state(world.data)
        p_i, v_i, a, B = veh.point_dynamics(X)
        verts = veh.input_vertices(X)[0]
        (G, h), = static_spec.rows(ctrl.static, step.index, p_i, v_i, a, B)
        (Gs, hs, ws), = static_spec.soft_rows(ctrl.static, step.index, p_i, v_i, a, B)
        _same_rows(G, h, step.hard.G, step.hard.h, verts)
        _same_rows(Gs, hs, step.soft.G, step.soft.h, verts)
        keep = (verts @ Gs.T).max(axis=0) > hs - 1e-6 if len(hs) else []
        np.testing.assert_allclose(np.sort(step.soft.w), np.sort(ws[keep]), rtol=1e-9)
        checked += len(h)
        mujoco.mj_step(world.model, world.data)
    assert checked > 0


@pytest.mark.parametrize("dim", [2, 3])
def test_cut_off_drops_only_rows_that_cannot_bind(dim):
    """Obstacles beyond the cut-off of StaticRows._distmax: their rows, built
    with no cut-off, hold on the whole input polygon."""
    obstacles = PLANE if dim == 2 else SPACE
    world = world_of(obstacles, dim)
    ctrl = CbfVoController(world)
    static, veh = ctrl.static, world.groups[0].vehicle
    verts = veh.input_vertices(veh.read_state(world.data))[0]
    a, B = np.zeros((1, dim)), np.eye(dim)[None]
    rng = np.random.default_rng(11)
    dropped = 0
    for p in sample(rng, obstacles, dim, 200):
        v = rng.normal(size=dim) * rng.uniform(0.0, 2.0)
        kept = set(static.nearby(0, p, float(np.linalg.norm(v))).k.tolist())
        every = static.nearby(0, p, 0.0, distmax=1e3)
        for k, rel in zip(every.k, every.p):
            if k in kept:
                continue
            delta = R * (1.0 + world.params[0].inflation)
            _, G, b = barriers.sampled_brake_row(rel[None], -v[None], a, B, delta, ctrl.cap[0],
                                                 world.params[0].alpha_c, world.scene.timestep)
            assert (verts @ G[0]).max() <= b[0]
            dropped += 1
    assert dropped > 0


def test_car_among_boxes_and_capsules_stays_clear():
    """Bicycle cars (continuous row with the sampled guard) through a gap
    between a box and a capsule: no MuJoCo contact."""
    doc = {"name": "cars_box", "dynamics": "bicycle", "duration": 14.0,
           "params": {"v_pref": 2.0},
           "obstacles": [{"shape": "box", "position": [0.0, 2.4], "size": [0.4, 1.5],
                          "yaw": 0.2},
                         {"shape": "capsule", "position": [0.0, -2.4], "radius": 0.4,
                          "length": 2.0, "yaw": math.pi / 2}],
           "agents": [{"position": [-9.0, 0.3], "goal": [9.0, 0.3], "radius": 1.0},
                      {"position": [9.0, -0.3], "goal": [-9.0, -0.3], "radius": 1.0}]}
    res = run(load_scene(doc))
    m = res.metrics
    assert m["obstacle_collisions"] == 0 and m["collisions"] == 0
    assert res.controller.static.queries > 0
    assert m["min_obstacle_clearance"] > 0.0
