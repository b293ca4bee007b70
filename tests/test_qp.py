"""The QP: assembly as data, solutions against their constraints, failure reporting."""

import numpy as np
import pytest

from mjcbf.vehicles import polygon_rows
from mjcbf.qp import Rows, SolverPool, assemble

RNG = np.random.default_rng(1)


def random_problem(n_soft, n_hard):
    u_ref = RNG.normal(size=2) * 2
    soft = Rows(RNG.normal(size=(n_soft, 2)), RNG.normal(size=n_soft))
    w = RNG.uniform(0.1, 100.0, size=n_soft)
    N, b = polygon_rows(16, 1.0)
    # Hard rows that u = 0 satisfies (b > 0) so the problem is feasible.
    hard = Rows.stack(Rows(RNG.normal(size=(n_hard, 2)), RNG.uniform(0.05, 1.0, size=n_hard)),
                      Rows(N, b))
    return u_ref, soft, w, hard


@pytest.mark.parametrize("n_soft,n_hard", [(0, 0), (1, 0), (3, 2), (11, 11), (0, 5)])
def test_solutions_satisfy_hard_rows_bounds_and_optimality(n_soft, n_hard):
    pool = SolverPool()
    for _ in range(30):
        u_ref, soft, w, hard = random_problem(n_soft, n_hard)
        prob = assemble(u_ref, 1.0, soft, w, hard)
        sol = pool.solve(prob)
        assert sol.ok, sol.status
        x = sol.x
        u, lam = x[:2], x[2:]
        assert hard.violation(u) <= 1e-6
        assert np.all(lam >= -1e-9)
        # Soft rows hold with their slacks.
        if n_soft:
            assert np.all(soft.G @ u - lam <= soft.h + 1e-6)
        # No random feasible point has a lower objective.
        def obj(uu, ll):
            return np.sum((uu - u_ref) ** 2) + np.sum(w * ll ** 2)
        best = obj(u, lam)
        for _ in range(200):
            uu = RNG.normal(size=2)
            if hard.violation(uu) > 0:
                continue
            ll = np.maximum(0.0, soft.G @ uu - soft.h) if n_soft else np.zeros(0)
            assert obj(uu, ll) >= best - 1e-6


def test_feasible_reference_is_returned_exactly():
    pool = SolverPool()
    N, b = polygon_rows(16, 1.0)
    sol = pool.solve(assemble(np.array([0.2, -0.1]), 1.0, Rows.empty(2), np.zeros(0),
                              Rows(N, b)))
    np.testing.assert_allclose(sol.x[:2], [0.2, -0.1], atol=1e-7)


def test_infeasible_problem_is_reported_not_raised():
    pool = SolverPool()
    hard = Rows(np.array([[1.0, 0.0], [-1.0, 0.0]]), np.array([-1.0, -1.0]))  # u1<=-1, u1>=1
    sol = pool.solve(assemble(np.zeros(2), 1.0, Rows.empty(2), np.zeros(0), hard))
    assert not sol.ok
    assert "INFEASIBLE" in sol.status or "MAX_ITER" in sol.status or "NUMERICS" in sol.status


def test_solver_objects_are_reused_per_size():
    pool = SolverPool()
    for _ in range(5):
        u_ref, soft, w, hard = random_problem(2, 3)
        pool.solve(assemble(u_ref, 1.0, soft, w, hard))
    assert len(pool._solvers) == 1


def test_assemble_shapes_and_slack_structure():
    u_ref, soft, w, hard = random_problem(3, 2)
    prob = assemble(u_ref, 2.0, soft, w, hard)
    assert prob.P.shape == (5, 5) and prob.G.shape == (3 + len(hard), 5)
    np.testing.assert_allclose(prob.G[:3, 2:], -np.eye(3))
    np.testing.assert_allclose(prob.G[3:, 2:], 0.0)
    np.testing.assert_allclose(np.diag(prob.P)[2:], 2 * w)
    assert np.all(prob.lb[2:] == 0) and np.all(np.isinf(prob.lb[:2]))
