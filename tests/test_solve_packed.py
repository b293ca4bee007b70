"""SolverPool.solve_packed: PIQP on a compiled step's packed problems in one
loop gives what solve_arrays gives on each (packed_problem's views), to the
bit, over a run of steps on one pool; failures reach the fallback in order,
before the next solve; and where solve_arrays is intercepted it solves
nothing, so that every solve still goes through the interception."""

import numpy as np
import pytest

from mjcbf.qp import packed, variable_bounds
from mjcbf.qp.solver import SolverPool

RNG = np.random.default_rng(11)


def _pack(problems):
    """``(qb, qi)`` in :func:`mjcbf.qp.packed.problems`' layout for a list
    of per-agent problems ``(P, c, G, h, m)`` or ``None`` (nothing packed)."""
    qb, qi = [], []
    t = 0
    for prob in problems:
        if prob is None:
            qi += [-1, -1, -1, -1]
            continue
        P, c, G, h, m = prob
        parts = [P.ravel(order="F"), G.ravel(order="F"), c, h]
        qi += [t, len(c), len(h), m]
        qb += parts
        t += sum(len(p) for p in parts)
    return (np.concatenate(qb) if qb else np.zeros(0)), np.array(qi, dtype=np.int64)


def _problem(m: int, r_hard: int, infeasible: bool = False):
    """One agent's slack QP: 2 inputs, ``m`` slacks, ``m`` soft rows and
    ``r_hard`` hard rows (``infeasible``: two hard rows no input meets)."""
    P = np.diag(np.concatenate([np.full(2, 2.0), RNG.uniform(2.0, 50.0, m)]))
    c = np.concatenate([RNG.normal(size=2), np.zeros(m)])
    Gs = np.hstack([RNG.normal(size=(m, 2)), -np.eye(m)])
    hs = RNG.uniform(-0.5, 0.5, m)
    Gh = np.hstack([RNG.normal(size=(r_hard, 2)), np.zeros((r_hard, m))])
    hh = RNG.uniform(0.2, 1.0, r_hard)
    if infeasible:
        Gh[:2, :2] = [[1.0, 0.0], [-1.0, 0.0]]
        hh[:2] = [-1.0, -1.0]
    return P, c, np.vstack([Gs, Gh]), np.concatenate([hs, hh]), m


def _steps(k=6, steps=40, fail_every=0):
    out = []
    for t in range(steps):
        probs = []
        for n in range(k):
            if RNG.uniform() < 0.3:
                probs.append(None)
            else:
                bad = fail_every and (t * k + n) % fail_every == 0
                probs.append(_problem(int(RNG.integers(0, 3)), int(RNG.integers(2, 5)) + 2 * bad,
                                      infeasible=bad))
        out.append(_pack(probs))
    return out


def _by_arrays(pool, qb, qi, k, log):
    """The controller's loop through solve_arrays, per packed problem."""
    U, answer = np.full((k, 2), np.nan), np.full(k, -1, dtype=np.int64)
    for n in range(k):
        prob = packed.packed_problem(qb, qi, n)
        if prob is None:
            continue
        P, c, G, h, m = prob
        x, ok, _, _ = pool.solve_arrays(P, c, G, h, *variable_bounds(2, m))
        if ok:
            U[n], answer[n] = x[:2], 2
        else:
            log.append(n)
            U[n], answer[n] = (9.0, 9.0), 3
    return U, answer


@pytest.mark.parametrize("fail_every", [0, 7])
def test_solve_packed_equals_solve_arrays_to_the_bit(fail_every):
    k = 6
    steps = _steps(k, fail_every=fail_every)
    a, b = SolverPool(), SolverPool()
    fails_a, fails_b = [], []
    for qb, qi in steps:
        U_ref, ans_ref = _by_arrays(b, qb, qi, k, fails_b)
        U, answer = np.full((k, 2), np.nan), np.full(k, -1, dtype=np.int64)
        times = []

        def fail(n):
            # (in order, before the next solve: every earlier problem has its time)
            fails_a.append(n)
            assert len(times) == sum(q >= 0 for q in qi[0:4 * n + 1:4])
            return (9.0, 9.0), 3

        solved = a.solve_packed(qb, qi, U, answer, 2, times, fail)
        assert solved == len(times) == int(np.count_nonzero(qi[::4] >= 0))
        assert np.array_equal(U, U_ref, equal_nan=True) and np.array_equal(answer, ans_ref)
    assert fails_a == fails_b
    assert bool(fails_a) == bool(fail_every)
    assert 0.0 < a.piqp_seconds and set(a._solvers) == set(b._solvers)


def test_solve_packed_steps_aside_where_solve_arrays_is_intercepted(monkeypatch):
    (qb, qi), = _steps(4, steps=1)
    U, answer = np.zeros((4, 2)), np.full(4, -1, dtype=np.int64)
    pool = SolverPool()
    pool.solve_arrays = lambda *arrays: None       # (a recording script's hook)
    assert pool.solve_packed(qb, qi, U, answer, 2, [], None) == -1
    monkeypatch.setattr(SolverPool, "solve_arrays", lambda self, *arrays: None)
    assert SolverPool().solve_packed(qb, qi, U, answer, 2, [], None) == -1
    assert np.all(U == 0.0) and np.all(answer == -1)


def test_a_run_with_solve_arrays_intercepted_sees_every_piqp_solve(monkeypatch):
    """The controller takes the per-problem path when solve_arrays is
    intercepted: as many solves reach the interception as the run counts."""
    from mjcbf import sim
    from mjcbf.scenefile import load_scene

    seen = [0]
    original = SolverPool.solve_arrays

    def counting(self, *arrays):
        seen[0] += 1
        return original(self, *arrays)

    monkeypatch.setattr(SolverPool, "solve_arrays", counting)
    scene = load_scene("scenes/circle8.toml", overrides=["duration=6.0"])
    res = sim.run(scene)
    assert res.metrics["qp_solves"] > 0 and seen[0] >= res.metrics["qp_solves"]
