"""Scale features: exact neighbour culling, the closed-form fast path, the
crossing formation and decimated float32 recording."""

import math

import mujoco
import numpy as np
import pytest

import mjcbf.plugins  # noqa: F401
from mjcbf import barriers
from mjcbf.controllers import cbfvo
from mjcbf.controllers.cbfvo import CbfVoController, brake_radius, default_sensing_radius
from mjcbf.vehicles import polygon_rows
from mjcbf.params import Params
from mjcbf.qp import SolverPool, build_problem
from mjcbf.scene import builtin_scene, load_scene
from mjcbf.sim import run
from mjcbf.world import World

RNG = np.random.default_rng(7)


def _random_scene(n=60, box=30.0, seed=0):
    rng = np.random.default_rng(seed)
    pts = []
    while len(pts) < n:
        p = rng.uniform(-box / 2, box / 2, size=2)
        if all(np.linalg.norm(p - q) > 1.3 for q in pts):
            pts.append(p)
    goals = rng.uniform(-box / 2, box / 2, size=(n, 2))
    return load_scene({"name": "rand", "timestep": 0.05, "duration": 1.0, "agents": [
        {"position": list(map(float, p)), "goal": list(map(float, g)), "radius": 0.5}
        for p, g in zip(pts, goals)]})


def _set_state(world, rng, vmax):
    veh = world.groups[0].vehicle
    data = world.data
    ang = rng.uniform(0, 2 * np.pi, size=world.n)
    speed = rng.uniform(0, vmax, size=world.n)
    data.qvel[veh.dx] = speed * np.cos(ang)
    data.qvel[veh.dy] = speed * np.sin(ang)
    mujoco.mj_forward(world.model, data)


def _violable_pairs(world, ctrl):
    """All (i, j) whose braking row some admissible input violates (full N^2)."""
    states, P, V = world.read()
    veh = world.groups[0].vehicle
    X = states[0]
    p_i, v_i, a, B = veh.point_dynamics(X)
    verts = veh.input_vertices(X)
    p = P[None, :, :] - p_i[:, None, :]
    v = V[None, :, :] - v_i[:, None, :]
    r = ctrl.R[None, :] + ctrl.R[:, None]
    hc, dp, dv, appr = barriers.h_brake(p, v, r, ctrl.u_max[:, None])
    G, b = barriers.cbf_row(hc, dp, dv, v, a[:, None, :], B[:, None], ctrl.alpha_c[:, None])
    support = np.max(np.einsum("kmj,kvj->kmv", G, verts), axis=2)
    mask = appr & (support > b - cbfvo._ROW_TOL)
    np.fill_diagonal(mask, False)
    dist = np.linalg.norm(p, axis=2)
    radius = ctrl._query_radius(np.arange(world.n), v_i, a, B, verts)
    return mask, dist, radius


def test_culling_never_drops_a_braking_row_that_could_be_active(monkeypatch):
    monkeypatch.setattr(cbfvo, "_DENSE_PAIRS", 0)  # force the k-d tree path
    scene = _random_scene()
    w_cull, w_full = World(scene), World(scene)
    c_cull = CbfVoController(w_cull, use_vo=False)
    c_full = CbfVoController(w_full, use_vo=False)
    c_full._query_radius = lambda *args: math.inf  # every pair, dense
    rng = np.random.default_rng(3)
    n_violable = 0
    for trial in range(4):
        state = rng.bit_generator.state
        for w in (w_cull, w_full):
            rng.bit_generator.state = state
            _set_state(w, rng, vmax=2.0)
            w.data.time = 0.05 * (trial + 1)
        U_cull = c_cull.compute(w_cull.data)[0]
        U_full = c_full.compute(w_full.data)[0]
        mask, dist, radius = _violable_pairs(w_cull, c_cull)  # radius of this snapshot
        n_violable += int(mask.sum())
        assert np.all(dist[mask] <= radius)
        np.testing.assert_allclose(U_cull, U_full, atol=1e-12)
    assert n_violable > 20  # the scenario exercises the rows
    assert c_cull.pairs_considered < c_full.pairs_considered / 3


def test_brake_radius_bound_against_sampled_inputs():
    # Pairs just beyond brake_radius: no input on the unit disc violates the row.
    p_ = Params()
    for _ in range(200):
        speed = RNG.uniform(0.0, 4.0)
        d = brake_radius(1.1, speed, p_.u_max, p_.u_max, p_.alpha_c) * (1 + 1e-9)
        ang = RNG.uniform(0, 2 * np.pi)
        pos = d * np.array([np.cos(ang), np.sin(ang)])
        vel = RNG.normal(size=2)
        vel *= speed / max(np.linalg.norm(vel), 1e-12)
        h, dp, dv, _ = barriers.h_brake(pos, vel, 1.1, p_.u_max)
        th = np.linspace(0, 2 * np.pi, 64)
        U = np.stack([np.cos(th), np.sin(th)], axis=1)
        hdot = barriers.h_dot(dp, dv, vel, np.zeros(2), np.eye(2), U)
        assert np.all(hdot + p_.alpha_c * h >= -1e-9)


def test_default_sensing_radius_value():
    assert default_sensing_radius(Params(), 0.05, 0.5, 0.5) == pytest.approx(10.1)


def test_closed_form_fast_path_equals_the_qp():
    # Random states of a dense scene: the fast path (u = u_ref where it satisfies
    # every row) and PIQP for every agent give the same inputs.
    scene = _random_scene(n=40, box=18.0, seed=1)
    w1, w2 = World(scene), World(scene)
    fast, slow = CbfVoController(w1), CbfVoController(w2)
    slow.use_closed_form = False
    rng = np.random.default_rng(5)
    for trial in range(3):
        state = rng.bit_generator.state
        for w in (w1, w2):
            rng.bit_generator.state = state
            _set_state(w, rng, vmax=1.0)
            w.data.time = 0.05 * (trial + 1)
        np.testing.assert_allclose(fast.compute(w1.data)[0], slow.compute(w2.data)[0],
                                   atol=1e-5)
    assert fast.closed_form_solves > 0 and slow.closed_form_solves == 0
    assert fast.stats.qp_solves + fast.closed_form_solves == slow.stats.qp_solves


def test_feasible_reference_problems_solve_to_the_reference():
    pool = SolverPool()
    N, b = polygon_rows(16, 1.0)
    for _ in range(50):
        u_ref = RNG.uniform(-0.6, 0.6, size=2)
        m = RNG.integers(0, 4)
        Gs = RNG.normal(size=(m, 2))
        hs = Gs @ u_ref + RNG.uniform(0.01, 1.0, size=m)   # u_ref satisfies them
        sol = pool.solve(build_problem(u_ref, 1.0, Gs, hs, RNG.uniform(1, 100, m), N, b))
        assert sol.ok
        np.testing.assert_allclose(sol.x[:2], u_ref, atol=1e-6)


def test_crossing_formation_is_deterministic_and_non_overlapping():
    doc = builtin_scene("crossing", 200)
    a, b = load_scene(doc), load_scene(doc)
    P = np.array([s.position for s in a.agents])
    G = np.array([s.goal for s in a.agents])
    assert len(a.agents) == 200
    np.testing.assert_array_equal(P, np.array([s.position for s in b.agents]))
    np.testing.assert_array_equal(G, np.array([s.goal for s in b.agents]))
    for X in (P, G, np.concatenate([P, G])):
        d = np.linalg.norm(X[:, None] - X[None], axis=2)
        np.fill_diagonal(d, np.inf)
        assert d.min() >= 2.0 - 1e-9  # spacing 2.5 - 2 * jitter 0.25
    c = load_scene(doc, seed=1)
    assert not np.array_equal(P, np.array([s.position for s in c.agents]))
    two = load_scene(doc, overrides=["formation.groups=2"])
    assert len(two.agents) == 200
    assert a.duration >= 300 and a.params.sensing_radius == pytest.approx(10.1)


def test_crossing_rejects_bad_groups_and_overlapping_spacing():
    from mjcbf.errors import SceneError

    with pytest.raises(SceneError, match="formation.groups"):
        load_scene(builtin_scene("crossing", 20), overrides=["formation.groups=3"])
    with pytest.raises(SceneError, match="formation.spacing"):
        load_scene(builtin_scene("crossing", 20), overrides=["formation.spacing=1.2"])


def test_record_decimation_and_float32_keep_metrics_exact():
    base = {"name": "rec", "timestep": 0.05, "duration": 3.0, "stop_at_goal": False,
            "formation": {"kind": "circle", "agents": 4, "radius": 2.0}}
    full = run(load_scene(base))
    dec = run(load_scene(dict(base, record={"every": 4, "dtype": "float32",
                                            "clearance_every": 3})))
    steps = full.metrics["steps"]
    assert full.trajectory["pos"].shape == (steps + 1, 4, 2)
    kept = len(range(0, steps + 1, 4)) + (0 if steps % 4 == 0 else 1)  # + the last step
    assert dec.trajectory["pos"].shape == (kept, 4, 2)
    assert dec.trajectory["pos"].dtype == np.float32 and dec.trajectory["qpos"].dtype == np.float32
    np.testing.assert_allclose(dec.trajectory["pos"][1], full.trajectory["pos"][4], atol=1e-5)
    assert dec.metrics["collisions"] == full.metrics["collisions"]
    assert dec.metrics["episode_time"] == full.metrics["episode_time"]
    assert dec.metrics["min_clearance"] >= full.metrics["min_clearance"] - 1e-12
    from mjcbf.errors import SceneError

    with pytest.raises(SceneError, match="record.dtype"):
        load_scene(dict(base, record={"dtype": "float16"}))
    with pytest.raises(SceneError, match="record.every"):
        load_scene(dict(base, record={"every": 0}))


def test_soft_minimiser_equals_the_qp_where_it_is_feasible():
    # Random soft rows; where the slack-eliminated minimiser is consistent and
    # inside the input polygon, PIQP finds the same input.
    pool = SolverPool()
    N, b = polygon_rows(16, 1.0)
    k = 200
    U_ref = RNG.uniform(-0.7, 0.7, size=(k, 2))
    owner = np.sort(RNG.integers(0, k, size=300))
    G = RNG.normal(size=(300, 2))
    h = np.einsum("qj,qj->q", G, U_ref[owner]) + RNG.normal(scale=0.3, size=300)
    w = RNG.uniform(1.0, 200.0, size=300)
    U, ok = cbfvo._soft_minimiser(U_ref, np.ones(k), G, h, w, owner)
    ok &= np.all(U @ N.T <= b, axis=1)
    checked = 0
    for n in np.nonzero(ok)[0]:
        rows = owner == n
        if not rows.any():
            continue
        sol = pool.solve(build_problem(U_ref[n], 1.0, G[rows], h[rows], w[rows], N, b))
        assert sol.ok
        np.testing.assert_allclose(U[n], sol.x[:2], atol=1e-5)
        checked += 1
    assert checked > 30


def test_soft_minimiser_general_path_matches_the_2d_path():
    k = 50
    U_ref = RNG.uniform(-0.7, 0.7, size=(k, 2))
    owner = np.sort(RNG.integers(0, k, size=80))
    G = RNG.normal(size=(80, 2))
    h = np.einsum("qj,qj->q", G, U_ref[owner]) + RNG.normal(scale=0.3, size=80)
    w = RNG.uniform(1.0, 200.0, size=80)
    U2, ok2 = cbfvo._soft_minimiser(U_ref, np.ones(k), G, h, w, owner)
    # The same problems with a third input that no row touches (nu = 3).
    U3, ok3 = cbfvo._soft_minimiser(np.c_[U_ref, np.full(k, 0.25)], np.ones(k),
                                    np.c_[G, np.zeros(80)], h, w, owner)
    np.testing.assert_array_equal(ok2, ok3)
    np.testing.assert_allclose(U3[:, :2], U2, atol=1e-12)
    np.testing.assert_allclose(U3[:, 2], 0.25, atol=1e-12)
