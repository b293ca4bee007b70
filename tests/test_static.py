"""Non-disc static obstacles in the controller (mjcbf.controllers.cbfvo.static):
MuJoCo distances vs hand geometry, the convex braking barrier vs finite
differences, and the wall row judged by MuJoCo contacts."""

import math

import mujoco
import numpy as np
import pytest

from mjcbf import barriers
from mjcbf.controllers.cbfvo import CbfVoConfig, CbfVoController, static_spec
from mjcbf.controllers.cbfvo.static import StaticRows
from mjcbf.scenefile import load_scene
from mjcbf.sim import run
from mjcbf.sim.contacts import ContactMonitor
from mjcbf.world import World

R = 0.5          # agent radius, m
INFL = 0.1       # default inflation


def world_with(obstacle, agent=(-4.0, 0.2), velocity=(0.0, 0.0), goal=(4.0, 0.2), **top):
    doc = {"name": "t", "duration": 10.0,
           "agents": [{"position": list(agent), "goal": list(goal), "velocity": list(velocity)}],
           "obstacles": [obstacle], **top}
    return World(load_scene(doc))


def rot(yaw):
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def hand_box(p, centre, half, yaw):
    """Closest point of a box to p and the centre distance."""
    local = rot(yaw).T @ (p - centre)
    q = np.clip(local, -half, half)
    c = centre + rot(yaw) @ q
    return c, float(np.linalg.norm(p - c))


def hand_capsule(p, centre, radius, length, yaw):
    axis = rot(yaw) @ np.array([1.0, 0.0])
    s = np.clip((p - centre) @ axis, -length / 2, length / 2)
    foot = centre + s * axis
    n = (p - foot) / np.linalg.norm(p - foot)
    return foot + radius * n, float(np.linalg.norm(p - foot) - radius)


def query(world, p):
    static = StaticRows(world)
    return static, static.nearby(0, np.asarray(p, dtype=float), 0.0, distmax=50.0)


BOX_POINTS = [(-2.0, 0.4), (-1.5, 3.5), (0.3, -3.2), (2.0, 2.9), (1.2, -0.7)]


@pytest.mark.parametrize("p", BOX_POINTS)
def test_box_distance_and_direction_match_hand_geometry(p):
    centre, half, yaw = np.array([0.2, -0.1]), np.array([0.3, 2.5]), 0.35
    world = world_with({"shape": "box", "position": centre.tolist(), "size": half.tolist(),
                        "yaw": yaw}, agent=(-6.0, 0.0))
    p = np.array(p)
    c, D = hand_box(p, centre, half, yaw)
    _, con = query(world, p)
    assert len(con.k) == 1
    assert np.linalg.norm(con.p[0]) == pytest.approx(D, abs=1e-6)
    assert con.p[0] / D == pytest.approx((c - p) / D, abs=1e-6)
    # And MuJoCo's raw signed surface distance at that point.
    g = int(world.agent_geoms[0][0])
    world.data.qpos[:2] = p
    mujoco.mj_forward(world.model, world.data)
    ft = np.zeros(6)
    d = mujoco.mj_geomDistance(world.model, world.data, g, int(world.obstacle_geoms[0]), 50.0, ft)
    assert d == pytest.approx(D - R, abs=1e-6)
    assert ft[3:5] == pytest.approx(c, abs=1e-6)


CAPSULE_POINTS = [(-1.0, 0.3), (2.6, 1.9), (-2.4, -1.6), (0.0, -1.2)]


@pytest.mark.parametrize("p", CAPSULE_POINTS)
def test_capsule_distance_and_direction_match_hand_geometry(p):
    centre, radius, length, yaw = np.array([0.0, 0.5]), 0.3, 3.0, 0.6
    world = world_with({"shape": "capsule", "position": centre.tolist(), "radius": radius,
                        "length": length, "yaw": yaw}, agent=(-6.0, -4.0))
    p = np.array(p)
    c, d_surface = hand_capsule(p, centre, radius, length, yaw)
    _, con = query(world, p)
    assert len(con.k) == 1
    D = np.linalg.norm(con.p[0])
    assert D == pytest.approx(d_surface, abs=1e-6)
    assert p + con.p[0] == pytest.approx(c, abs=1e-6)


def test_capsule_mjcf_lies_along_the_yawed_x_axis():
    """End points at centre +- L/2 (cos yaw, sin yaw): distance r at each end."""
    centre, radius, length, yaw = np.array([1.0, -1.0]), 0.25, 2.0, 1.1
    world = world_with({"shape": "capsule", "position": centre.tolist(), "radius": radius,
                        "length": length, "yaw": yaw}, agent=(-6.0, -4.0))
    axis = np.array([math.cos(yaw), math.sin(yaw)])
    for sign in (-1.0, 1.0):
        end = centre + sign * (length / 2 + radius + 1.0) * axis   # 1 m beyond the cap
        _, con = query(world, end)
        assert np.linalg.norm(con.p[0]) == pytest.approx(1.0, abs=1e-6)
        assert con.kappa[0] == pytest.approx(1.0 / (1.0 + radius))


def test_curvature_classification():
    world = world_with({"shape": "box", "position": [0.0, 0.0], "size": [0.5, 1.0]},
                       agent=(-6.0, 0.0))
    _, face = query(world, np.array([-1.2, 0.9]))
    _, corner = query(world, np.array([-1.2, 1.3]))
    assert face.kappa[0] == 0.0
    assert corner.kappa[0] == pytest.approx(1.0 / np.linalg.norm(corner.p[0]))


def _violation(G, h, u):
    """Largest amount by which u violates ``G u <= h`` (0 if none)."""
    return float(max(0.0, np.max(G @ u - h, initial=0.0)))


def true_h(static, world, p, v):
    """h_c from a fresh MuJoCo query at agent state (p, v)."""
    con = static.nearby(0, p, float(np.linalg.norm(v)), distmax=50.0)
    h, *_ = barriers.h_brake(con.p, -v[None, :], R * (1 + INFL), 1.0, con.kappa)
    return float(h[0]), con


@pytest.mark.parametrize("obstacle,p,v", [
    ({"shape": "box", "position": [0.0, 0.0], "size": [0.2, 3.0], "yaw": 0.3},
     (-1.2, 0.5), (1.0, -0.6)),                                             # oblique at a face
    ({"shape": "capsule", "position": [0.0, 0.0], "radius": 0.3, "length": 2.0},
     (-2.0, 0.6), (1.2, -0.2)),                                             # at an end cap
    ({"shape": "box", "position": [0.0, 0.0], "size": [0.5, 0.5]},
     (-1.1, -1.2), (0.8, 0.9)),                                             # at a corner
])
def test_row_predicts_dh_dt_and_point_model_does_not_on_faces_and_caps(obstacle, p, v):
    """The row's dh/dt (exact curvature) matches finite differences of the true
    h_c; the closest-point-as-point-obstacle model over-predicts it on a face
    and a cap (not conservative) and is exact at a corner."""
    world = world_with(obstacle, agent=(-6.0, -5.0))
    static = StaticRows(world)
    p, v = np.array(p), np.array(v)
    u = np.array([0.3, -0.4])
    eps = 1e-5
    h0, con = true_h(static, world, p, v)
    h1, _ = true_h(static, world, p + eps * v + 0.5 * eps**2 * u, v + eps * u)
    fd = (h1 - h0) / eps
    vv = -v[None, :]
    a, B = np.zeros((1, 2)), np.eye(2)[None]
    _, dp, dv, approaching = barriers.h_brake(con.p, vv, R * (1 + INFL), 1.0, con.kappa)
    assert approaching[0]
    exact = barriers.h_dot(dp, dv, vv, a, B, u[None, :])[0]
    assert exact == pytest.approx(fd, abs=1e-4)
    _, dpp, dvp, _ = barriers.h_brake(con.p, vv, R * (1 + INFL), 1.0)
    point = barriers.h_dot(dpp, dvp, vv, a, B, u[None, :])[0]
    if con.kappa[0] == pytest.approx(1.0 / np.linalg.norm(con.p[0])):
        assert point == pytest.approx(fd, abs=1e-4)
    else:
        assert point > fd + 1e-2


def wall_scene(yaw=0.0, shape="box", **extra):
    ob = {"shape": shape, "position": [0.0, 0.0], "yaw": yaw}
    if shape == "box":
        ob["size"] = [0.1, 3.0]
    else:
        ob.update(radius=0.2, length=6.0, yaw=yaw + math.pi / 2)
    # Full speed (v_max = 2 m/s) straight at the wall; goal behind it. Start
    # 3.4 m from the surface: h_c(0) = 3.9 - 0.55 - 2 = 1.35 m > 0.
    doc = {"name": "wall", "duration": 8.0, "stop_at_goal": False,
           "agents": [{"position": [-4.0, 0.2], "goal": [4.0, 0.2], "velocity": [2.0, 0.0]}],
           "obstacles": [ob], "params": {"v_pref": 2.0}}
    doc.update(extra)
    return load_scene(doc)


@pytest.mark.parametrize("yaw,shape", [(0.0, "box"), (0.5, "box"), (0.0, "capsule"),
                                       (-0.4, "capsule")])
def test_wall_row_keeps_full_speed_agent_off_the_wall(yaw, shape):
    res = run(wall_scene(yaw, shape))
    m = res.metrics
    assert m["obstacle_collisions"] == 0
    assert m["min_obstacle_clearance"] >= 0.0
    assert res.controller.static.queries > 0


def test_wall_without_static_rows_collides():
    """Control: the same run without braking rows touches the wall, so the test
    above can fail."""
    world = World(wall_scene())
    ctrl = CbfVoController(world, CbfVoConfig(use_vo=False, use_brake=False))
    mon = ContactMonitor(world.model, world.agent_geoms, world.obstacle_geoms)
    for _ in range(100):
        ctrl(world.model, world.data)
        mujoco.mj_step(world.model, world.data)
        mon.update(world.data)
    assert mon.report.obstacle_collisions >= 1


def test_vo_soft_rows_only_when_heading_at_the_obstacle():
    world = world_with({"shape": "box", "position": [0.0, 0.0], "size": [0.2, 3.0]},
                       agent=(-6.0, 0.0))
    static = StaticRows(world)
    a, B = np.zeros((1, 2)), np.eye(2)[None]
    p = np.array([[-1.5, 0.0]])
    head_on = static_spec.soft_rows(static, np.array([0]), p, np.array([[1.0, 0.0]]), a, B)[0]
    parallel = static_spec.soft_rows(static, np.array([0]), p, np.array([[0.0, 1.0]]), a, B)[0]
    G, h, w = head_on
    assert len(h) == 1 and len(w) == 1 and w[0] > 0
    assert len(parallel[1]) == 0
    # The head-on row forbids pushing on towards the wall: u = (1, 0) violates it.
    assert _violation(G, h, np.array([1.0, 0.0])) > 0


def test_far_obstacles_are_not_queried():
    world = world_with({"shape": "box", "position": [0.0, 0.0], "size": [0.2, 1.0]},
                       agent=(-30.0, 0.0))
    static = StaticRows(world)
    rows = static_spec.rows(static, np.array([0]), np.array([[-30.0, 0.0]]),
                       np.array([[1.0, 0.0]]), np.zeros((1, 2)), np.eye(2)[None])
    G, h = rows[0]
    assert len(h) == 0 and G.shape == (0, 2) and static.queries == 0


def test_discs_stay_in_the_pairwise_arrays():
    doc = {"name": "t", "agents": [{"position": [-4.0, 0.0], "goal": [4.0, 0.0]}],
           "obstacles": [{"position": [0.0, 2.0], "radius": 0.5},
                         {"shape": "box", "position": [0.0, -2.0], "size": [0.5, 0.5]}]}
    static = StaticRows(World(load_scene(doc)))
    assert static.as_disc.tolist() == [True, False]
    assert static.disc_radius[0] == 0.5


def test_step_guard_bounds_one_step_of_a_resting_agent_at_a_wall():
    """At rest beside a face the braking row is absent (not approaching); the
    sampled-data guard still forbids a full push at the wall, and any input it
    admits keeps h(t + dt) >= (1 - alpha_c dt) h(t) after a real MuJoCo step."""
    world = world_with({"shape": "box", "position": [0.0, 0.0], "size": [0.1, 3.0]},
                       agent=(-0.655, 0.0))
    static = StaticRows(world)
    p = np.array([[-0.655, 0.0]])  # h = 0.005 m
    v = np.zeros((1, 2))
    G, h = static_spec.rows(static, np.array([0]), p, v, np.zeros((1, 2)), np.eye(2)[None])[0]
    assert len(h) == 1                                # the guard only
    assert _violation(G, h, np.array([1.0, 0.0])) > 0  # full push at the wall
    h0, _ = true_h(static, world, p[0], v[0])
    # The largest admitted push straight at the wall, applied for one step.
    u_x = float(h[0] / G[0, 0])
    world.data.ctrl[:] = [u_x, 0.0]
    mujoco.mj_step(world.model, world.data)
    _, P, V = world.read()
    h1, _ = true_h(static, world, P[0], V[0])
    gamma = min(1.0, world.params[0].alpha_c * world.scene.timestep)
    assert h1 >= (1.0 - gamma) * h0 - 1e-9
    assert h1 == pytest.approx((1.0 - gamma) * h0, abs=1e-6)   # tight on a face
