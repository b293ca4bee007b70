"""Conflicts solved jointly (mjcbf.controllers.cbfvo.joint,
``params.joint_conflicts``): the un-split pair row, the clusters, a squeeze the
split cannot solve, and the barrier condition of every pair at the next step
under the zero-order hold when the joint QPs are solved."""

import math

import mujoco
import numpy as np
import pytest

import mjcbf
from mjcbf.controllers import make_controller
from mjcbf.controllers.cbfvo import CbfVoController, joint
from mjcbf.qp.rows import RowBlock
from mjcbf.scenefile import load_scene
from mjcbf.world import World

DT = 0.05
CAP = math.cos(math.pi / 16)


def _squeeze(joint_on, s0=1.0, w=0.5, gap_wall=0.002, h_pair=0.1, duration=0.1):
    """Agent 0 moving at s0 toward a disc obstacle it can just stop short of
    (h_c = gap_wall), agent 1 closing on it from behind at w (h_c = h_pair):
    with the even split agent 0 has no admissible input (test_pinning)."""
    d_o = 1.1 + s0 ** 2 / (2 * CAP) + gap_wall
    d = 1.1 + w ** 2 / (2 * CAP) + h_pair
    doc = {"name": "squeeze", "dynamics": "double_integrator", "method": "cbfvo",
           "timestep": DT, "duration": duration, "seed": 0,
           "params": {"joint_conflicts": joint_on},
           "obstacles": [{"shape": "disc", "position": [-d_o, 0.0], "radius": 0.5}],
           "agents": [{"position": [0.0, 0.0], "goal": [-9.0, 0.0], "velocity": [-s0, 0.0]},
                      {"position": [d, 0.0], "goal": [-9.0, 0.0], "velocity": [-s0 - w, 0.0]}]}
    return mjcbf.run(mjcbf.load_scene(doc)).metrics


def test_a_wall_and_neighbour_squeeze_is_solved_jointly_without_the_fallback():
    split = _squeeze(False)
    assert split["qp_conflicts"] >= 1
    assert split["fallback_relaxed"] == split["qp_failures"] and split["joint_resolved"] == 0
    both = _squeeze(True)
    assert both["qp_conflicts"] >= 1
    assert both["joint_resolved"] == both["qp_failures"] and both["joint_failed"] == 0
    assert both["fallback_relaxed"] == 0 and both["fallback_brake"] == 0
    assert both["hard_row_violations"] == 0 and both["min_h_c"] >= 0.0


def test_the_safety_line_says_by_construction_when_every_failure_is_solved_jointly():
    from mjcbf.cli.run import safety_claim

    assert safety_claim(_squeeze(True)).startswith("by construction")
    assert not safety_claim(_squeeze(False)).startswith("by construction")


def test_joint_conflicts_is_a_flag():
    with pytest.raises(mjcbf.MjcbfError, match="params.joint_conflicts: must be true or false"):
        mjcbf.Params(joint_conflicts=1)


def test_clusters_join_failed_agents_with_their_controlled_neighbours():
    # Local agents 0..4 (scene indices 10..14); agent 1 failed with rows
    # against 12 (controlled, share 2) and 30 (an obstacle, share 1); agent 3
    # failed with a row against 14 and one against 12: one cluster {1, 2, 3, 4}.
    obj = np.array([12, 30, 14, 12, 11], dtype=np.int64)
    owner = np.array([1, 1, 3, 3, 4], dtype=np.int64)
    share = np.array([2.0, 1.0, 2.0, 2.0, 2.0])
    hard = RowBlock(np.zeros((5, 2)), np.zeros(5), owner, 5, share, obj)
    idx = np.arange(10, 15)
    assert joint.clusters([1, 3], hard, idx) == [[1, 2, 3, 4]]
    assert joint.clusters([1], hard, idx) == [[1, 2]]
    # A failed agent whose only rows are against obstacles forms no cluster.
    assert joint.clusters([0], hard, idx) == []


def _scene(n, box, seed, joint_on=True, squeeze=False):
    """``n`` discs (radius 0.5 m) at least 1.15 m apart in a ``box`` square
    (m); with ``squeeze``, agents 1 and 2 on roughly opposite sides of agent 0
    at the origin."""
    rng = np.random.default_rng(seed)
    pts = []
    if squeeze:
        th = rng.uniform(0, 2 * np.pi)
        pts = [np.zeros(2)] + [r * np.array([np.cos(a), np.sin(a)]) for r, a in
                               ((rng.uniform(1.3, 2.5), th),
                                (rng.uniform(1.3, 2.5), th + np.pi + rng.normal(0, 0.3)))]
    while len(pts) < n:
        p = rng.uniform(-box / 2, box / 2, size=2)
        if all(np.linalg.norm(p - q) > 1.15 for q in pts):
            pts.append(p)
    agents = [{"position": list(map(float, p)), "goal": list(map(float, -3 * p)),
               "radius": 0.5} for p in pts]
    return load_scene({"name": "crowd", "timestep": DT, "duration": 1.0,
                       "params": {"joint_conflicts": joint_on}, "agents": agents})


def _pair_h(P, V, R, cap):
    """h_c of every pair (i < j) with the sampled capacity, and the pairs."""
    out = []
    for i in range(len(P)):
        for j in range(i + 1, len(P)):
            p, v = P[j] - P[i], V[j] - V[i]
            d = np.linalg.norm(p)
            nu = min(0.0, float(v @ p) / d)
            out.append(((i, j), d - (R[i] + R[j]) - nu * nu / (2 * cap)))
    return out


@pytest.mark.slow
def test_solved_joint_qps_keep_every_pairs_barrier_condition_under_the_hold():
    """Random packed crowds closing at speed, every pair with h_c >= 0: where
    every agent's QP or its joint QP is solved (no fallback), every pair's
    barrier at the next step, with the applied inputs held for dt (the
    double integrator's exact step), is at least (1 - gamma) h_c."""
    joint_cases = checked = 0
    for seed in range(50):
        scene = _scene(5, 3.4, seed, squeeze=seed % 2 == 1)
        world = World(scene)
        ctrl = make_controller("cbfvo", world)
        veh = world.groups[0].vehicle
        rng = np.random.default_rng(100 + seed)
        data = world.data
        cap = float(ctrl.cap[0])
        # Velocities toward the crowd's centre (with noise), each scaled down
        # to the largest speed at which every pair still has h_c >= 0.002 m:
        # states on the edge of the safe set, where conflicts arise.
        pos = np.stack([data.qpos[veh.dx], data.qpos[veh.dy]], axis=1)
        heading = -pos / np.maximum(np.linalg.norm(pos, axis=1, keepdims=True), 1e-9) \
            + rng.normal(0, 0.3, size=(5, 2))
        heading *= rng.uniform(1.0, 2.0, size=(5, 1)) / np.linalg.norm(heading, axis=1,
                                                                         keepdims=True)
        # One agent after the other, its speed bisected up to the edge.
        vel = np.zeros((5, 2))
        for k in range(5):
            lo, hi = 0.0, 1.0
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                vel[k] = mid * heading[k]
                ok = min(h for _, h in _pair_h(pos, vel, ctrl.R, cap)) >= 0.002
                lo, hi = (mid, hi) if ok else (lo, mid)
            vel[k] = lo * heading[k]
        data.qvel[veh.dx], data.qvel[veh.dy] = vel[:, 0], vel[:, 1]
        mujoco.mj_forward(world.model, data)
        _, P, V = world.read(data)
        h0 = _pair_h(P, V, ctrl.R, cap)
        if min(h for _, h in h0) < 0.0:
            continue
        U = ctrl.compute(data)[0]
        st = ctrl.stats
        if st.fallback_relaxed or st.fallback_brake:
            continue
        checked += 1
        joint_cases += st.joint_resolved > 0
        V1 = V + DT * U
        P1 = P + DT * V1
        gamma = min(1.0, float(ctrl.alpha_c[0]) * DT)
        for (pair, h), (_, h1) in zip(h0, _pair_h(P1, V1, ctrl.R, cap)):
            assert h1 >= (1.0 - gamma) * h - 1e-7, (seed, pair, h, h1)
    assert checked >= 40 and joint_cases >= 10, (checked, joint_cases)


def test_the_joint_row_is_the_sum_of_the_two_halves_the_kernel_builds():
    scene = _scene(2, 1.0, 3)
    world = World(scene)
    veh = world.groups[0].vehicle
    data = world.data
    data.qvel[veh.dx], data.qvel[veh.dy] = [0.7, -0.4], [0.2, 0.1]
    mujoco.mj_forward(world.model, data)
    ctrl = make_controller("cbfvo", world)
    ctrl.compute(data)
    hard = ctrl.last[0].hard
    assert hard.obj.tolist() == [1, 0] and hard.w.tolist() == [2.0, 2.0]
    X = world.read(data)[0][0]
    p, v, a, B = veh.point_dynamics(X)
    Ga, Gb, hab = joint.pair_row(ctrl, 0, 1, *ctrl._PV, p, v, a, B)
    np.testing.assert_allclose(Ga, hard.G[0], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(Gb, hard.G[1], rtol=1e-12, atol=1e-15)
    assert hab == pytest.approx(hard.h[0] + hard.h[1], rel=1e-12, abs=1e-14)


def test_the_safety_line_names_certified_joint_conflicts():
    from mjcbf.cli.run import safety_claim

    m = {"min_h_c": -0.01, "qp_failures": 5, "joint_resolved": 2, "fallback_relaxed": 3,
         "fallback_brake": 0, "hard_row_violations": 3, "qp_conflicts": 4, "joint_failed": 3,
         "joint_infeasible": 3, "collisions": 0, "obstacle_collisions": 0}
    line = safety_claim(m)
    assert line.startswith("by margin only")
    assert "3 with no admissible input for the agent and its neighbours (Farkas-certified)" in line
    assert "Farkas" not in safety_claim({**m, "joint_infeasible": 0})


def test_the_planar_half_row_equals_sampled_brake_row_to_the_bit():
    # pair_row's Python-float half row must repeat sampled_brake_row's numpy
    # operations exactly: the joint QPs (and the shipped scenes' digests) see
    # the same rows. Random states, with zeros, signed zeros, rest < 0 and
    # receding pairs among them.
    rng = np.random.default_rng(7)
    for t in range(3000):
        p = rng.normal(size=2) * 10.0 ** rng.uniform(-3, 2)
        v = rng.normal(size=2) * 10.0 ** rng.uniform(-3, 1)
        if t % 7 == 0:
            v[:] = 0.0
        if t % 11 == 0:
            p[:] = 0.0
        if t % 13 == 0:
            p[0], v[0] = -0.0, -0.0
        acc = rng.normal(size=2) if t % 3 else np.zeros(2)
        B = rng.normal(size=(2, 2)) if t % 2 else np.eye(2)
        args = (p, v, acc, B, rng.uniform(0.1, 2.0), rng.uniform(0.1, 5.0),
                rng.uniform(0.1, 100.0), float(rng.choice([0.01, 0.05, 0.1])))
        G1, b1 = joint._half_row(*args)
        G2, b2 = joint._half_row_nd(*args)
        assert G1.tobytes() == G2.tobytes()
        assert np.float64(b1).tobytes() == np.float64(b2).tobytes()
