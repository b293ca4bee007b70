"""The joint QP's exact solver (mjcbf.qp.projection): answers judged by their
KKT residuals, against PIQP on random and recorded joint QPs, hand-offs where
it cannot certify, and its use in exact-solver runs."""

from __future__ import annotations

import numpy as np
import pytest

import mjcbf
from mjcbf import qp
from mjcbf.controllers.cbfvo import joint
from mjcbf.qp.projection import project
from mjcbf.qp.solver import SolverPool


def _kkt_residuals(w, x0, G, h, x, mu):
    """Stationarity, primal violation, dual violation and complementarity of
    ``(x, mu)``, computed here in numpy."""
    stat = np.max(np.abs(2.0 * w * (x - x0) + G.T @ mu))
    slack = G @ x - h
    return stat, max(float(slack.max(initial=0.0)), 0.0), max(-float(mu.min(initial=0.0)), 0.0), \
        float(np.max(np.abs(mu * slack), initial=0.0))


def _piqp(w, x0, G, h):
    n = len(x0)
    sol = SolverPool().solve(qp.Problem(np.diag(2.0 * w), -2.0 * w * x0, np.asfortranarray(G), h,
                                        *qp.variable_bounds(n, 0), n))
    return sol.x[:n] if sol.ok else None


def _random_feasible(rng, n, R):
    G = rng.normal(size=(R, n))
    h = G @ rng.normal(size=n) + np.abs(rng.normal(size=R)) * rng.choice([0.0, 0.01, 1.0])
    return rng.uniform(0.2, 3.0, n), rng.normal(size=n) * 3.0, G, h


@pytest.mark.parametrize("seed", range(4))
def test_random_projections_have_kkt_residuals_at_round_off(seed):
    rng = np.random.default_rng(seed)
    certified = 0
    for t in range(100):
        w, x0, G, h = _random_feasible(rng, int(rng.choice([2, 4, 6, 8])), int(rng.integers(1, 40)))
        if t % 4 == 0:   # (duplicated rows: a degenerate active set)
            G[1:3], h[1:3] = G[0], h[0]
        status, x, mu, kkt = project(w, x0, G, h)
        if status != 0:
            continue
        certified += 1
        scale = 1.0 + np.abs(x0).max() + np.abs(h).max()
        stat, prim, dual, comp = _kkt_residuals(w, x0, G, h, x, mu)
        assert stat <= 1e-8 * scale * (1.0 + np.abs(G).max())
        assert prim <= 1e-9 * scale and dual == 0.0 and comp <= 1e-8 * scale ** 2
        x_p = _piqp(w, x0, G, h)
        assert x_p is not None and np.max(np.abs(x - x_p)) <= 1e-4 * scale
        # (the exact answer is no worse than PIQP's, which meets the rows only to its tolerance)
        f = lambda y: float(np.sum(w * (y - x0) ** 2))
        assert f(x) <= f(x_p) + 1e-7 * scale ** 2 or np.max(G @ x_p - h) > 0.0
    assert certified >= 95


def test_an_empty_polyhedron_is_handed_off():
    G = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]])
    h = np.array([-1.0, -1.0, 5.0])   # x <= -1 and x >= 1
    assert project(np.ones(2), np.zeros(2), G, h)[0] == 2
    assert project(np.ones(2), np.zeros(2), np.zeros((1, 2)), np.array([-1.0]))[0] == 2
    # A zero row that holds is no row at all.
    status, x, _, _ = project(np.ones(2), np.array([1.0, 2.0]), np.zeros((1, 2)), np.ones(1))
    assert status == 0 and np.array_equal(x, [1.0, 2.0])


def test_a_known_projection():
    # Weighted projection of (2, 2) on x + y <= 1 with weights (1, 3):
    # 2 w_i (x_i - 2) + mu = 0 and x + y = 1 give mu = 3 / (1/2 + 1/6) = 4.5.
    w, x0 = np.array([1.0, 3.0]), np.array([2.0, 2.0])
    status, x, mu, _ = project(w, x0, np.array([[1.0, 1.0]]), np.array([1.0]))
    assert status == 0
    assert mu[0] == pytest.approx(4.5, rel=1e-14)
    assert x == pytest.approx([2.0 - 4.5 / 2.0, 2.0 - 4.5 / 6.0], rel=1e-14)


@pytest.fixture(scope="module")
def joint_qps():
    """The joint QPs of doorway_narrow with the exact solver: ``(w, u0, G, h)``."""
    seen = []
    real = joint._solve_joint

    def spy(ctrl, w, u0, G, h):
        seen.append((w.copy(), u0.copy(), G.copy(), h.copy()))
        return real(ctrl, w, u0, G, h)

    joint._solve_joint = spy
    try:
        scene = mjcbf.load_scene("scenes/doorway_narrow.toml",
                                 overrides=['params.qp_solver="exact"', "duration=30.0"])
        mjcbf.run(scene)
    finally:
        joint._solve_joint = real
    assert len(seen) >= 10
    return seen


def test_recorded_joint_qps_match_piqp(joint_qps):
    # PIQP's interior-point answers stay inside the rows and off the optimum
    # by up to ~6e-5 here; the exact answers are lower in the objective, meet
    # every row and have KKT residuals at round-off.
    checked = handed = 0
    for w, u0, G, h in joint_qps:
        status, x, mu, kkt = project(w, u0, G, h)
        x_p = _piqp(w, u0, G, h)
        if status != 0:
            handed += 1
            assert x_p is None   # (the same verdict: neither has an answer)
            continue
        assert x_p is not None
        u_max = 1.0 + np.abs(u0).max()
        assert np.max(np.abs(x - x_p)) <= 1e-4 * u_max
        f = lambda y: float(np.sum(w * (y - u0) ** 2))
        assert f(x) <= f(x_p) + 1e-15
        stat, prim, dual, comp = _kkt_residuals(w, u0, G, h, x, mu)
        assert max(stat, prim, comp) <= 1e-12 * u_max and dual == 0.0
        checked += 1
    # (Most are certified: on an Intel Xeon 28 of 33 from the shipped start,
    # 16 of 24 with the starts moved by 1e-12 m, MJCBF_TEST_SHAKE=1e-12.)
    assert checked >= 0.5 * len(joint_qps) and handed + checked == len(joint_qps)


def test_runs_hand_uncertain_joint_qps_to_piqp(monkeypatch):
    # With every projection uncertain, the joint QPs go to PIQP: the run is
    # that of PIQP answering them (the scratch hash of the same run with the
    # exact joint QP differs only at the solvers' tolerance, not checked here).
    solves = []
    real_solve = SolverPool.solve

    def counting(self, prob):
        solves.append(prob.P.shape[0])
        return real_solve(self, prob)

    monkeypatch.setattr(SolverPool, "solve", counting)
    scene = mjcbf.load_scene("scenes/doorway.toml", overrides=['params.qp_solver="exact"'])
    r = mjcbf.run(scene)
    assert r.metrics["joint_resolved"] > 0 and solves == []   # (all certified: no PIQP)
    monkeypatch.setattr(joint, "project", lambda w, x0, G, h: (2, x0, np.zeros(len(h)), np.inf))
    r2 = mjcbf.run(scene)
    assert r2.metrics["joint_resolved"] > 0 and len(solves) >= r2.metrics["joint_resolved"] // 2
    assert r2.metrics["collisions"] == r.metrics["collisions"] == 0
