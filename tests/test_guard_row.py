"""The discrete-time guard row (mjcbf.barriers.guard_row): the next-step
distance it promises, alone and shared by two controlled agents, against one
semi-implicit Euler step and one real MuJoCo step."""

import mujoco
import numpy as np
import pytest

from mjcbf import barriers
from mjcbf.scenefile import load_scene
from mjcbf.world import World

RNG = np.random.default_rng(11)
DT = 0.05


def _random_pairs(m, nu=2):
    p = RNG.normal(size=(m, 2)) * 2.0
    v = RNG.normal(size=(m, 2))
    a = RNG.normal(scale=0.3, size=(m, 2))
    B = RNG.normal(size=(m, 2, nu)) + np.eye(2, nu)[None]
    delta = np.linalg.norm(p, axis=1) * RNG.uniform(0.6, 1.1, size=m)
    return p, v, a, B, delta


def _next_p(p, v, a_i, B_i, u_i, a_j=None, B_j=None, u_j=None):
    """Relative position after one semi-implicit Euler step of length DT (j at
    constant velocity unless its input is given)."""
    dv = -(a_i + np.einsum("...ij,...j->...i", B_i, u_i))
    if u_j is not None:
        dv = dv + a_j + np.einsum("...ij,...j->...i", B_j, u_j)
    return p + DT * (v + DT * dv)


@pytest.mark.parametrize("nu", [2, 3])
def test_row_holds_exactly_when_the_next_step_keeps_the_distance(nu):
    # share = 1 (a passive neighbour or an obstacle): G u <= b iff the
    # next-step centre distance along p_hat is at least delta_g, and then the
    # true distance is too.
    m = 4000
    p, v, a, B, delta = _random_pairs(m, nu)
    u = RNG.normal(size=(m, nu)) * 4.0
    G, b = barriers.guard_row(p, v, a, B, delta, 1.0, DT)
    assert G.shape == (m, nu) and b.shape == (m,)
    p_hat = p / np.linalg.norm(p, axis=1)[:, None]
    p1 = _next_p(p, v, a, B, u)
    along = np.einsum("qi,qi->q", p_hat, p1)
    slack = b - np.einsum("qj,qj->q", G, u)
    np.testing.assert_allclose(slack, (along - delta), atol=1e-12)   # the same inequality
    ok = slack >= 0.0
    assert ok.any() and not ok.all()
    assert np.all(np.linalg.norm(p1[ok], axis=1) >= delta[ok] - 1e-12)


def test_two_controlled_agents_each_taking_half_keep_the_distance():
    # share = 2: agent i's row for j and j's mirrored row for i, both held,
    # keep the next-step distance (both agents move) at least delta_g.
    m = 4000
    p, v, a_i, B_i, delta = _random_pairs(m)
    a_j = RNG.normal(scale=0.3, size=(m, 2))
    B_j = RNG.normal(size=(m, 2, 2)) + np.eye(2)[None]
    u_i, u_j = RNG.normal(size=(m, 2)) * 4.0, RNG.normal(size=(m, 2)) * 4.0
    Gi, bi = barriers.guard_row(p, v, a_i, B_i, delta, 2.0, DT)
    Gj, bj = barriers.guard_row(-p, -v, a_j, B_j, delta, 2.0, DT)
    both = ((np.einsum("qj,qj->q", Gi, u_i) <= bi) & (np.einsum("qj,qj->q", Gj, u_j) <= bj))
    assert both.sum() > 100
    p1 = _next_p(p, v, a_i, B_i, u_i, a_j, B_j, u_j)
    assert np.all(np.linalg.norm(p1[both], axis=1) >= delta[both] - 1e-12)
    # Where one side breaks its row the distance can fall short (the test can fail).
    short = np.linalg.norm(p1, axis=1) < delta
    assert short[~both].any()


def test_broadcasting_matches_per_pair_calls():
    p, v, a, B, delta = _random_pairs(7)
    share = RNG.choice([1.0, 2.0], size=7)
    G, b = barriers.guard_row(p, v, a, B, delta, share, DT)
    for q in range(7):
        Gq, bq = barriers.guard_row(p[q], v[q], a[q], B[q], delta[q], share[q], DT)
        np.testing.assert_allclose(Gq, G[q], rtol=1e-15)
        np.testing.assert_allclose(bq, b[q], rtol=1e-15)


def test_largest_admitted_push_lands_on_the_guard_distance_after_a_mujoco_step():
    # A disc agent approaching a static disc; the largest push the row admits,
    # held for one MuJoCo step (Euler), ends exactly delta_g away (share = 1).
    doc = {"name": "guard", "timestep": DT, "duration": 1.0,
           "agents": [{"position": [0.0, 0.0], "goal": [5.0, 0.0], "radius": 0.5,
                       "velocity": [0.8, 0.1]}],
           "obstacles": [{"position": [1.3, 0.05], "radius": 0.5}]}
    world = World(load_scene(doc))
    dt = world.scene.timestep
    states, _, _ = world.read()
    veh = world.groups[0].vehicle
    p_i, v_i, a, B = (x[0].copy() for x in veh.point_dynamics(states[0]))
    p = np.array(doc["obstacles"][0]["position"]) - p_i
    p_hat = p / np.linalg.norm(p)
    # delta_g chosen so that the boundary push, 0.5 m/s^2 along p_hat, lies
    # inside the input set (the actuators clip at u_max).
    delta = np.linalg.norm(p) - dt * (p_hat @ v_i) - 0.5 * dt * dt
    G, b = barriers.guard_row(p, -v_i, a, B, delta, 1.0, dt)
    u = G * (b / (G @ G))                          # on the row's boundary, along G
    np.testing.assert_allclose(u, 0.5 * p_hat, atol=1e-12)
    world.data.ctrl[:] = u
    mujoco.mj_step(world.model, world.data)
    _, P1, _ = world.read()
    p1 = p_i + p - P1[0]
    assert p_hat @ p1 == pytest.approx(delta, abs=1e-9)
    assert np.linalg.norm(p1) >= delta
    # A slightly larger push breaks the row.
    assert G @ (1.01 * u) > b
