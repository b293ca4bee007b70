"""The QP solver pool (mjcbf.qp.solver): solutions against their constraints,
failure reporting, solver reuse; and the warm-up that keeps compilation out
of the control steps."""

import dataclasses
import os
import subprocess
import sys

import numpy as np
import pytest

from mjcbf.qp import SolverPool, build, build_problem
from mjcbf.vehicles import polygon_rows

RNG = np.random.default_rng(1)


def _violation(G, h, u):
    """Largest amount by which u violates ``G u <= h`` (0 if none)."""
    return float(max(0.0, np.max(G @ u - h, initial=0.0)))


def random_problem(n_soft, n_hard):
    u_ref = RNG.normal(size=2) * 2
    G_soft, h_soft = RNG.normal(size=(n_soft, 2)), RNG.normal(size=n_soft)
    w = RNG.uniform(0.1, 100.0, size=n_soft)
    N, b = polygon_rows(16, 1.0)
    # Hard rows that u = 0 satisfies (b > 0) so the problem is feasible.
    G_hard = np.concatenate([RNG.normal(size=(n_hard, 2)), N])
    h_hard = np.concatenate([RNG.uniform(0.05, 1.0, size=n_hard), b])
    return u_ref, (G_soft, h_soft, w), (G_hard, h_hard)


@pytest.mark.parametrize("n_soft,n_hard", [(0, 0), (1, 0), (3, 2), (11, 11), (0, 5)])
def test_solutions_satisfy_hard_rows_bounds_and_optimality(n_soft, n_hard):
    pool = SolverPool()
    for _ in range(30):
        u_ref, soft, hard = random_problem(n_soft, n_hard)
        (Gs, hs, w), (Gh, hh) = soft, hard
        prob = build(u_ref, 1.0, [soft], [hard])
        sol = pool.solve(prob)
        assert sol.ok, sol.status
        x = sol.x
        u, lam = x[:2], x[2:]
        assert _violation(Gh, hh, u) <= 1e-6
        assert np.all(lam >= -1e-9)
        # Soft rows hold with their slacks.
        if n_soft:
            assert np.all(Gs @ u - lam <= hs + 1e-6)
        # No random feasible point has a lower objective.
        def obj(uu, ll):
            return np.sum((uu - u_ref) ** 2) + np.sum(w * ll ** 2)
        best = obj(u, lam)
        for _ in range(200):
            uu = RNG.normal(size=2)
            if _violation(Gh, hh, uu) > 0:
                continue
            ll = np.maximum(0.0, Gs @ uu - hs) if n_soft else np.zeros(0)
            assert obj(uu, ll) >= best - 1e-6


def test_feasible_reference_is_returned_exactly():
    pool = SolverPool()
    N, b = polygon_rows(16, 1.0)
    sol = pool.solve(build(np.array([0.2, -0.1]), 1.0, [], [(N, b)]))
    assert sol.ok and sol.status == "PIQP_SOLVED" and sol.seconds >= 0.0
    np.testing.assert_allclose(sol.x[:2], [0.2, -0.1], atol=1e-7)


def test_the_pool_counts_the_time_inside_piqp_within_each_solves_seconds():
    pool = SolverPool()
    assert pool.piqp_seconds == 0.0
    total = 0.0
    for _ in range(5):
        u_ref, soft, hard = random_problem(3, 2)
        sol = pool.solve(build(u_ref, 1.0, [soft], [hard]))
        total += sol.seconds
    assert 0.0 < pool.piqp_seconds <= total


def test_infeasible_problem_is_reported_not_raised():
    pool = SolverPool()
    hard = (np.array([[1.0, 0.0], [-1.0, 0.0]]), np.array([-1.0, -1.0]))  # u1<=-1, u1>=1
    sol = pool.solve(build(np.zeros(2), 1.0, [], [hard]))
    assert not sol.ok
    assert "INFEASIBLE" in sol.status or "MAX_ITER" in sol.status or "NUMERICS" in sol.status


def test_problem_without_rows_is_solved():
    sol = SolverPool().solve(build(np.array([0.3, -2.0]), 1.0, [], []))
    assert sol.ok
    np.testing.assert_allclose(sol.x, [0.3, -2.0], atol=1e-7)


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


def test_solver_objects_are_reused_per_size():
    pool = SolverPool()
    for _ in range(5):
        u_ref, soft, hard = random_problem(2, 3)
        pool.solve(build(u_ref, 1.0, [soft], [hard]))
    assert len(pool._solvers) == 1
    u_ref, soft, hard = random_problem(3, 3)
    pool.solve(build(u_ref, 1.0, [soft], [hard]))
    assert len(pool._solvers) == 2


def test_a_reused_solver_skips_only_the_bounds_it_holds():
    """Problems of one size (n, r) with other variable bounds share a solver:
    2 inputs and 2 slacks (>= 0), or 4 free inputs (a joint QP of two agents).
    The pool passes the bounds only when they are other arrays than the
    solver holds; the answers equal those of a pool that always passes them
    (fresh read-only copies each time), to the bit."""
    from mjcbf import qp

    def frozen(a):
        a = a.copy()
        a.flags.writeable = False
        return a

    rng = np.random.default_rng(7)
    skip, full = SolverPool(), SolverPool()
    for t in range(60):
        G = rng.normal(size=(6, 4))
        h = rng.uniform(0.1, 1.0, 6)
        P = np.diag(rng.uniform(1.0, 3.0, 4))
        c = rng.normal(size=4) * 3.0
        lb, ub = qp.variable_bounds(2, 2) if t % 3 else qp.variable_bounds(4, 0)
        nu = 2 if t % 3 else 4
        a = skip.solve(qp.Problem(P, c, G, h, lb, ub, nu))
        b = full.solve(qp.Problem(P, c, G, h, frozen(lb), frozen(ub), nu))
        assert a.ok and b.ok
        np.testing.assert_array_equal(a.x, b.x)
        assert np.all(a.x[2:] >= -1e-9) or nu == 4   # (the slacks' bounds held)
    assert len(skip._solvers) == 1


@pytest.mark.slow
def test_controller_steps_compile_nothing():
    """The warm-up at construction covers every argument type a run uses, so
    no control step (timed) pays for compilation. Run in a fresh process:
    earlier tests' runs would already have added any signature a step adds."""
    if os.environ.get("MJCBF_FRESH_PROCESS") != "1":
        out = subprocess.run(
            [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-n", "0", "-m", "",
             f"{__file__}::test_controller_steps_compile_nothing"],
            env={**os.environ, "MJCBF_FRESH_PROCESS": "1"}, capture_output=True, text=True)
        assert out.returncode == 0, out.stdout[-3000:]
        return
    from mjcbf import qp, sim
    from mjcbf import fma
    from mjcbf.controllers import make_controller
    from mjcbf.controllers.cbfvo import kernel, static
    from mjcbf.qp import (bicycle_kernel, mixed_kernel, pair_kernel, problem, rows, shortcuts,
                          static_kernel)
    from mjcbf.scenefile import load_scene, read_document
    from mjcbf.shapes import closest
    from mjcbf.vehicles import double_integrator
    from mjcbf.world import World

    kernels = [pair_kernel.group_rows, rows.violation, rows.violators, rows.polygon_keep,
               shortcuts.soft_minimiser_2d, problem._problem_arrays, double_integrator.pd_law,
               static_kernel.merge, closest.closest_points, static.cutoff,
               kernel.step, fma.speed_offsets,
               bicycle_kernel.bicycle_rows, mixed_kernel.mixed_rows]
    qp.warm_up()
    static.warm_up()                            # (the controller's, when boxes are near)
    World(load_scene("scenes/circle2.toml"))   # a disc vehicle warms its PD kernel
    # (a controller of circle4 warms the whole step at its setup)
    make_controller("cbfvo", World(load_scene("scenes/circle4.toml")))
    make_controller("cbfvo", World(load_scene("scenes/hard/mixed_cars_discs.toml")))
    before = [len(kf.signatures) for kf in kernels]
    assert all(before)
    assert len(kernel.step.signatures) == 1   # (the fused and the whole step share one)
    for name in ("circle4", "doorway", "cars2", "pillars", "hard/mixed_cars_discs"):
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


def test_problem_of_recovers_a_built_problem_from_its_arrays():
    # (scripts that record solves intercept SolverPool.solve_arrays, which
    # takes arrays; problem_of must give back the Problem, nu included)
    from mjcbf.qp.problem import problem_of, variable_bounds

    for nu, soft in ((2, []), (2, [(RNG.normal(size=(3, 2)), RNG.normal(size=3), np.ones(3))]),
                     (3, [(RNG.normal(size=(2, 3)), RNG.normal(size=2), np.ones(2))])):
        prob = build(RNG.normal(size=nu), 1.0, soft, [(RNG.normal(size=(4, nu)),
                                                       RNG.normal(size=4))])
        got = problem_of(prob.P, prob.c, prob.G, prob.h, prob.lb, prob.ub)
        assert got.nu == prob.nu
        assert all(getattr(got, f) is getattr(prob, f) for f in ("P", "c", "G", "h", "lb", "ub"))
    free = variable_bounds(4, 0)
    assert problem_of(np.eye(4), np.zeros(4), np.zeros((0, 4)), np.zeros(0), *free).nu == 4
