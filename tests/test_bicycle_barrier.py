"""The kinematic bicycle's sampled-data braking barrier (mjcbf.barriers.bicycle,
mjcbf.qp.bicycle_kernel): the arc bound against brute force, the brake
satisfies every row, one zero-order-hold step (exact arc and MuJoCo's)
keeps h(t + dt) >= (1 - gamma) h(t), and the kernel equals the spec."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

import mjcbf  # noqa: F401  (registers every vehicle)
from mjcbf.barriers import bicycle as bb
from mjcbf.controllers.cbfvo.barrier import barrier_of_groups
from mjcbf.errors import SceneError
from mjcbf.qp import bicycle_kernel
from mjcbf.scenefile import load_scene
from mjcbf.world import World

DT, CAP, UMAX, VMAX, KAPPA, ALPHA = 0.05, 3.0, 3.0, 10.0, 2.0, 10.0
GAMMA = min(1.0, ALPHA * DT)


def _arc(x, k, s):
    """Exact pose after an arc of length s (...) with curvature k (...) from x (..., 3)."""
    th = x[..., 2]
    small = np.abs(k * s) < 1e-9
    ks = np.where(small, 1.0, k)
    dx = np.where(small, s * np.cos(th), (np.sin(th + k * s) - np.sin(th)) / ks)
    dy = np.where(small, s * np.sin(th), (np.cos(th) - np.cos(th + k * s)) / ks)
    return np.stack([x[..., 0] + dx, x[..., 1] + dy, th + k * s], axis=-1)


def _a_top(v):
    return np.maximum(np.minimum(UMAX, (VMAX - v) / DT), bb.brake(v, CAP, DT))


def _states(rng, n):
    theta = rng.uniform(-np.pi, np.pi, n)
    v = np.where(rng.random(n) < 0.2, rng.uniform(0, 0.15, n), rng.uniform(0, 4, n))
    ang = rng.uniform(-np.pi, np.pi, n)
    dist = rng.uniform(2.3, 6.0, n)
    p = dist[:, None] * np.stack([np.cos(ang), np.sin(ang)], axis=1)   # p_j - p_i
    return theta, v, p


def _h(p, v, delta, vj=None):
    h = np.linalg.norm(p, axis=-1) - delta - bb.sigma(v, CAP, DT)
    return h if vj is None else h - bb.sigma(vj, CAP, DT)


def test_arc_bound_against_brute_force_over_arcs():
    rng = np.random.default_rng(0)
    ks = np.linspace(-KAPPA, KAPPA, 201)
    for _ in range(300):
        th, s = rng.uniform(-np.pi, np.pi), rng.uniform(0.0, 0.6)
        n = rng.normal(size=2)
        n /= np.linalg.norm(n)
        e, ep = np.array([np.cos(th), np.sin(th)]), np.array([-np.sin(th), np.cos(th)])
        c, cp = n @ e, abs(n @ ep)
        end = _arc(np.array([0.0, 0.0, th])[None].repeat(len(ks), 0), ks, s)
        exact = (end[:, :2] @ n).min()
        assert exact >= bb.arc_bound(c, cp, s, KAPPA) - 1e-12
        assert exact >= bb.arc_bound(c, cp, s, KAPPA, s_max=s + rng.uniform(0, 0.2)) - 1e-12
    # The chord bound is attained head-on, the curvature bound straight sideways.
    assert bb.arc_bound(-1.0, 0.0, 0.3, KAPPA) == pytest.approx(-0.3)
    assert bb.arc_bound(0.0, 1.0, 0.1, KAPPA) == pytest.approx(-KAPPA * 0.01 / 2)


def _rows(theta, v, p, vj_vec, brakes, delta=2.2):
    return bb.bicycle_brake_row(p, theta, v, vj_vec, delta, CAP, CAP, _a_top(v), KAPPA, ALPHA,
                                DT, brakes)


@pytest.mark.parametrize("brakes", [False, True])
def test_the_brake_satisfies_every_row_when_h_is_nonnegative(brakes):
    rng = np.random.default_rng(1)
    theta, v, p = _states(rng, 4000)
    vj = np.zeros_like(p)
    if brakes:
        ang = rng.uniform(-np.pi, np.pi, len(v))
        vj = rng.uniform(0, 3, len(v))[:, None] * np.stack([np.cos(ang), np.sin(ang)], 1)
    h, G, b = _rows(theta, v, p, vj, brakes)
    ok = h >= 0
    assert ok.sum() > 1000
    assert np.all(bb.brake(v, CAP, DT)[ok] <= b[ok] + 1e-12)
    assert np.all(G[..., 0] == 0) and np.all(G[..., 1] == 1)
    # Without the H_TOL clamp: the chord bound's root alone admits the brake.
    p_hat = p / np.linalg.norm(p, axis=1)[:, None]
    rhs = -0.5 * GAMMA * h if brakes else -GAMMA * h - DT * np.einsum("qi,qi->q", p_hat, vj)
    chord = bb._upper_root(-1.0, 0.0, v, CAP, DT, rhs)
    assert np.all(bb.brake(v, CAP, DT)[ok] <= chord[ok] + 1e-9)


def _step_ok(rng, theta, v, p, vj_vec, brakes, n_inputs=20):
    """Random admissible inputs satisfying agent i's row (and for a braking
    j, j's mirrored row): the exact arcs keep h(t + dt) >= (1 - gamma) h."""
    delta = 2.2
    h, _, b = _rows(theta, v, p, vj_vec, brakes)
    lo = bb.brake(v, CAP, DT)
    hi = np.minimum(b, _a_top(v))
    checked = 0
    for _ in range(n_inputs):
        a = lo + (hi - lo) * rng.random(len(v))
        k = rng.uniform(-KAPPA, KAPPA, len(v))
        use = hi >= lo
        s = v * DT + 0.5 * a * DT * DT
        xi = _arc(np.stack([np.zeros_like(v), np.zeros_like(v), theta], 1), k, s)
        if brakes:
            # j: a car at p with its own state and its own row.
            th_j = np.arctan2(vj_vec[:, 1], vj_vec[:, 0])
            v_j = np.linalg.norm(vj_vec, axis=1)
            hj, _, bj = bb.bicycle_brake_row(-p, th_j, v_j, v[:, None] * np.stack(
                [np.cos(theta), np.sin(theta)], 1), delta, CAP, CAP, _a_top(v_j), KAPPA, ALPHA,
                DT, True)
            assert np.allclose(hj, h, atol=1e-12)
            lo_j, hi_j = bb.brake(v_j, CAP, DT), np.minimum(bj, _a_top(v_j))
            use &= hi_j >= lo_j
            a_j = lo_j + (hi_j - lo_j) * rng.random(len(v))
            s_j = v_j * DT + 0.5 * a_j * DT * DT
            xj = _arc(np.stack([p[:, 0], p[:, 1], th_j], 1), rng.uniform(-KAPPA, KAPPA, len(v)),
                      s_j)
            h1 = _h(xj[:, :2] - xi[:, :2], v + a * DT, delta, v_j + a_j * DT)
        else:
            pj = p + DT * vj_vec
            h1 = _h(pj - xi[:, :2], v + a * DT, delta)
        assert np.all(h1[use] >= (1 - GAMMA) * h[use] - 1e-9)
        checked += int(use.sum())
    return checked


@pytest.mark.parametrize("case", ["static", "passive", "two_cars"])
def test_zero_order_hold_step_keeps_the_decay_condition(case):
    rng = np.random.default_rng({"static": 2, "passive": 3, "two_cars": 4}[case])
    theta, v, p = _states(rng, 3000)
    vj = np.zeros_like(p)
    if case != "static":
        ang = rng.uniform(-np.pi, np.pi, len(v))
        vj = rng.uniform(0, 3, len(v))[:, None] * np.stack([np.cos(ang), np.sin(ang)], 1)
    assert _step_ok(rng, theta, v, p, vj, case == "two_cars") > 10000


def test_the_row_is_not_loose_head_on():
    """Head-on at a wall at rest, the largest admissible a meets the condition
    with equality up to the chord bound (which is exact head-on)."""
    theta, v, p = np.array([0.0]), np.array([2.0]), np.array([[4.0, 0.0]])
    h, _, b = _rows(theta, v, p, np.zeros((1, 2)), False)
    a = b[0]
    s = v[0] * DT + 0.5 * a * DT * DT
    h1 = 4.0 - s - 2.2 - bb.sigma(v[0] + a * DT, CAP, DT)
    assert h1 == pytest.approx((1 - GAMMA) * h[0], abs=1e-9)


def test_kernel_equals_the_specification():
    rng = np.random.default_rng(5)
    k, M = 6, 10
    P = rng.uniform(-6, 6, (M, 2))
    V = rng.uniform(-2, 2, (M, 2))
    R = rng.uniform(0.5, 1.2, M)
    share = np.where(np.arange(M) < 8, 2.0, 1.0)
    cap = np.full(M, CAP)
    brakes = np.arange(M) < 5
    lin = np.where(np.arange(M) < 3, 0.5, 0.0)   # (3 cars, then discs of the shared barrier)
    idx = np.arange(k)
    n_ = np.repeat(np.arange(k), M)
    j_ = np.tile(np.arange(M), k)
    keep = n_ != j_
    n_, j_ = n_[keep], j_[keep]
    kappa = np.where(j_ >= 8, 0.0, -1.0)          # two "closest points" (never brake)
    theta = rng.uniform(-np.pi, np.pi, k)
    speed = rng.uniform(0, 3, k)
    p_i = P[:k].copy()
    U_ref = np.stack([np.zeros(k), np.full(k, UMAX)], 1)
    ones = np.ones(k)
    hmin, G, b, owner, shares, bad, hmin_a = bicycle_kernel.bicycle_rows(
        n_, j_, kappa, idx, P, V, R, share, cap, brakes, lin, p_i, theta, speed, U_ref, CAP * ones,
        UMAX * ones, _a_top(speed), KAPPA * ones, ALPHA * ones, DT, 1e-6)
    h, _, b_spec = bb.bicycle_brake_row(P[j_] - p_i[n_], theta[n_], speed[n_], V[j_],
                                        R[j_] + R[n_], CAP, CAP, _a_top(speed)[n_], KAPPA,
                                        ALPHA, DT, brakes[j_], lin[j_])
    kept = UMAX > b_spec - 1e-6
    assert kept.sum() >= 5
    np.testing.assert_allclose(b, b_spec[kept], rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(owner, n_[kept])
    np.testing.assert_array_equal(shares, share[j_[kept]])
    assert hmin == pytest.approx(h[kappa < 0].min(), abs=1e-12)
    np.testing.assert_allclose(hmin_a, [h[n_ == n].min() for n in range(k)], atol=1e-12)
    np.testing.assert_array_equal(bad, [bool(np.any(b_spec[kept & (n_ == n)] < UMAX))
                                        for n in range(k)])


def _car_world(barrier="sampled", agents=None):
    agents = agents or [{"position": [0.0, 0.0], "goal": [30.0, 0.0], "radius": 1.0}]
    return World(load_scene({"name": "one", "dynamics": "bicycle", "timestep": DT,
                             "duration": 5.0, "params": {"barrier": barrier},
                             "agents": agents}))


def test_mujoco_step_keeps_the_decay_condition():
    """The same check through MuJoCo's step of the bicycle (its Simpson-rule
    position is exact to O(dt^5): tolerance 1e-7 m)."""
    world = _car_world()
    veh = world.groups[0].vehicle
    model, data = world.model, world.data
    L, kmax = float(veh.L[0]), float(veh.steer_max[0] / veh.L[0])
    umax, vmax = float(veh.u_max[0]), float(veh.v_max[0])
    rng = np.random.default_rng(6)
    n_checked = 0
    for _ in range(300):
        theta, v = rng.uniform(-np.pi, np.pi), rng.uniform(0, 3)
        ang, dist = rng.uniform(-np.pi, np.pi), rng.uniform(2.3, 5)
        obst = dist * np.array([math.cos(ang), math.sin(ang)])
        a_top = max(min(umax, (vmax - v) / DT), -min(umax, v / DT))
        h, _, b = bb.bicycle_brake_row(obst, theta, v, np.zeros(2), 2.2, umax, umax, a_top, kmax,
                                       ALPHA, DT, False)
        lo = -min(umax, v / DT)
        if h < 0 or min(b, a_top) < lo:
            continue
        a = rng.uniform(lo, min(b, a_top))
        data.qpos[veh.qx[0]], data.qpos[veh.qy[0]], data.qpos[veh.qth[0]] = 0.0, 0.0, theta
        data.act[veh.act_speed[0]] = v
        veh.write_ctrl(data, np.array([[rng.uniform(-1, 1) * kmax * L, a]]), np.arange(1))
        mujoco.mj_step(model, data)
        x = veh.read_state(data)[0]
        h1 = np.linalg.norm(obst - x[:2]) - 2.2 - bb.sigma(x[3], umax, DT)
        assert h1 >= (1 - GAMMA) * h - 1e-7
        n_checked += 1
    assert n_checked > 100


def test_sampled_on_cars_selects_the_bicycle_row_and_bad_values_fail_in_one_line():
    world = _car_world()
    modes, cap = barrier_of_groups(world)
    assert modes == ["bicycle"] and cap[0] == world.params[0].u_max
    assert barrier_of_groups(_car_world("continuous"))[0] == ["continuous"]
    with pytest.raises(SceneError) as err:
        _car_world("bicycle")           # a mode, not a value of params.barrier
    assert "\n" not in str(err.value) and "params.barrier" in str(err.value)


def test_no_row_binds_beyond_the_query_radius():
    """Beyond bicycle_brake_radius every row holds on the whole input box
    (a_hi >= u_max), for reciprocal pairs and objects at constant velocity."""
    rng = np.random.default_rng(7)
    delta, x = 2.2, 4.0
    r = bb.bicycle_brake_radius(delta, x, UMAX, CAP, GAMMA, DT)
    n = 4000
    theta, v, _ = _states(rng, n)
    v = np.minimum(v, x)
    ang, dist = rng.uniform(-np.pi, np.pi, n), r + rng.uniform(0, 0.5, n)
    p = dist[:, None] * np.stack([np.cos(ang), np.sin(ang)], 1)
    aj = rng.uniform(-np.pi, np.pi, n)
    vj = rng.uniform(0, x, n)[:, None] * np.stack([np.cos(aj), np.sin(aj)], 1)
    for brakes in (False, True):
        _, _, b = _rows(theta, v, p, vj, brakes)
        assert np.all(b >= UMAX)


def test_agents_with_another_braking_row_count_as_objects_that_do_not_brake():
    """In mixed_cars_discs with ``params.mixed_pairs = "whole"`` the discs
    keep the sampled row and the cars their own; neither row is half of the
    other's pair condition, so each group sees the other's controlled agents
    with share 1 and capacity inf (its rows take the whole pair), and its own
    with share 2 (the shared barrier, the default: tests/test_mixed_barrier.py).
    A world with one row for every group gets the controller's arrays themselves."""
    from mjcbf.controllers import make_controller

    root = Path(__file__).resolve().parents[1]
    world = World(load_scene(root / "scenes/hard/mixed_cars_discs.toml",
                             overrides=['params.mixed_pairs="whole"']))
    ctrl = make_controller("cbfvo", world)
    assert len(set(ctrl.modes)) == 2      # (the cars keep their default, continuous, row)
    for gi, g in enumerate(world.groups):
        share, cap = ctrl.group_objects[gi]
        others = np.setdiff1d(np.arange(world.n), g.index)
        assert np.all(share[g.index] == 2.0) and np.all(share[others] == 1.0)
        assert np.all(np.isinf(cap[others])) and np.all(cap[g.index] == ctrl.cap[g.index])
    circle = World(load_scene(root / "scenes/circle12.toml"))
    c = make_controller("cbfvo", circle)
    assert c.group_objects[0][0] is c.guard_share and c.group_objects[0][1] is c.cap
