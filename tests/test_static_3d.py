"""Static obstacles in space (3-D scenes): the shapes' distances and MuJoCo's
closest points against hand geometry, the curvature term of boxes and
capsules, the sampled braking row under the zero-order hold, the
sphere_gate scene, and one-line errors for bad 3-D input."""

import math
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest

from mjcbf import barriers
from mjcbf.controllers.cbfvo import CbfVoController, static_spec
from mjcbf.controllers.cbfvo.static import StaticRows
from mjcbf.errors import SceneError
from mjcbf.scenefile import load_scene
from mjcbf.shapes import shape_of
from mjcbf.sim import run
from mjcbf.world import World

R = 0.5                      # agent radius, m
DELTA = R * 1.1              # inflated radius (default inflation 0.1), m
GATE = Path(__file__).resolve().parents[1] / "scenes" / "sphere_gate.toml"
QUAT = [0.9, 0.1, 0.3, 0.2]  # an oblique box orientation (normalised by the parser)
BOX = {"shape": "box", "position": [1.0, -0.5, 3.0], "size": [0.4, 1.0, 1.5], "quat": QUAT}
CAPSULE = {"shape": "capsule", "position": [0.0, 1.0, 3.0], "radius": 0.3, "length": 2.0,
           "axis": [1.0, 0.5, 2.0]}
SPHERE = {"position": [-1.0, 0.0, 3.0], "radius": 0.7}


def doc3(obstacles, agents=None, **top):
    agents = agents or [{"position": [-8.0, -8.0, 1.0], "goal": [8.0, 8.0, 1.0]}]
    return {"name": "t3", "dynamics": "double_integrator_3d", "duration": 5.0,
            "agents": agents, "obstacles": obstacles, **top}


def world3(*obstacles):
    return World(load_scene(doc3(list(obstacles))))


def quat_mat(q):
    q = np.asarray(q, dtype=float) / np.linalg.norm(q)
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, q)
    return m.reshape(3, 3)


def hand_box(p, ob):
    """Closest point (3,) of the box ``ob`` (scene entry) to ``p``."""
    Rm, c, h = quat_mat(ob["quat"]), np.array(ob["position"]), np.array(ob["size"])
    return c + Rm @ np.clip(Rm.T @ (p - c), -h, h)


def hand_capsule(p, ob):
    axis = np.array(ob["axis"]) / np.linalg.norm(ob["axis"])
    c = np.array(ob["position"])
    foot = c + np.clip((p - c) @ axis, -ob["length"] / 2, ob["length"] / 2) * axis
    return foot + ob["radius"] * (p - foot) / np.linalg.norm(p - foot)


def random_points(rng, ob, m, lo=0.05, hi=3.0):
    """m agent centres whose sphere is clear of ``ob`` by lo..hi metres."""
    o = load_scene(doc3([ob])).obstacles[0]
    c, out = np.array(ob["position"]), []
    while len(out) < m:
        p = c + rng.normal(size=3) * 2.5
        if lo <= shape_of(o).signed_distance(o, p) - R <= hi:
            out.append(p)
    return out


@pytest.mark.parametrize("ob,hand", [(BOX, hand_box), (CAPSULE, hand_capsule)])
def test_mujoco_closest_points_and_shape_distances_match_hand_geometry(ob, hand):
    world = world3(ob)
    o = world.scene.obstacles[0]
    static = StaticRows(world)
    for p in random_points(np.random.default_rng(0), ob, 40):
        con = static.nearby(0, p, 0.0, distmax=50.0)
        c = hand(p, ob)
        np.testing.assert_allclose(con.p[0], c - p, atol=1e-9)          # MuJoCo's fromto
        assert shape_of(o).signed_distance(o, p) == pytest.approx(np.linalg.norm(c - p),
                                                                  abs=1e-9)
    assert static.exact and static.queries == 40


def test_compiled_geoms_stand_where_the_scene_says():
    world = world3(BOX, CAPSULE, SPHERE)
    m, d = world.model, world.data
    box, cap, sph = (int(g) for g in world.obstacle_geoms)
    np.testing.assert_allclose(m.geom_size[box], BOX["size"])
    np.testing.assert_allclose(d.geom_xmat[box].reshape(3, 3), quat_mat(QUAT), atol=1e-12)
    axis = np.array(CAPSULE["axis"]) / np.linalg.norm(CAPSULE["axis"])
    np.testing.assert_allclose(d.geom_xmat[cap].reshape(3, 3)[:, 2], axis, atol=1e-12)
    np.testing.assert_allclose(m.geom_size[cap, :2], [0.3, 1.0])
    for g, ob in ((box, BOX), (cap, CAPSULE), (sph, SPHERE)):
        np.testing.assert_allclose(d.geom_xpos[g], ob["position"])


def test_spheres_join_the_pairwise_arrays_in_space():
    world = world3(SPHERE, BOX)
    ctrl = CbfVoController(world)
    assert list(ctrl.static.as_disc) == [True, False]
    np.testing.assert_allclose(ctrl.obs_pos, [SPHERE["position"]])
    o = world.scene.obstacles[0]
    fromto = np.zeros(6)
    for p in random_points(np.random.default_rng(1), SPHERE, 10):
        d = world.data
        d.qpos[:3] = p
        mujoco.mj_kinematics(world.model, d)
        dist = mujoco.mj_geomDistance(world.model, d, int(world.agent_geoms[0][0]),
                                      int(world.obstacle_geoms[0]), 50.0, fromto)
        assert dist == pytest.approx(shape_of(o).signed_distance(o, p) - R, abs=1e-9)


def _h(static, p, v):
    con = static.nearby(0, p, float(np.linalg.norm(v)), distmax=50.0)
    h, *_ = barriers.h_brake(con.p, -v[None, :], DELTA, 1.0, con.kappa)
    return float(h[0]), con


AXIS_BOX = {"shape": "box", "position": [0.0, 0.0, 3.0], "size": [0.5, 0.5, 0.5],
            "quat": [1.0, 0.0, 0.0, 0.0]}
VERTICAL = {"shape": "capsule", "position": [0.0, 0.0, 3.0], "radius": 0.3, "length": 2.0,
            "axis": [0.0, 0.0, 1.0]}


@pytest.mark.parametrize("ob,p,v,feature", [
    (AXIS_BOX, (-1.5, 0.1, 3.2), (1.0, 0.4, -0.3), "face"),
    (AXIS_BOX, (-1.4, -1.3, 3.1), (0.8, 0.9, 0.5), "edge"),        # edge along z
    (AXIS_BOX, (-1.3, -1.2, 4.4), (0.8, 0.9, -0.7), "corner"),
    (VERTICAL, (-1.5, 0.3, 3.2), (1.0, 0.2, 0.6), "side"),          # the cylinder
    (VERTICAL, (-0.4, 0.3, 5.2), (0.3, -0.1, -1.0), "cap"),
])
def test_kappa_is_exact_on_faces_corners_caps_and_conservative_on_edges(ob, p, v, feature):
    """dh/dt of the row (shape kappa) against finite differences of the true
    h_c: equal where the boundary is flat or curves in every direction, below
    it (conservative) on an edge or a cylinder, where the point model
    (kappa = 1/D) over-predicts it."""
    static = StaticRows(world3(ob))
    p, v, u = np.array(p), np.array(v), np.array([0.3, -0.4, 0.2])
    eps = 1e-5
    h0, con = _h(static, p, v)
    h1, _ = _h(static, p + eps * v + 0.5 * eps**2 * u, v + eps * u)
    fd = (h1 - h0) / eps
    vv, a, B = -v[None, :], np.zeros((1, 3)), np.eye(3)[None]
    _, dp, dv, approaching = barriers.h_brake(con.p, vv, DELTA, 1.0, con.kappa)
    assert approaching[0]
    row = barriers.h_dot(dp, dv, vv, a, B, u[None, :])[0]
    _, dpp, dvp, _ = barriers.h_brake(con.p, vv, DELTA, 1.0)
    point = barriers.h_dot(dpp, dvp, vv, a, B, u[None, :])[0]
    if feature in ("edge", "side"):
        assert con.kappa[0] == 0.0
        assert row < fd - 1e-3 and point > fd + 1e-3
    else:
        assert row == pytest.approx(fd, abs=1e-4)
        D = float(np.linalg.norm(con.p[0]))
        assert con.kappa[0] == pytest.approx({"face": 0.0, "corner": 1.0 / D,
                                              "cap": 1.0 / (D + 0.3)}[feature])


@pytest.mark.parametrize("ob,hand", [(BOX, hand_box), (CAPSULE, hand_capsule)])
def test_sampled_row_keeps_h_c_of_the_true_distance_under_the_zero_order_hold(ob, hand):
    """Random safe states near the obstacle; every input of the 3-D input
    polyhedron that satisfies the controller's rows keeps the true
    h_c(t + dt) >= (1 - gamma) h_c(t) after one semi-implicit Euler step (the
    hold MuJoCo integrates); braking at the capacity along -p_hat is admissible."""
    world = world3(ob)
    ctrl = CbfVoController(world)
    static, veh = ctrl.static, world.groups[0].vehicle
    cap, dt = float(ctrl.cap[0]), world.scene.timestep
    gamma = min(1.0, world.params[0].alpha_c * dt)
    verts = veh.input_vertices(veh.read_state(world.data))[0]          # (42, 3)
    a, B = np.zeros((1, 3)), np.eye(3)[None]
    rng = np.random.default_rng(3)

    def true_h(p, v):
        c = hand(p, ob)
        D = float(np.linalg.norm(c - p))
        nu = min(0.0, float(-v @ (c - p)) / D)
        return D - DELTA - nu * nu / (2.0 * cap)

    checked = rows = 0
    for p in random_points(rng, ob, 150, lo=0.06, hi=2.5):
        v = rng.normal(size=3) * rng.uniform(0.0, 2.5)
        h = true_h(p, v)
        if h < 0.0:
            continue
        (G, b), = static_spec.rows(static, np.array([0]), p[None], v[None], a, B)
        rows += len(b)
        if len(b):
            p_hat = static.nearby(0, p, 0.0, distmax=50.0).p[0]
            brake = -cap * p_hat / np.linalg.norm(p_hat)
            assert np.all(G @ brake <= b + 1e-12)
        w = rng.dirichlet(np.full(len(verts), 0.3), size=40)
        U = np.concatenate([w @ verts, verts])
        for u in U[np.all(U @ G.T <= b + 1e-12, axis=1)]:
            v1 = v + dt * u
            assert true_h(p + dt * v1, v1) >= (1.0 - gamma) * h - 1e-9
            checked += 1
    assert rows > 50 and checked > 3000


def test_sphere_gate_loads_and_runs_without_contacts():
    scene = load_scene(GATE, overrides=["duration=4"])
    assert scene.n_agents == 12 and len(scene.obstacles) == 10
    assert {o.shape for o in scene.obstacles} == {"box", "disc", "capsule"}
    assert all(len(o.position) == 3 for o in scene.obstacles)
    res = run(scene)
    m = res.metrics
    assert m["collisions"] == 0 and m["obstacle_collisions"] == 0
    assert m["min_obstacle_clearance"] > 0.0 and res.controller.static.queries > 0
    pos = np.asarray(res.trajectory["pos"])
    assert pos.shape[2] == 3 and np.linalg.norm(pos[-1] - pos[0], axis=1).min() > 1.0


def test_3d_obstacles_survive_the_scene_document():
    yawed = {"shape": "box", "position": [5.0, 5.0, 1.0], "size": [1.0, 0.5, 1.0], "yaw": 0.4}
    scene = load_scene(doc3([BOX, CAPSULE, SPHERE, yawed]))
    again = load_scene(scene.to_document())
    for o, o2 in zip(scene.obstacles, again.obstacles):
        np.testing.assert_allclose(o.position, o2.position)
        for p in random_points(np.random.default_rng(4), SPHERE, 5):
            assert shape_of(o2).signed_distance(o2, p) == pytest.approx(
                shape_of(o).signed_distance(o, p), abs=1e-12)
    q = scene.obstacles[1].quat
    axis = quat_mat(q)[:, 0]
    np.testing.assert_allclose(axis, np.array(CAPSULE["axis"]) / math.sqrt(5.25), atol=1e-12)


BAD = [
    ({"position": [0.0, 0.0], "radius": 1.0}, "obstacles[0].position", "three numbers"),
    ({**BOX, "size": [0.4, 1.0]}, "obstacles[0].size", "three numbers"),
    ({**BOX, "size": [0.4, 0.0, 1.0]}, "obstacles[0].size", "> 0"),
    ({**BOX, "yaw": 0.3}, "obstacles[0].quat", "yaw or quat, not both"),
    ({**BOX, "quat": [0.0, 0.0, 0.0, 0.0]}, "obstacles[0].quat", "nonzero"),
    ({**BOX, "quat": [1.0, 0.0, 0.0]}, "obstacles[0].quat", "four numbers"),
    ({**CAPSULE, "axis": [0.0, 0.0, 0.0]}, "obstacles[0].axis", "nonzero"),
    ({**BOX, "axis": [0.0, 0.0, 1.0]}, "obstacles[0].axis", "unknown key"),
    ({"position": [0.0, 0.0, 1.0], "radius": 3.0}, "agents[0].position", "overlaps"),
]


@pytest.mark.parametrize("ob,field,words", BAD)
def test_bad_3d_obstacles_are_one_line_errors(ob, field, words):
    agents = [{"position": [0.0, 0.0, 2.0], "goal": [8.0, 8.0, 1.0]}]
    with pytest.raises(SceneError) as e:
        load_scene(doc3([ob], agents))
    msg = str(e.value)
    assert field in msg and words in msg and "\n" not in msg


@pytest.mark.parametrize("agent,field,words", [
    ({"position": [0.0, 0.0], "goal": [1.0, 1.0, 1.0]}, "agents[0].position", "three"),
    ({"position": [0.0, 0.0, 1.0], "goal": [1.0, 1.0, 1.0, 1.0]}, "agents[0].goal", "three"),
    ({"position": [0.0, 0.0, 1.0], "goal": [1.0, 1.0, 1.0], "velocity": [1.0, 0.0]},
     "agents[0].velocity", "three"),
    ({"position": [0.0, 0.0, 1.0], "goal": [1.0, 1.0], "dynamics": "double_integrator"},
     "agents[0].position", "two"),
])
def test_agents_table_takes_vectors_of_the_vehicle_dimension(agent, field, words):
    with pytest.raises(SceneError) as e:
        load_scene(doc3([], [agent]))
    msg = str(e.value)
    assert field in msg and words in msg and "\n" not in msg


def test_agents_table_in_space_and_worlds_built_in_code():
    scene = load_scene(doc3([], [{"position": [0.0, 0.0, 1.0], "goal": [3.0, 1.0, 2.0],
                                  "velocity": [0.1, 0.0, 0.2]}]))
    a = scene.agents[0]
    assert (a.position, a.goal, a.velocity) == ((0.0, 0.0, 1.0), (3.0, 1.0, 2.0),
                                                (0.1, 0.0, 0.2))
    assert World(scene).dim == 3
    o = load_scene(doc3([BOX])).obstacles[0]
    for bad, field in ((replace(o, size=(1.0, 1.0)), "obstacles[0].size"),
                       (replace(o, position=(0.0, 5.0)), "obstacles[0].position")):
        with pytest.raises(SceneError, match=field.replace("[", r"\[").replace("]", r"\]")):
            World(replace(scene, obstacles=(bad,)))
    planar = load_scene({"name": "p", "agents": [{"position": [0.0, 0.0], "goal": [1.0, 0.0]}],
                         "obstacles": [{"position": [5.0, 5.0], "radius": 1.0}]})
    with pytest.raises(SceneError, match="quat"):
        World(replace(planar, obstacles=(replace(planar.obstacles[0], quat=(0.0, 1.0, 0.0,
                                                                             0.0)),)))
    with pytest.raises(SceneError, match="unknown key"):
        load_scene({**planar.to_document(), "obstacles": [{"position": [5.0, 5.0],
                                                          "radius": 1.0, "quat": QUAT}]})
