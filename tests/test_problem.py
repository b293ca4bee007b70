"""The per-agent QP as data (mjcbf.qp.problem): layout of P, c, G, h and the
bounds, and the block builder against the single-block builder."""

import numpy as np
import pytest

from mjcbf.qp import Problem, build, build_problem, variable_bounds
from mjcbf.qp.problem import HARD_BLOCKS, SOFT_BLOCKS, _problem_arrays

RNG = np.random.default_rng(1)


def _blocks(soft_sizes, hard_sizes, nu=2):
    soft = [(RNG.normal(size=(m, nu)), RNG.normal(size=m), RNG.uniform(1, 9, size=m))
            for m in soft_sizes]
    hard = [(RNG.normal(size=(m, nu)), RNG.normal(size=m)) for m in hard_sizes]
    return soft, hard


def _stacked(u, k_u, soft, hard):
    nu = u.shape[0]
    cat = (lambda xs, shape: np.concatenate(xs) if xs else np.zeros(shape))
    return build_problem(u, k_u, cat([b[0] for b in soft], (0, nu)), cat([b[1] for b in soft], 0),
                         cat([b[2] for b in soft], 0), cat([b[0] for b in hard], (0, nu)),
                         cat([b[1] for b in hard], 0))


def _assert_same(a, b):
    for x, y in zip((a.P, a.c, a.G, a.h, a.lb, a.ub), (b.P, b.c, b.G, b.h, b.lb, b.ub)):
        np.testing.assert_array_equal(x, y)
    assert a.nu == b.nu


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
    _assert_same(a, b)
    assert a.G.flags.f_contiguous and a.P.flags.f_contiguous
    n = 2 + 3
    assert a.G.shape == (3 + 23, n)
    np.testing.assert_array_equal(a.G[:3, 2:], -np.eye(3))     # one slack per soft row
    np.testing.assert_array_equal(np.diag(a.P), np.r_[3.0, 3.0, 2 * ws[0]])


@pytest.mark.parametrize("soft_sizes,hard_sizes", [
    ((), ()), ((4,), (3,)), ((2, 5), (1, 0, 6)), ((1, 0, 2), (2, 3, 0, 1, 4, 16))])
@pytest.mark.parametrize("nu", [2, 3])
def test_build_pads_blocks_and_equals_the_stacked_problem(soft_sizes, hard_sizes, nu):
    assert len(soft_sizes) <= SOFT_BLOCKS and len(hard_sizes) <= HARD_BLOCKS
    u = RNG.normal(size=nu)
    soft, hard = _blocks(soft_sizes, hard_sizes, nu)
    prob = build(u, 0.7, soft, hard)
    _assert_same(prob, _stacked(u, 0.7, soft, hard))
    m, r = sum(soft_sizes), sum(hard_sizes)
    assert prob.P.shape == (nu + m, nu + m) and prob.G.shape == (m + r, nu + m)
    assert prob.nu == nu


def test_build_accepts_non_contiguous_and_integer_rows():
    # Row blocks sliced out of larger arrays (strided) or given as integers
    # assemble to the same problem as their float, contiguous copies.
    big = RNG.normal(size=(8, 4))
    G = big[::2, 1:3]
    h = np.arange(4)
    prob = build(np.zeros(2), 1.0, [], [(G, h)])
    ref = build(np.zeros(2), 1.0, [], [(np.ascontiguousarray(G), h.astype(float))])
    _assert_same(prob, ref)


def test_assemble_shapes_and_slack_structure():
    u_ref = RNG.normal(size=2)
    soft, hard = _blocks((3,), (2, 16))
    w = soft[0][2]
    prob = build(u_ref, 2.0, soft, hard)
    assert prob.P.shape == (5, 5) and prob.G.shape == (3 + 18, 5)
    np.testing.assert_allclose(prob.G[:3, 2:], -np.eye(3))
    np.testing.assert_allclose(prob.G[3:, 2:], 0.0)
    np.testing.assert_allclose(prob.G[:3, :2], soft[0][0])
    np.testing.assert_allclose(prob.G[3:, :2], np.concatenate([hard[0][0], hard[1][0]]))
    np.testing.assert_allclose(prob.h, np.concatenate([soft[0][1], hard[0][1], hard[1][1]]))
    np.testing.assert_allclose(np.diag(prob.P), np.r_[4.0, 4.0, 2 * w])
    np.testing.assert_allclose(prob.P - np.diag(np.diag(prob.P)), 0.0)
    np.testing.assert_allclose(prob.c, np.r_[-4.0 * u_ref, np.zeros(3)])
    assert np.all(prob.lb[2:] == 0) and np.all(np.isinf(prob.lb[:2]))
    assert np.all(np.isinf(prob.ub))


def test_variable_bounds_are_shared_and_read_only():
    lb, ub = variable_bounds(2, 4)
    assert variable_bounds(2, 4)[0] is lb
    np.testing.assert_array_equal(lb, [-np.inf, -np.inf, 0, 0, 0, 0])
    np.testing.assert_array_equal(ub, np.inf)
    with pytest.raises(ValueError):
        lb[0] = 0.0
