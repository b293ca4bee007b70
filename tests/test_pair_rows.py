"""The compiled row kernels against the numpy specification in mjcbf.barriers,
and the warm-up that keeps compilation out of the control steps."""

import dataclasses

import numpy as np
import pytest

from mjcbf import barriers
from mjcbf.controllers import pair_rows
from mjcbf.qp import Problem, _problem_arrays, build_problem, variable_bounds

RNG = np.random.default_rng(7)
TOL = 1e-6


def _support(G, verts_n):
    return np.max(np.einsum("qj,qvj->qv", G, verts_n), axis=1)


def _random_group(k=9, M=14, nu=2, seed=0):
    rng = np.random.default_rng(seed)
    idx = np.sort(rng.choice(M, size=k, replace=False)).astype(np.int64)
    P = rng.uniform(-6, 6, size=(M, 2))
    V = rng.uniform(-2, 2, size=(M, 2))
    V[rng.integers(0, M)] = 0.0              # a resting object: zero relative velocity
    P[idx[1]] = P[idx[0]] + [0.3, 0.0]       # two agents overlapping
    near = np.ones((k, M), dtype=bool)
    near[np.arange(k), idx] = False
    n_, j_ = (np.ascontiguousarray(x) for x in np.nonzero(near))
    a = rng.normal(scale=0.3, size=(k, 2))
    B = rng.normal(size=(k, 2, nu)) + np.eye(2, nu)[None]
    ang = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    verts = np.repeat(np.stack([np.cos(ang), np.sin(ang), *([np.zeros(12)] * (nu - 2))],
                               axis=1)[None], k, axis=0) * rng.uniform(0.5, 1.5, size=(k, 1, 1))
    return dict(
        n_=n_, j_=j_, idx=idx, P=P, V=V, p_i=P[idx].copy(), v_i=V[idx].copy(), a=a, B=B,
        U_ref=rng.uniform(-1, 1, size=(k, nu)), R=rng.uniform(0.3, 0.8, size=M),
        R_guard=rng.uniform(0.2, 0.5, size=M), share=rng.choice([1.0, 2.0], size=M),
        use_guard=rng.random(M) < 0.8, u_max=rng.uniform(0.5, 2.0, size=k),
        alpha_c=rng.uniform(1, 10, size=k), alpha_vo=rng.uniform(1, 100, size=k),
        horizon=rng.choice([np.inf, 3.0], size=k), sensing=rng.uniform(5, 15, size=k),
        k_vo=rng.uniform(1, 10, size=k), verts=verts)


def _spec(g, dt, with_dist):
    """The rows as the numpy barriers functions define them."""
    n_, j_, idx = g["n_"], g["j_"], g["idx"]
    pos = g["P"][j_] - g["p_i"][n_]
    vel = g["V"][j_] - g["v_i"][n_]
    r = g["R"][j_] + g["R"][idx][n_]
    aa, BB, vq = g["a"][n_], g["B"][n_], g["verts"][n_]
    hc, dp, dv, approaching = barriers.h_brake(pos, vel, r, g["u_max"][n_])
    Gc, bc = barriers.cbf_row(hc, dp, dv, vel, aa, BB, g["alpha_c"][n_])
    c_mask = approaching & (_support(Gc, vq) > bc - TOL)
    d = np.linalg.norm(pos, axis=1)
    p_hat = pos / np.maximum(d, 1e-12)[:, None]
    c = g["share"][j_] * dt * dt
    Gg = c[:, None] * np.einsum("qi,qij->qj", p_hat, BB)
    bg = (d + dt * np.einsum("qi,qi->q", p_hat, vel) - (g["R_guard"][j_] + g["R_guard"][idx[n_]])
          - c * np.einsum("qi,qi->q", p_hat, aa))
    g_mask = g["use_guard"][idx[n_]] & (d > 1e-12) & (_support(Gg, vq) > bg - TOL)
    tcol = barriers.time_to_collision(pos, vel, r, 0.0)
    hv, dp, dv, valid = barriers.h_vo(pos, vel, r)
    Gv, bv = barriers.cbf_row(hv, dp, dv, vel, aa, BB, g["alpha_vo"][n_])
    vo_mask = (valid & np.isfinite(tcol) & (tcol > 0) & (tcol <= g["horizon"][n_])
               & (_support(Gv, vq) > bv - TOL))
    if with_dist:
        vo_mask &= d <= g["sensing"][n_]
    # Hard rows per agent: braking rows, then guard rows.
    order = np.argsort(np.concatenate([n_[c_mask], n_[g_mask]]), kind="stable")
    G_h = np.concatenate([Gc[c_mask], Gg[g_mask]])[order]
    b_h = np.concatenate([bc[c_mask], bg[g_mask]])[order]
    n_h = np.concatenate([n_[c_mask], n_[g_mask]])[order]
    return dict(hmin=hc.min(), Gc=G_h, bc=b_h, nc=n_h, Gv=Gv[vo_mask], bv=bv[vo_mask],
                nv=n_[vo_mask], wv=g["k_vo"][n_[vo_mask]] / tcol[vo_mask], dist=d)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("nu", [2, 3])
@pytest.mark.parametrize("with_dist", [False, True])
def test_group_rows_match_the_barrier_functions(seed, nu, with_dist):
    g = _random_group(nu=nu, seed=seed)
    dt = 0.05
    ref = _spec(g, dt, with_dist)
    dist = ref["dist"] if with_dist else np.empty(0)
    hmin, Gc, bc, nc, Gv, bv, nv, wv, bad, soft_bad = pair_rows.group_rows(
        g["n_"], g["j_"], g["idx"], g["P"], g["V"], g["p_i"], g["v_i"], g["a"], g["B"],
        g["U_ref"], g["R"], g["R_guard"], g["share"], g["use_guard"], g["u_max"], g["alpha_c"],
        g["alpha_vo"], g["horizon"], g["sensing"], g["k_vo"], dist, g["verts"], False,
        True, True, True, dt, TOL)
    assert hmin == pytest.approx(ref["hmin"], rel=1e-13)
    np.testing.assert_array_equal(nc, ref["nc"])
    np.testing.assert_allclose(Gc, ref["Gc"], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(bc, ref["bc"], rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(nv, ref["nv"])
    np.testing.assert_allclose(Gv, ref["Gv"], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(bv, ref["bv"], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(wv, ref["wv"], rtol=1e-12)
    U = g["U_ref"]
    k = len(g["idx"])
    exp_bad = np.zeros(k, dtype=bool)
    exp_bad[ref["nc"][np.einsum("qj,qj->q", ref["Gc"], U[ref["nc"]]) > ref["bc"]]] = True
    exp_soft = np.zeros(k, dtype=bool)
    exp_soft[ref["nv"][np.einsum("qj,qj->q", ref["Gv"], U[ref["nv"]]) > ref["bv"]]] = True
    np.testing.assert_array_equal(bad, exp_bad)
    np.testing.assert_array_equal(soft_bad, exp_soft)
    assert len(nc) > 0 and len(nv) > 0       # the random scenes exercise both kinds


def test_group_rows_switches():
    g = _random_group(seed=3)
    args = [g[x] for x in ("n_", "j_", "idx", "P", "V", "p_i", "v_i", "a", "B", "U_ref", "R",
                           "R_guard", "share", "use_guard", "u_max", "alpha_c", "alpha_vo",
                           "horizon", "sensing", "k_vo")]
    k = len(g["idx"])
    # No brake, no VO: no rows (h_c is still reported).
    out = pair_rows.group_rows(*args, np.empty(0), g["verts"], False, False, False, False,
                               0.05, TOL)
    assert np.isfinite(out[0]) and len(out[3]) == 0 and len(out[6]) == 0
    # No input polygon (verts with 0 vertices): no support test, so at least
    # as many rows are kept.
    full = pair_rows.group_rows(*args, np.empty(0), g["verts"], False, True, True, True,
                                0.05, TOL)
    free = pair_rows.group_rows(*args, np.empty(0), np.empty((k, 0, 2)), False, True, True,
                                True, 0.05, TOL)
    assert len(free[3]) >= len(full[3]) and len(free[6]) >= len(full[6])


def test_zero_relative_velocity_and_overlap_give_no_vo_row():
    # Agent 0 at rest next to a resting object (zero relative velocity) and
    # overlapping agent 1: neither pair is a predicted collision.
    P = np.array([[0.0, 0.0], [0.5, 0.0], [3.0, 0.0]])
    V = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]])
    one = np.ones(1)
    out = pair_rows.group_rows(
        np.array([0, 0]), np.array([1, 2]), np.array([0]), P, V, P[:1].copy(), V[:1].copy(),
        np.zeros((1, 2)), np.eye(2)[None].copy(), np.zeros((1, 2)), np.full(3, 0.5),
        np.full(3, 0.45), np.ones(3), np.ones(3, dtype=bool), one, one * 10, one * 100,
        one * np.inf, one * np.inf, one, np.empty(0), np.empty((1, 0, 2)), True, True, True,
        True, 0.05, TOL)
    hmin, nv = out[0], out[6]
    assert len(nv) == 0
    assert hmin == pytest.approx(0.5 - 1.0)   # overlapping pair: d - delta


def test_soft_minimiser_reports_an_unconverged_active_set():
    # u_ref = 0 violates row A (u1 <= -1) only; the minimiser with A active,
    # u = (0, -0.5) for w = k_u = 1, violates row B (u0 - u1 <= 0.2), so one
    # active-set update is not enough, and the kernel must say so.
    U_ref = np.zeros((1, 2))
    G = np.array([[0.0, 1.0], [1.0, -1.0]])
    h = np.array([-1.0, 0.2])
    w = np.array([1.0, 1.0])
    owner = np.zeros(2, dtype=np.int64)
    U1, ok1 = pair_rows.soft_minimiser_2d(U_ref, np.ones(1), G, h, w, owner, 1)
    assert not ok1[0]
    U4, ok4 = pair_rows.soft_minimiser_2d(U_ref, np.ones(1), G, h, w, owner, 4)
    assert ok4[0]
    # Stationary: grad of |u - u_ref|^2 + sum w max(0, G u - h)^2 vanishes.
    res = np.maximum(G @ U4[0] - h, 0.0)
    grad = 2 * (U4[0] - U_ref[0]) + 2 * (w * res) @ G
    np.testing.assert_allclose(grad, 0.0, atol=1e-12)


def test_input_row_kernels_match_numpy():
    k, r = 7, 16
    G = RNG.normal(size=(k, r, 2))
    h = RNG.uniform(-0.5, 1.0, size=(k, r))
    verts = RNG.normal(size=(k, 10, 2))
    U = RNG.normal(size=(k, 2))
    keep = pair_rows.polygon_keep(G, h, verts, TOL)
    np.testing.assert_array_equal(
        keep, np.max(np.matmul(G, np.swapaxes(verts, 1, 2)), axis=2) > h - TOL)
    np.testing.assert_array_equal(
        pair_rows.violates(G, h, keep, U),
        np.any((np.matmul(G, U[:, :, None])[:, :, 0] > h) & keep, axis=1))
    owner = np.sort(RNG.integers(0, k, size=20))
    Gq, bq = RNG.normal(size=(20, 2)), RNG.normal(size=20)
    exp = np.zeros(k, dtype=bool)
    exp[owner[np.einsum("qj,qj->q", Gq, U[owner]) > bq]] = True
    np.testing.assert_array_equal(pair_rows.rows_violated(owner, Gq, bq, U, k), exp)
    viol, hmax = pair_rows.hard_violation(owner, Gq, bq, U, k)
    ev, eh = np.zeros(k), np.zeros(k)
    np.maximum.at(ev, owner, np.einsum("qj,qj->q", Gq, U[owner]) - bq)
    np.maximum.at(eh, owner, np.abs(bq))
    np.testing.assert_array_equal(viol, ev)
    np.testing.assert_array_equal(hmax, eh)


def test_problem_blocks_equal_the_stacked_problem():
    u = RNG.normal(size=2)
    S = [RNG.normal(size=(m, 2)) for m in (3, 0)]
    hs = [RNG.normal(size=m) for m in (3, 0)]
    ws = [RNG.uniform(1, 9, size=m) for m in (3, 0)]
    H = [RNG.normal(size=(m, 2)) for m in (2, 0, 1, 0, 4, 16)]
    hh = [RNG.normal(size=m) for m in (2, 0, 1, 0, 4, 16)]
    a = Problem(*_problem_arrays(u, 1.5, tuple(S), tuple(hs), tuple(ws), tuple(H), tuple(hh)),
                *variable_bounds(2, 3), 2)
    b = build_problem(u, 1.5, np.concatenate(S), np.concatenate(hs), np.concatenate(ws),
                      np.concatenate(H), np.concatenate(hh))
    for x, y in zip((a.P, a.c, a.G, a.h, a.lb, a.ub), (b.P, b.c, b.G, b.h, b.lb, b.ub)):
        np.testing.assert_array_equal(x, y)
    assert a.G.flags.f_contiguous and a.P.flags.f_contiguous
    n = 2 + 3
    assert a.G.shape == (3 + 23, n)
    np.testing.assert_array_equal(a.G[:3, 2:], -np.eye(3))     # one slack per soft row
    np.testing.assert_array_equal(np.diag(a.P), np.r_[3.0, 3.0, 2 * ws[0]])


def test_controller_steps_compile_nothing():
    """The warm-up at construction covers every argument type a run uses, so
    no control step (timed) pays for compilation."""
    from mjcbf import qp, sim
    from mjcbf.vehicles import double_integrator
    from mjcbf.scene import load_scene, read_document
    from mjcbf.world import World

    kernels = [getattr(pair_rows, n) for n in ("group_rows", "hard_violation",
                                               "soft_minimiser_2d", "polygon_keep",
                                               "violates", "rows_violated")]
    kernels.append(qp._problem_arrays)
    kernels.append(double_integrator._pd_law)
    pair_rows.warm_up()
    qp.warm_up()
    World(load_scene("scenes/circle2.toml"))   # a disc vehicle warms its PD kernel
    before = [len(kf.signatures) for kf in kernels]
    for name in ("circle4", "doorway", "cars2", "pillars"):
        sim.run(dataclasses.replace(load_scene(f"scenes/{name}.toml"), duration=3.0))
    # Integers where floats are meant (as a sweep's --set params.alpha_vo=100
    # gives) are stored as floats, so they add no signature either.
    doc = read_document("scenes/circle2.toml")
    doc["duration"] = 3
    doc["params"] = {"alpha_vo": 100, "u_max": 1, "alpha_c": 10, "k_vo": 1}
    scene = load_scene(doc)
    assert isinstance(scene.params.alpha_vo, float)
    sim.run(scene)
    assert [len(kf.signatures) for kf in kernels] == before
