"""The slack-eliminated minimiser (mjcbf.qp.shortcuts): stationarity of its
answer, its convergence flag, and agreement with PIQP on the full QP."""

import numpy as np

from mjcbf.qp import SolverPool, build_problem
from mjcbf.qp.shortcuts import soft_minimiser_2d
from mjcbf.vehicles import polygon_rows

RNG = np.random.default_rng(7)


def _objective(u, u_ref, k_u, G, h, w):
    """``k_u |u - u_ref|^2 + sum w max(0, G u - h)^2`` for u (..., 2)."""
    res = np.maximum(u @ G.T - h, 0.0)
    return k_u * np.sum((u - u_ref) ** 2, axis=-1) + np.sum(w * res * res, axis=-1)


def _gradient(u, u_ref, k_u, G, h, w):
    res = np.maximum(G @ u - h, 0.0)
    return 2 * k_u * (u - u_ref) + 2 * (w * res) @ G


def _random_rows(k, Q, U_ref, scale=0.3):
    owner = np.sort(RNG.integers(0, k, size=Q)).astype(np.int64)
    G = RNG.normal(size=(Q, 2))
    h = np.einsum("qj,qj->q", G, U_ref[owner]) + RNG.normal(scale=scale, size=Q)
    w = RNG.uniform(1.0, 200.0, size=Q)
    return owner, G, h, w


def test_soft_minimiser_reports_an_unconverged_active_set():
    # u_ref = 0 violates row A (u1 <= -1) only; the minimiser with A active,
    # u = (0, -0.5) for w = k_u = 1, violates row B (u0 - u1 <= 0.2), so one
    # active-set update is not enough, and the kernel must say so.
    U_ref = np.zeros((1, 2))
    G = np.array([[0.0, 1.0], [1.0, -1.0]])
    h = np.array([-1.0, 0.2])
    w = np.array([1.0, 1.0])
    owner = np.zeros(2, dtype=np.int64)
    _, ok1 = soft_minimiser_2d(U_ref, np.ones(1), G, h, w, owner, 1)
    assert not ok1[0]
    U4, ok4 = soft_minimiser_2d(U_ref, np.ones(1), G, h, w, owner, 4)
    assert ok4[0]
    # Stationary: grad of |u - u_ref|^2 + sum w max(0, G u - h)^2 vanishes.
    np.testing.assert_allclose(_gradient(U4[0], U_ref[0], 1.0, G, h, w), 0.0, atol=1e-12)


def test_converged_answers_are_stationary_and_global_minimisers():
    # The objective is convex and C1: a zero gradient is the global minimum.
    # Checked by the gradient (KKT) and by brute force around the answer.
    k = 150
    U_ref = RNG.uniform(-0.7, 0.7, size=(k, 2))
    k_u = RNG.uniform(0.5, 3.0, size=k)
    owner, G, h, w = _random_rows(k, 260, U_ref)
    U, ok = soft_minimiser_2d(U_ref, k_u, G, h, w, owner, 4)
    assert ok.mean() > 0.9
    checked = 0
    for n in np.nonzero(ok)[0]:
        rows = owner == n
        Gn, hn, wn = G[rows], h[rows], w[rows]
        g = _gradient(U[n], U_ref[n], k_u[n], Gn, hn, wn)
        scale = 1.0 + 2 * k_u[n] * np.abs(U_ref[n]).max() + np.sum(wn * np.abs(hn))
        assert np.max(np.abs(g)) <= 1e-10 * scale
        f0 = _objective(U[n], U_ref[n], k_u[n], Gn, hn, wn)
        trial = U[n] + RNG.normal(size=(64, 1)) * RNG.normal(size=(64, 2)) * 0.1
        assert np.all(_objective(trial, U_ref[n], k_u[n], Gn, hn, wn) >= f0 - 1e-12)
        checked += int(rows.any())
    assert checked > 60
    # Agents without rows keep their reference input (up to round-off of the
    # 2x2 solve).
    lone = np.setdiff1d(np.arange(k), owner)
    assert len(lone) > 0
    np.testing.assert_allclose(U[lone], U_ref[lone], rtol=1e-15, atol=1e-15)
    assert ok[lone].all()


def test_soft_minimiser_equals_the_qp_where_it_is_feasible():
    # Random soft rows; where the slack-eliminated minimiser is consistent and
    # inside the input polygon, PIQP finds the same input.
    pool = SolverPool()
    N, b = polygon_rows(16, 1.0)
    k = 200
    U_ref = RNG.uniform(-0.7, 0.7, size=(k, 2))
    owner, G, h, w = _random_rows(k, 300, U_ref)
    U, ok = soft_minimiser_2d(U_ref, np.ones(k), G, h, w, owner, 4)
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
