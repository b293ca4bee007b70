"""The barrier a double-integrator disc and a kinematic-bicycle car share
(mjcbf.barriers.mixed, mjcbf.qp.mixed_kernel): the disc's linear row lies
under its bracket on the polygon (and touches it at the vertices), it admits
an input whenever h >= 0, one zero-order-hold step of both vehicles keeps
h(t + dt) >= (1 - gamma) h(t), both sides compute the same h, and the mixed
scene keeps every barrier condition."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import mjcbf
from mjcbf.barriers import bicycle as bb
from mjcbf.barriers import brake_capacity, mixed
from mjcbf.controllers.cbfvo.barrier import barrier_of_groups, shared_pairs, split_by_group
from mjcbf.qp import bicycle_kernel, mixed_kernel
from mjcbf.scenefile import load_scene
from mjcbf.world import World

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
import hard_suite as suite  # noqa: E402

DT, ALPHA = 0.05, 10.0
GAMMA = min(1.0, ALPHA * DT)
U_D = 1.0                                    # disc: 16-gon inscribed in |u| <= 1
_TH = 2.0 * np.pi * np.arange(16) / 16
W = U_D * np.stack([np.cos(_TH), np.sin(_TH)], axis=1)
CAP_D = float(brake_capacity(W))
CAP_C, VMAX_C, KAPPA = 3.0, 10.0, 2.0       # car
DELTA = 1.65
EYE = np.eye(2)[None].copy()


def _row(p, v, speed_c):
    """The kernel's disc row for disc velocity v, car at p (car minus disc)."""
    h, gx, gy, b = mixed_kernel.disc_row(p[0], p[1], v[0], v[1], 0.0, 0.0, EYE, 0, U_D ** 2,
                                         speed_c, DELTA, CAP_D, CAP_C, GAMMA, DT)
    return h, np.array([gx, gy]), b


def _states(rng, n, h_extra=(0.0, 1e-9, 1e-3, 0.1, 1.0)):
    """Disc velocities (n, 2), car speeds (n,) and car positions (n, 2) with
    h = one of ``h_extra``."""
    speed = rng.choice([0.0, 1e-4, 0.01, 0.03, 0.05, 0.3, 1.0, 2.0], n)
    ang = rng.uniform(-np.pi, np.pi, n)
    v = speed[:, None] * np.stack([np.cos(ang), np.sin(ang)], 1)
    sc = rng.choice([0.0, 1e-3, 0.5, 2.0], n)
    d = (DELTA + bb.sigma(sc, CAP_C, DT) + mixed.sigma_disc(speed, CAP_D)
         + rng.choice(h_extra, n))
    ang = rng.uniform(-np.pi, np.pi, n)
    return v, sc, d[:, None] * np.stack([np.cos(ang), np.sin(ang)], 1)


def _in_polygon(rng, m):
    return np.vstack([rng.dirichlet(np.full(len(W), 0.3), size=m) @ W, W])


def test_the_row_lies_under_the_bracket_and_touches_it_at_the_vertices():
    rng = np.random.default_rng(0)
    v, sc, p = _states(rng, 2000)
    for q in range(len(v)):
        h, G, b = _row(p[q], v[q], sc[q])
        U = _in_polygon(rng, 100)
        L = -(U @ G) + b - 0.5 * GAMMA * h
        B = mixed.disc_bracket(p[q], v[q], U, np.zeros(2), np.eye(2), CAP_D, DT)
        assert np.all(L <= B + 1e-14)
        np.testing.assert_allclose(L[-len(W):], B[-len(W):], atol=1e-14)   # (the vertices)


def test_the_row_admits_moving_away_whenever_h_is_nonnegative():
    rng = np.random.default_rng(1)
    v, sc, p = _states(rng, 5000)
    for q in range(len(v)):
        h, G, b = _row(p[q], v[q], sc[q])
        assert h >= -1e-12
        n = -p[q] / np.linalg.norm(p[q])
        assert G @ (CAP_D * n) <= b + 1e-15
        if np.linalg.norm(v[q]) >= CAP_D * DT:
            assert G @ mixed.disc_brake(v[q], CAP_D, DT) <= b + 1e-15


def _arc(x, k, s):
    """Exact pose after an arc of length s with curvature k from x = (px, py, theta)."""
    th = x[2]
    if abs(k * s) < 1e-9:
        return np.array([x[0] + s * np.cos(th), x[1] + s * np.sin(th), th])
    return np.array([x[0] + (np.sin(th + k * s) - np.sin(th)) / k,
                     x[1] + (np.cos(th) - np.cos(th + k * s)) / k, th + k * s])


def test_one_step_of_the_disc_and_the_car_keeps_the_decay_condition():
    rng = np.random.default_rng(2)
    v, sc, p = _states(rng, 1500)
    checked = 0
    for q in range(len(v)):
        th = rng.uniform(-np.pi, np.pi)
        e = np.array([np.cos(th), np.sin(th)])
        h, G, b = _row(p[q], v[q], sc[q])
        a_top = max(min(3.0, (VMAX_C - sc[q]) / DT), float(bb.brake(sc[q], CAP_C, DT)))
        h_c, _, a_hi = bb.bicycle_brake_row(-p[q], th, sc[q], v[q], DELTA, CAP_C, CAP_D, a_top,
                                            KAPPA, ALPHA, DT, True, 0.0)
        assert h_c == pytest.approx(h, abs=1e-12)
        lo, hi = float(bb.brake(sc[q], CAP_C, DT)), min(float(a_hi), a_top)
        U = _in_polygon(rng, 30)
        U = U[U @ G <= b]
        assert len(U) > 0
        for u in U[:10]:
            a = lo + (hi - lo) * rng.random()
            s = sc[q] * DT + 0.5 * a * DT * DT
            car = _arc(np.array([p[q][0], p[q][1], th]), rng.uniform(-KAPPA, KAPPA), s)
            v1 = v[q] + DT * u
            h1 = mixed.shared_h(car[:2] - DT * v1, v1, (sc[q] + a * DT) * e, DELTA, CAP_D,
                                CAP_C, DT)
            assert h1 >= (1.0 - GAMMA) * h - 1e-9
            checked += 1
    assert checked > 10000


def test_both_kernels_compute_the_same_barrier():
    rng = np.random.default_rng(3)
    for _ in range(200):
        P = rng.uniform(-4, 4, (2, 2))           # object 0: the disc, 1: the car
        th = rng.uniform(-np.pi, np.pi)
        sc = rng.uniform(0, 3)
        V = np.stack([rng.uniform(-2, 2, 2), sc * np.array([np.cos(th), np.sin(th)])])
        R = np.array([0.55, 1.1])
        one, zero = np.ones(1), np.zeros(1, dtype=np.int64)
        h_d = mixed_kernel.mixed_rows(zero, zero + 1, zero, P, V, R, np.array([2.0, 0.0]),
                                      np.array([CAP_D, CAP_C]), P[:1].copy(), V[:1].copy(),
                                      np.zeros((1, 2)), EYE, W[None].copy(), True,
                                      np.zeros((1, 2)), ALPHA * one, DT, 1e-6)[-1]
        h_c = bicycle_kernel.bicycle_rows(
            zero, zero.copy(), np.empty(0), zero + 1, P, V, R, np.array([2.0, 2.0]),
            np.array([CAP_D, CAP_C]), np.array([True, True]), np.array([0.0, 0.5]),
            P[1:].copy(), np.array([th]), np.array([sc]), np.zeros((1, 2)), CAP_C * one,
            3.0 * one, 3.0 * one, KAPPA * one, ALPHA * one, DT, 1e-6)[-1]
        np.testing.assert_allclose(h_d, h_c, atol=1e-12)
        np.testing.assert_allclose(h_d, mixed.shared_h(P[1] - P[0], V[0], V[1], 1.65, CAP_D,
                                                       CAP_C, DT), atol=1e-12)


def test_no_disc_row_binds_beyond_the_candidate_radius():
    """MixedRows.radius: a disc and a car (the mixed scene's parameters:
    car u_max 3, alpha_c 10, dt 0.05) farther apart than it, every speed
    below the bound, give a disc row that holds on the whole polygon."""
    from mjcbf.controllers.cbfvo.barrier import MixedRows

    world = World(load_scene(ROOT / "scenes/hard/mixed_cars_discs.toml"))
    modes, cap = barrier_of_groups(world)
    rows = MixedRows(world, modes, shared_pairs(world, modes), cap)
    discs = next(g.index for g, m in zip(world.groups, modes) if m == "sampled")
    assert float(cap[discs[0]]) == pytest.approx(CAP_D) and world.scene.timestep == DT
    rng = np.random.default_rng(4)
    for x in (0.0, 0.5, 2.0, 4.0):
        R = rows.radius(discs, DELTA, x)
        for _ in range(300):
            v = rng.normal(size=2)
            v *= rng.uniform(0, x) / max(np.linalg.norm(v), 1e-12)
            ang = rng.uniform(-np.pi, np.pi)
            p = R * rng.uniform(1.0, 1.2) * np.array([np.cos(ang), np.sin(ang)])
            _, gx, gy, b = mixed_kernel.disc_row(p[0], p[1], v[0], v[1], 0.0, 0.0, EYE, 0,
                                                 U_D ** 2, rng.uniform(0, x), DELTA, CAP_D,
                                                 CAP_C, GAMMA, DT)
            slack = b - (W @ np.array([gx, gy])).max()
            assert slack >= 0.0


@pytest.mark.parametrize("mode", ["shared", "whole"])
def test_who_sees_whom_in_the_mixed_world(mode):
    scene = load_scene(ROOT / "scenes/hard/mixed_cars_discs.toml",
                       overrides=[f'params.mixed_pairs="{mode}"'])
    world = World(scene)
    modes, cap = barrier_of_groups(world)
    shared = shared_pairs(world, modes)
    assert shared.all() == (mode == "shared") and shared.any() == (mode == "shared")
    share = np.where(world.passive, 1.0, 2.0)
    views = split_by_group(world, modes, share, cap, shared)
    for g, m, (s, c) in zip(world.groups, modes, views):
        others = np.setdiff1d(np.arange(world.n), g.index)
        if mode == "whole":
            assert np.all(s[others] == 1.0) and np.all(np.isinf(c[others]))
        elif m == "sampled":   # (discs see the cars with share 0, their u_max)
            assert np.all(s[others] == 0.0) and np.all(c[others] == cap[others])
        else:                  # (cars see the discs as they are: they brake)
            assert np.all(s[others] == 2.0) and np.all(c[others] == cap[others])


def test_a_disc_keeps_only_the_shared_row_against_a_car():
    """Every hard row of a disc against a car is the shared barrier's (share
    2, from the mixed kernel): the pair kernel builds no braking row of its
    own for a share-0 object, of any kind."""
    import mujoco
    from mjcbf.controllers import make_controller

    world = World(load_scene(ROOT / "scenes/hard/mixed_cars_discs.toml"))
    ctrl = make_controller("cbfvo", world)
    cars = {int(i) for g, m in zip(world.groups, ctrl.modes) if m == "bicycle" for i in g.index}
    against_cars = 0
    # (Until 50 such rows were seen: from the shipped start within 300 steps;
    # moved by 1e-12 m the discs meet the cars only after about 300, so a
    # fixed step count would test one machine's rounding, docs/architecture.md.)
    for _ in range(1200):
        ctrl.act(world.data)
        mujoco.mj_step(world.model, world.data)
        disc = next(s for s, m in zip(ctrl.last, ctrl.modes) if m == "sampled")
        mine = np.isin(disc.hard.obj, list(cars))
        assert np.all(disc.hard.w[mine] == 2.0)
        against_cars += int(mine.sum())
        if against_cars > 50:
            break
    assert against_cars > 50


def test_the_mixed_scene_keeps_every_barrier_condition():
    """No contact, no failed QP, no fallback, and ``h >= -1e-9`` m (the
    guarantee of docs/safety.md while every QP is solved, up to the solver's
    tolerance), from any start near the shipped one."""
    m = mjcbf.run(load_scene(ROOT / "scenes/hard/mixed_cars_discs.toml")).metrics
    assert m["collisions"] == 0 and m["qp_failures"] == 0 and m["fallback_relaxed"] == 0
    assert m["min_h_c"] >= -1e-9


@pytest.mark.exact_symmetry
def test_the_mixed_scene_succeeds_from_its_symmetric_start():
    """From the shipped start every agent arrives and ``h`` stays >= 0.
    The start is symmetric: three of the four discs' reference inputs meet a
    row exactly, so the first step keeps them; moved by 1e-12 m, PIQP answers
    all four, the run goes another way and stalls at 15.65 s, with min h_c
    -6.9e-10 m (measured with MJCBF_TEST_SHAKE=1e-12 on an Intel Xeon)."""
    m = mjcbf.run(load_scene(ROOT / "scenes/hard/mixed_cars_discs.toml")).metrics
    assert m["success"] and m["min_h_c"] >= 0.0


def test_a_lone_agents_failure_is_certified_like_a_joint_one():
    """The previous reading (``params.mixed_pairs = "whole"``), the first
    jittered seed of the hard suite's row with failed QPs: a disc's rows
    against cars taken whole admit no input; no disc neighbour joins it, so
    its own rows get the Farkas certificate of a joint QP. (Which seeds fail
    moves with the machine's rounding: seed 3 on one Intel Xeon, 5 and 8 on
    one AMD EPYC; a run takes about 1 s.)"""
    row = {r.name: r for r in suite.rows()}["mixed_cars_discs-whole"]
    for seed in (3, 5, *range(10)):   # (where two machines saw them first)
        out = suite.run_one(row, "cbfvo", seed, None)
        if out["qp_failures"]:
            break
    assert out["qp_failures"] > 0
    assert out["joint_infeasible"] == out["joint_failed"] == out["qp_failures"]
