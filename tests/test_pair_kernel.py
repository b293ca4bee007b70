"""The compiled barrier rows of a group (mjcbf.qp.pair_kernel) against the
numpy specification in mjcbf.barriers."""

import numpy as np
import pytest

from mjcbf import barriers
from mjcbf.qp import pair_kernel

RNG = np.random.default_rng(7)
TOL = 1e-6


def _support(G, verts_n):
    return np.max(np.einsum("qj,qvj->qv", G, verts_n), axis=1)


def _random_group(k=9, M=14, nu=2, seed=0, dim=2):
    rng = np.random.default_rng(seed)
    idx = np.sort(rng.choice(M, size=k, replace=False)).astype(np.int64)
    # In space, a denser cloud: predicted collisions are rarer there.
    P = rng.uniform(-6, 6, size=(M, dim)) * (1.0 if dim == 2 else 0.4)
    V = rng.uniform(-2, 2, size=(M, dim))
    V[rng.integers(0, M)] = 0.0              # a resting object: zero relative velocity
    P[idx[1]] = P[idx[0]] + [0.3, 0.0, 0.0][:dim]   # two agents overlapping
    near = np.ones((k, M), dtype=bool)
    near[np.arange(k), idx] = False
    n_, j_ = (np.ascontiguousarray(x) for x in np.nonzero(near))
    a = rng.normal(scale=0.3, size=(k, dim))
    B = rng.normal(size=(k, dim, nu)) + np.eye(dim, nu)[None]
    ang = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    if dim == 2:
        unit = np.stack([np.cos(ang), np.sin(ang), *([np.zeros(12)] * (nu - 2))], axis=1)
    else:  # 12 directions in space (the icosahedron's vertices, up to scale)
        t = (1 + 5 ** 0.5) / 2
        unit = np.array([(s1, s2 * t, 0) for s1 in (-1, 1) for s2 in (-1, 1)]
                        + [(0, s1, s2 * t) for s1 in (-1, 1) for s2 in (-1, 1)]
                        + [(s2 * t, 0, s1) for s1 in (-1, 1) for s2 in (-1, 1)], dtype=float)
        unit = np.concatenate([unit / np.linalg.norm(unit, axis=1)[:, None],
                               np.zeros((12, nu - 3))], axis=1)
    verts = np.repeat(unit[None], k, axis=0) * rng.uniform(0.5, 1.5, size=(k, 1, 1))
    return dict(
        n_=n_, j_=j_, idx=idx, P=P, V=V, p_i=P[idx].copy(), v_i=V[idx].copy(), a=a, B=B,
        U_ref=rng.uniform(-1, 1, size=(k, nu)), R=rng.uniform(0.3, 0.8, size=M),
        R_guard=rng.uniform(0.2, 0.5, size=M), share=rng.choice([1.0, 2.0], size=M),
        use_guard=rng.random(M) < 0.8, u_max=rng.uniform(0.5, 2.0, size=k),
        alpha_c=rng.uniform(1, 10, size=k), alpha_vo=rng.uniform(1, 100, size=k),
        horizon=rng.choice([np.inf, 3.0], size=k), sensing=rng.uniform(5, 15, size=k),
        k_vo=rng.uniform(1, 10, size=k), verts=verts)


def _spec(g, dt, with_dist, kappa=None):
    """The rows as the numpy barriers functions define them; ``kappa`` (Q,):
    curvature term per pair, negative for a disc (``None``: every pair a disc)."""
    n_, j_, idx = g["n_"], g["j_"], g["idx"]
    pos = g["P"][j_] - g["p_i"][n_]
    vel = g["V"][j_] - g["v_i"][n_]
    r = g["R"][j_] + g["R"][idx][n_]
    aa, BB, vq = g["a"][n_], g["B"][n_], g["verts"][n_]
    hc, dp, dv, approaching = barriers.h_brake(pos, vel, r, g["u_max"][n_])
    if kappa is not None:
        _, dp_k, _, _ = barriers.h_brake(pos, vel, r, g["u_max"][n_], np.maximum(kappa, 0.0))
        dp = np.where((kappa >= 0.0)[:, None], dp_k, dp)
    Gc, bc = barriers.cbf_row(hc, dp, dv, vel, aa, BB, g["alpha_c"][n_])
    c_mask = approaching & (_support(Gc, vq) > bc - TOL)
    d = np.linalg.norm(pos, axis=1)
    Gg, bg = barriers.guard_row(pos, vel, aa, BB, g["R_guard"][j_] + g["R_guard"][idx[n_]],
                                g["share"][j_], dt)
    g_mask = g["use_guard"][idx[n_]] & (d > 1e-12)
    point = np.zeros(len(n_), dtype=bool) if kappa is None else kappa >= 0.0
    if point.any():
        # A closest point of a box or capsule: the sampled row with capacity
        # u_max (share 1) guards the step instead (controllers.cbfvo.static).
        _, Gs, bs = barriers.sampled_brake_row(pos, vel, aa, BB, r, g["u_max"][n_],
                                               g["alpha_c"][n_], dt, 1.0)
        Gg, bg = np.where(point[:, None], Gs, Gg), np.where(point, bs, bg)
        g_mask = g["use_guard"][idx[n_]] & (point | (d > 1e-12))
    g_mask &= _support(Gg, vq) > bg - TOL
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
    return dict(hmin=hc[~point].min(), Gc=G_h, bc=b_h, nc=n_h, Gv=Gv[vo_mask], bv=bv[vo_mask],
                nv=n_[vo_mask], wv=g["k_vo"][n_[vo_mask]] / tcol[vo_mask], dist=d)


_ARGS = ("idx", "P", "V", "p_i", "v_i", "a", "B", "U_ref", "R", "R_guard", "share",
         "use_guard", "u_max", "alpha_c", "alpha_vo", "horizon", "sensing", "k_vo")


def _kernel(g, kappa, dist, verts, use_brake=True, with_guard=True, use_vo=True, dt=0.05):
    """The continuous rows: ``(hmin, Gc, bc, nc, Gv, bv, nv, wv, bad, soft_bad)``."""
    out = pair_kernel.group_rows(g["n_"], g["j_"], kappa, *(g[x] for x in _ARGS), dist, verts,
                                 False, use_brake, with_guard, use_vo, dt, TOL, False,
                                 np.full(len(g["P"]), np.inf), False, False,
                                 np.empty(0))
    return out[:4] + out[5:11]


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("with_pin", [False, True])
def test_sampled_rows_match_sampled_brake_row(seed, with_pin):
    g = _random_group(seed=seed)
    dt = 0.05
    M = len(g["P"])
    rng = np.random.default_rng(50 + seed)
    cap = np.where(rng.random(M) < 0.3, np.inf, rng.uniform(0.5, 2.0, size=M))
    cap[g["idx"]] = rng.uniform(0.5, 2.0, size=len(g["idx"]))
    g["share"] = np.where(rng.random(M) < 0.5, 2.0, 1.0)
    pin = rng.uniform(0.0, 0.5, size=M) * (rng.random(M) < 0.7) if with_pin else np.empty(0)
    out = pair_kernel.group_rows(g["n_"], g["j_"], np.empty(0), *(g[x] for x in _ARGS),
                                 np.empty(0), g["verts"], False, True, False, False, dt, TOL,
                                 True, cap, False, False, pin)
    hmin, Gc, bc, nc, sc, Gv, _, _, _, bad, _, hmin_a, _ = out
    n_, j_, idx = g["n_"], g["j_"], g["idx"]
    pos = g["P"][j_] - g["p_i"][n_]
    vel = g["V"][j_] - g["v_i"][n_]
    r = g["R"][j_] + g["R"][idx][n_]
    a_h = np.minimum(cap[idx][n_], cap[j_])
    shift = pin[idx][n_] - pin[j_] if with_pin else 0.0
    h, G, b = barriers.sampled_brake_row(pos, vel, g["a"][n_], g["B"][n_], r, a_h,
                                         g["alpha_c"][n_], dt, g["share"][j_], shift)
    if with_pin:   # the uneven split moved some rows
        _, _, b_even = barriers.sampled_brake_row(pos, vel, g["a"][n_], g["B"][n_], r, a_h,
                                                  g["alpha_c"][n_], dt, g["share"][j_])
        assert np.any(b != b_even)
    keep = _support(G, g["verts"][n_]) > b - TOL
    assert hmin == pytest.approx(h.min(), rel=1e-12)
    for n in range(len(idx)):
        assert hmin_a[n] == pytest.approx(h[n_ == n].min(), rel=1e-12)
    np.testing.assert_array_equal(nc, n_[keep])
    np.testing.assert_allclose(Gc, G[keep], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(bc, b[keep], rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(sc, g["share"][j_][keep])
    assert len(Gv) == 0 and 0 < len(nc) < len(n_)     # some rows culled, some kept
    exp_bad = np.zeros(len(idx), dtype=bool)
    exp_bad[nc[np.einsum("qj,qj->q", Gc, g["U_ref"][nc]) > bc]] = True
    np.testing.assert_array_equal(bad, exp_bad)


def _check_against_spec(g, with_dist, kappa=None):
    dt = 0.05
    ref = _spec(g, dt, with_dist, kappa)
    dist = ref["dist"] if with_dist else np.empty(0)
    hmin, Gc, bc, nc, Gv, bv, nv, wv, bad, soft_bad = _kernel(
        g, np.empty(0) if kappa is None else kappa, dist, g["verts"], dt=dt)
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
    return Gc, bc


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("nu", [2, 3])
@pytest.mark.parametrize("with_dist", [False, True])
def test_group_rows_match_the_barrier_functions(seed, nu, with_dist):
    _check_against_spec(_random_group(nu=nu, seed=seed), with_dist)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("with_dist", [False, True])
def test_group_rows_match_the_barrier_functions_in_3d(seed, with_dist):
    """Objects in space (p, v, a (.., 3), B (k, 3, 3)): the kernel's loop over
    the dimension gives the barrier functions' rows."""
    _check_against_spec(_random_group(nu=3, seed=seed, dim=3), with_dist)


@pytest.mark.parametrize("seed", range(3))
def test_sampled_rows_in_3d_match_sampled_brake_row(seed):
    g = _random_group(nu=3, seed=seed, dim=3)
    dt = 0.05
    cap = np.full(len(g["P"]), 0.9)
    out = pair_kernel.group_rows(g["n_"], g["j_"], np.empty(0), *(g[x] for x in _ARGS),
                                 np.empty(0), g["verts"], False, True, False, False, dt, TOL,
                                 True, cap, False, False, np.empty(0))
    hmin, Gc, bc, nc = out[:4]
    n_, j_, idx = g["n_"], g["j_"], g["idx"]
    pos, vel = g["P"][j_] - g["p_i"][n_], g["V"][j_] - g["v_i"][n_]
    h, G, b = barriers.sampled_brake_row(pos, vel, g["a"][n_], g["B"][n_],
                                         g["R"][j_] + g["R"][idx][n_], 0.9,
                                         g["alpha_c"][n_], dt, g["share"][j_])
    keep = _support(G, g["verts"][n_]) > b - TOL
    assert hmin == pytest.approx(h.min(), rel=1e-12) and 0 < keep.sum()
    np.testing.assert_array_equal(nc, n_[keep])
    np.testing.assert_allclose(Gc, G[keep], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(bc, b[keep], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_curvature_term_per_pair_matches_h_brake_with_kappa(seed):
    # A mix of disc pairs (kappa < 0: 1/|p|), flat faces (kappa = 0) and
    # curved boundaries (kappa > 0), as mjcbf.barriers.h_brake(..., kappa).
    g = _random_group(seed=seed)
    rng = np.random.default_rng(100 + seed)
    Q = len(g["n_"])
    kind = rng.integers(0, 3, size=Q)
    kappa = np.where(kind == 0, -1.0, np.where(kind == 1, 0.0, rng.uniform(0.05, 2.0, size=Q)))
    Gc, bc = _check_against_spec(g, True, kappa)
    # The curvature term changes the braking rows (so the check above has teeth).
    Gd, bd = _kernel(g, np.empty(0), np.empty(0), g["verts"])[1:3]
    assert Gc.shape != Gd.shape or not np.allclose(bc, bd)


def test_all_disc_kappa_equals_no_kappa():
    g = _random_group(seed=2)
    a = _kernel(g, np.empty(0), np.empty(0), g["verts"])
    b = _kernel(g, np.full(len(g["n_"]), -1.0), np.empty(0), g["verts"])
    assert a[0] == b[0]
    for x, y in zip(a[1:], b[1:]):
        np.testing.assert_array_equal(x, y)


def test_group_rows_switches():
    g = _random_group(seed=3)
    k = len(g["idx"])
    e = np.empty(0)
    # No brake, no VO: no rows (h_c is still reported).
    out = _kernel(g, e, e, g["verts"], use_brake=False, with_guard=False, use_vo=False)
    assert np.isfinite(out[0]) and len(out[3]) == 0 and len(out[6]) == 0
    # No input polygon (verts with 0 vertices): no support test, so at least
    # as many rows are kept.
    full = _kernel(g, e, e, g["verts"])
    free = _kernel(g, e, e, np.empty((k, 0, 2)))
    assert len(free[3]) >= len(full[3]) and len(free[6]) >= len(full[6])


def test_zero_relative_velocity_and_overlap_give_no_vo_row():
    # Agent 0 at rest next to a resting object (zero relative velocity) and
    # overlapping agent 1: neither pair is a predicted collision.
    P = np.array([[0.0, 0.0], [0.5, 0.0], [3.0, 0.0]])
    V = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]])
    one = np.ones(1)
    out = pair_kernel.group_rows(
        np.array([0, 0]), np.array([1, 2]), np.empty(0), np.array([0]), P, V, P[:1].copy(),
        V[:1].copy(), np.zeros((1, 2)), np.eye(2)[None].copy(), np.zeros((1, 2)),
        np.full(3, 0.5), np.full(3, 0.45), np.ones(3), np.ones(3, dtype=bool), one, one * 10,
        one * 100, one * np.inf, one * np.inf, one, np.empty(0), np.empty((1, 0, 2)), True,
        True, True, True, 0.05, TOL, False, np.full(3, np.inf), False, False,
        np.empty(0))
    hmin, nv = out[0], out[7]
    assert len(nv) == 0
    assert hmin == pytest.approx(0.5 - 1.0)   # overlapping pair: d - delta


def test_vo_all_pairs_adds_rows_without_predicted_collision():
    """Agent 0 with a neighbour moving away (no predicted collision): no VO
    row by default, one hard-able row with weight 0 under vo_all."""
    P = np.array([[0.0, 0.0], [3.0, 0.0]])
    V = np.array([[0.0, 0.0], [1.0, 0.5]])
    one = np.ones(1)

    def rows(vo_all):
        return pair_kernel.group_rows(
            np.array([0]), np.array([1]), np.empty(0), np.array([0]), P, V, P[:1].copy(),
            V[:1].copy(), np.zeros((1, 2)), np.eye(2)[None].copy(), np.zeros((1, 2)),
            np.full(2, 0.5), np.full(2, 0.45), np.ones(2), np.ones(2, dtype=bool), one,
            one * 10, one * 100, one * np.inf, one * np.inf, one, np.empty(0),
            np.empty((1, 0, 2)), True, True, True, True, 0.05, TOL, False, np.full(2, np.inf),
            vo_all, False, np.empty(0))

    assert len(rows(False)[7]) == 0
    out = rows(True)
    Gv, bv, nv, wv = out[5:9]
    assert len(nv) == 1 and wv[0] == 0.0
    h, dp, dv, valid = barriers.h_vo(P[1] - P[0], V[1] - V[0], 1.0)
    G, b = barriers.cbf_row(h, dp, dv, V[1] - V[0], np.zeros(2), np.eye(2), 100.0)
    np.testing.assert_allclose(Gv[0], G, rtol=1e-12)
    assert bv[0] == pytest.approx(b, rel=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_stopping_rows_match_stopping_row(seed):
    g = _random_group(seed=seed)
    dt = 0.05
    M = len(g["P"])
    rng = np.random.default_rng(70 + seed)
    cap = rng.uniform(0.5, 3.0, size=M)
    g["share"] = np.where(rng.random(M) < 0.5, 2.0, 1.0)
    out = pair_kernel.group_rows(g["n_"], g["j_"], np.empty(0), *(g[x] for x in _ARGS),
                                 np.empty(0), g["verts"], False, True, False, False, dt, TOL,
                                 False, cap, False, True, np.empty(0))
    hmin, Gc, bc, nc, sc = out[:5]
    n_, j_, idx = g["n_"], g["j_"], g["idx"]
    pos = g["P"][j_] - g["p_i"][n_]
    rec = g["share"][j_] == 2.0
    h, G, b = barriers.stopping_row(pos, g["v_i"][n_], g["V"][j_], g["a"][n_], g["B"][n_],
                                    g["R"][j_] + g["R"][idx][n_], cap[idx][n_], cap[j_],
                                    g["alpha_c"][n_], rec)
    keep = _support(G, g["verts"][n_]) > b - TOL
    assert hmin == pytest.approx(h.min(), rel=1e-12)
    np.testing.assert_array_equal(nc, n_[keep])
    np.testing.assert_allclose(Gc, G[keep], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(bc, b[keep], rtol=1e-12, atol=1e-12)
    assert 0 < len(nc) < len(n_)


@pytest.mark.parametrize("dim", [2, 3])
def test_far_pairs_left_out_only_where_the_row_cannot_bind(dim):
    """pair_terms._far leaves a sampled row out without building it; it must
    only do so where the row, built, would fail the support test (random
    states, many of them within a hair of binding: each sampled ``rest`` is
    also tried at the value where the row just binds on the polygon)."""
    from mjcbf.qp import pair_terms

    rng = np.random.default_rng(11 + dim)
    nu = dim
    verts = rng.normal(size=(1, 10, nu))
    verts /= np.linalg.norm(verts, axis=2, keepdims=True) * rng.uniform(0.9, 1.1, (1, 10, 1))
    r_out = pair_terms._vertex_norm(verts, True)[0]
    dt, tol = 0.05, 1e-6
    left_out = kept_far = 0
    for _ in range(4000):
        ph = rng.normal(size=dim)
        ph /= np.linalg.norm(ph)
        proj, um = rng.uniform(-3, 3), rng.uniform(0.2, 3.0)
        g, cc = rng.uniform(0.05, 1.0), rng.choice([1.0, 2.0]) * dt
        a = rng.normal(scale=0.3, size=(1, dim))
        B = (rng.normal(scale=0.2, size=(dim, nu)) + np.eye(dim, nu))[None]
        G = np.zeros((1, nu))
        b = np.zeros(1)
        r = rng.uniform(0.2, 1.5)
        for rest in (rng.exponential(2.0), None):
            if rest is None:    # where the built row's support equals b - tol
                sup = max(cc * (ph @ B[0]) @ v for v in verts[0])
                target = sup + tol - proj + cc * (ph @ a[0])
                if target <= 0:
                    continue
                rest = ((target / um + dt) ** 2 - dt * dt) * um / 2 * (1 + rng.uniform(-1e-8, 1e-8))
            h = rng.uniform(0, 2)
            d = rest + r + (1.0 - g) * h
            far = pair_terms._far(ph, proj, d, r, h, um, g, cc, a, B, 0, nu, dim, dt, tol,
                                  r_out, False)
            pair_terms._sampled_row(G, b, 0, ph, proj, d, r, h, um, g, cc, a, B, 0, nu, dim, dt)
            binds = pair_terms._support(G, 0, verts, 0, nu) > b[0] - tol
            assert not (far and binds), (rest, proj, um)
            left_out += far
            kept_far += not far and not binds
    assert left_out > 1000          # the bound does leave rows out
    assert kept_far > 0             # and is a bound, not the test itself


def test_far_bound_is_tight_where_the_polygon_reaches_it():
    """With the row's normal along an axis and a vertex at ``r_out`` on it,
    the bound of ``_far`` is the support itself: rows left out just past the
    margin, and none left out that binds, across the boundary."""
    from mjcbf.qp import pair_terms

    nu = dim = 2
    verts = np.array([[[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]])
    r_out = pair_terms._vertex_norm(verts, True)[0]
    ph, a, B = np.array([1.0, 0.0]), np.zeros((1, 2)), np.eye(2)[None]
    dt, tol, um, g, cc, proj, r, h = 0.05, 1e-6, 1.0, 0.5, 0.1, -0.4, 0.6, 0.3
    G, b = np.zeros((1, 2)), np.zeros(1)
    rest0 = ((cc + tol - proj + um * dt) ** 2 - dt * dt) / 2   # support = b - tol here
    seen = set()
    for rel in np.concatenate([-np.logspace(-12, -3, 40), np.logspace(-12, -3, 40)]):
        rest = rest0 * (1 + rel)
        d = rest + r + (1.0 - g) * h
        far = pair_terms._far(ph, proj, d, r, h, um, g, cc, a, B, 0, nu, dim, dt, tol, r_out,
                              False)
        pair_terms._sampled_row(G, b, 0, ph, proj, d, r, h, um, g, cc, a, B, 0, nu, dim, dt)
        binds = pair_terms._support(G, 0, verts, 0, nu) > b[0] - tol
        assert not (far and binds), rel
        seen.add((far, binds))
    assert seen == {(False, True), (False, False), (True, False)}
