"""Car-like agents: the kinematic bicycle and the wheeled (Ackermann) car."""

from __future__ import annotations

import numpy as np
import pytest

import mjcbf  # noqa: F401  (registers every vehicle)
import mujoco
from mjcbf import barriers
from mjcbf.vehicles.bicycle import bicycle_rhs
from mjcbf.scenefile import load_scene
from mjcbf.sim import run
from mjcbf.world import World


def _one_car(dynamics: str, heading: float = 0.0, goal=(30.0, 0.0), dt: float = 0.05,
             duration: float = 10.0, radius: float = 1.0) -> World:
    doc = {"name": "one", "dynamics": dynamics, "timestep": dt, "duration": duration,
           "agents": [{"position": [0.0, 0.0], "goal": list(goal), "radius": radius,
                       "heading": heading}]}
    return World(load_scene(doc))


def _rk4(x: np.ndarray, u: np.ndarray, L: float, h: float) -> np.ndarray:
    k1 = bicycle_rhs(x, u, L)
    k2 = bicycle_rhs(x + 0.5 * h * k1, u, L)
    k3 = bicycle_rhs(x + 0.5 * h * k2, u, L)
    k4 = bicycle_rhs(x + h * k3, u, L)
    return x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


# -- rows of the bicycle against finite differences of h along its own dynamics ------

@pytest.mark.parametrize("barrier", ["vo", "brake"])
def test_bicycle_rows_match_finite_differences(barrier):
    world = _one_car("bicycle")
    veh = world.groups[0].vehicle
    L = veh.L[0]
    rng = np.random.default_rng(3)
    eps = 1e-5
    checked = 0
    for _ in range(200):
        x = np.array([0.0, 0.0, rng.uniform(-np.pi, np.pi), rng.uniform(0.2, 3.0)])
        u = np.array([rng.uniform(-2, 2), rng.uniform(-3, 3)])
        pj = rng.uniform(-6, 6, size=2)
        vj = rng.uniform(-2, 2, size=2)
        r = 2.2

        def h_at(t):
            xt = _rk4(x, u, L, t)
            p_i, v_i, _, _ = veh.point_dynamics(xt[None])
            p, v = pj + t * vj - p_i[0], vj - v_i[0]
            if barrier == "vo":
                return barriers.h_vo(p, v, r)
            return barriers.h_brake(p, v, r, 3.0)

        h0, dh_dp, dh_dv, ok = h_at(0.0)
        if not ok or np.linalg.norm(pj) < r + 0.5:
            continue  # VO undefined, or not approaching (brake: dh/dv = 0 trivially)
        fd = (h_at(eps)[0] - h_at(-eps)[0]) / (2 * eps)
        p_i, v_i, a, B = veh.point_dynamics(x[None])
        v_rel = vj - v_i[0]
        analytic = barriers.h_dot(dh_dp, dh_dv, v_rel, a[0], B[0], u)
        assert analytic == pytest.approx(fd, rel=1e-5, abs=1e-6)
        # The row G u <= b is dh/dt + alpha h >= 0 written for the QP.
        G, b = barriers.cbf_row(h0, dh_dp, dh_dv, v_rel, a[0], B[0], 10.0)
        assert G @ u - b == pytest.approx(-(analytic + 10.0 * h0), rel=1e-9, abs=1e-9)
        checked += 1
    assert checked > 50


def test_bicycle_rows_at_rest_have_no_steering_and_no_nan():
    world = _one_car("bicycle")
    veh = world.groups[0].vehicle
    X = np.array([[0.0, 0.0, 0.3, 0.0]])
    p, v, a, B = veh.point_dynamics(X)
    assert np.all(np.isfinite(B)) and np.allclose(B[0, :, 0], 0.0)
    G_in, h_in, G_spd, h_spd = veh.input_rows(X, 0.05)
    assert np.all(np.isfinite(h_spd))
    # Forward only: at rest the car cannot decelerate further.
    assert np.any(G_spd[0] @ np.array([0.0, -1.0]) > h_spd[0])


# -- MuJoCo's motion is the bicycle's --------------------------------------------------

def test_mujoco_bicycle_matches_rk4_over_two_seconds():
    dt = 0.05
    world = _one_car("bicycle", heading=0.4, dt=dt)
    veh = world.groups[0].vehicle
    model, data = world.model, world.data
    x = veh.read_state(data)[0].copy()
    L = veh.L[0]
    steps = int(round(2.0 / dt))
    t = np.arange(steps) * dt
    # A steering and acceleration schedule, held constant over each step.
    U = np.stack([1.5 * np.sin(2.0 * t), np.where(t < 1.0, 2.5, -1.0)], axis=1)
    ref = x.copy()
    for n in range(steps):
        veh.write_ctrl(data, U[n:n + 1], np.arange(1))
        mujoco.mj_step(model, data)
        for _ in range(50):  # independent RK4, 50 sub-steps per control step
            ref = _rk4(ref, U[n], L, dt / 50)
    got = veh.read_state(data)[0]
    assert np.linalg.norm(got[:2] - ref[:2]) < 1e-5   # m, after about 3 m of driving
    assert got[2] == pytest.approx(ref[2], abs=1e-9)
    assert got[3] == pytest.approx(ref[3], abs=1e-9)
    assert np.linalg.norm(ref[:2] - x[:2]) > 2.0       # it did drive


def test_bicycle_at_rest_facing_away_is_not_stuck():
    world_scene = load_scene({
        "name": "away", "dynamics": "bicycle", "timestep": 0.05, "duration": 40.0,
        "agents": [{"position": [0.0, 0.0], "goal": [10.0, 0.0], "radius": 1.0,
                    "heading": np.pi}]})
    res = run(world_scene)
    assert res.metrics["success"]
    assert np.all(np.isfinite(res.trajectory["pos"]))


# -- the wheeled car -------------------------------------------------------------------

@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_wheeled_car_turns_the_way_it_is_steered(sign):
    world = _one_car("ackermann", dt=0.01)
    veh = world.groups[0].vehicle
    model, data = world.model, world.data
    assert model.opt.gravity[2] < 0
    for n in range(300):
        t = n * 0.01
        u = [[0.0, 1.5]] if t < 1.0 else [[sign * 0.5, 0.0]]
        veh.write_ctrl(data, np.array(u), np.arange(1))
        mujoco.mj_step(model, data)
        if n == 99:
            x1 = veh.read_state(data)[0].copy()
    x2 = veh.read_state(data)[0]
    assert x1[3] > 1.0 and x2[3] > 0.5                       # driving forward
    turned = x2[2] - x1[2]
    assert sign * turned > 0.5                               # rad, in the commanded sense


def test_wheel_floor_contacts_are_not_collisions(scenes_dir):
    scene = load_scene(scenes_dir / "ackermann2.toml", overrides=["duration=2.0"])
    res = run(scene)
    assert res.world.data.ncon > 0          # the tyres touch the floor
    assert res.metrics["collisions"] == 0   # but only chassis hulls count


# -- scenes, swapping, mixing ----------------------------------------------------------

def test_car_scenes_swap_without_contacts(scenes_dir):
    for name in ("cars2", "ackermann2"):
        res = run(load_scene(scenes_dir / f"{name}.toml"))
        m = res.metrics
        assert m["success"] and m["collisions"] == 0, name


def test_set_dynamics_swaps_the_vehicle(scenes_dir):
    s = load_scene(scenes_dir / "cars2.toml", overrides=["dynamics=ackermann"])
    assert {a.dynamics for a in s.agents} == {"ackermann"}
    assert s.params.steer_max == 1.0 and s.params.v_pref == 2.0
    s = load_scene(scenes_dir / "circle2.toml", overrides=["dynamics=bicycle"])
    assert {a.dynamics for a in s.agents} == {"bicycle"}
    assert s.params.u_max == 3.0 and s.params.alpha_vo == 100.0
    world = World(s)
    assert world.groups[0].vehicle.name == "bicycle"


def test_mixed_scene_disc_bicycle_and_wheeled_car():
    scene = load_scene({
        "name": "mixed", "dynamics": "bicycle", "timestep": 0.05, "duration": 60.0,
        "agents": [
            {"position": [-8.0, 0.0], "goal": [8.0, 0.0], "radius": 0.5,
             "dynamics": "double_integrator"},
            {"position": [8.0, 0.05], "goal": [-8.0, 0.05], "radius": 1.0},
            {"position": [0.05, -8.0], "goal": [0.05, 8.0], "radius": 1.0},
            {"position": [0.0, 8.0], "goal": [0.0, -8.0], "radius": 1.0,
             "dynamics": "ackermann"}]})
    world = World(scene)
    assert {g.vehicle.name for g in world.groups} == {"double_integrator", "bicycle",
                                                      "ackermann"}
    assert world.params[0].u_max == 1.0 and world.params[1].u_max == 3.0
    res = run(scene, world=world)
    m = res.metrics
    assert m["success"] and m["collisions"] == 0


def test_gravity_does_not_move_disc_agents():
    scene = load_scene({
        "name": "g", "dynamics": "double_integrator", "timestep": 0.05, "duration": 2.0,
        "stop_at_goal": False,
        "agents": [{"position": [0.0, 0.0], "goal": [5.0, 0.0], "radius": 0.5,
                    "velocity": [0.5, 0.25], "passive": True},
                   {"position": [0.0, 6.0], "goal": [5.0, 6.0], "radius": 1.0,
                    "dynamics": "ackermann", "passive": True}]})
    world = World(scene)
    assert world.model.opt.gravity[2] < 0
    model, data = world.model, world.data
    for _ in range(40):
        mujoco.mj_step(model, data)
    _, P, _ = world.read()
    assert P[0] == pytest.approx([0.5 * 2.0, 0.25 * 2.0], abs=1e-9)
    disc_geom = world.agent_geoms[0][0]
    assert not any(disc_geom in data.contact.geom[i] for i in range(data.ncon))


def test_passive_bicycle_car_keeps_its_speed_and_heading():
    scene = load_scene({
        "name": "p", "dynamics": "bicycle", "timestep": 0.05, "duration": 2.0,
        "stop_at_goal": False,
        "agents": [{"position": [0.0, 0.0], "goal": [10.0, 10.0], "radius": 1.0,
                    "velocity": [1.0, 1.0], "passive": True},
                   {"position": [0.0, 20.0], "goal": [10.0, 20.0], "radius": 1.0}]})
    res = run(scene)
    # Passive: heading toward the goal (45 degrees), speed = velocity along it.
    assert res.trajectory["pos"][-1, 0] == pytest.approx([2.0, 2.0], abs=1e-9)


def test_ackermann_inner_wheel_turns_more_about_one_centre():
    veh = _one_car("ackermann").groups[0].vehicle
    tan_phi = np.array([0.8, -0.8])
    left, right = veh.steering_angles(tan_phi, np.array([0, 0]))
    L, w2 = veh.L[0], veh.half_track[0]
    # Left turn: the left (inner) wheel turns more; both wheel axes meet the
    # rear-axle line at the turning centre R = L / tan(phi).
    assert left[0] > right[0] > 0 and right[1] < left[1] < 0
    for k in range(2):
        R = L / tan_phi[k]
        assert L / np.tan(left[k]) + w2 == pytest.approx(R)
        assert L / np.tan(right[k]) - w2 == pytest.approx(R)
