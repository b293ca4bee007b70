"""Owner-sorted row blocks (mjcbf.qp.rows): slicing per agent, the compiled
violation check and the "can bind on the input polygon" test, against numpy."""

import numpy as np

from mjcbf.qp import RowBlock
from mjcbf.qp.rows import polygon_keep, violation

RNG = np.random.default_rng(7)
TOL = 1e-6


def _block(k=7, Q=20, nu=2, weights=False):
    owner = np.sort(RNG.integers(0, k, size=Q)).astype(np.int64)
    G, h = RNG.normal(size=(Q, nu)), RNG.normal(size=Q)
    w = RNG.uniform(1, 9, size=Q) if weights else np.zeros(0)
    return RowBlock(G, h, owner, k, w)


def _numpy_violation(owner, G, h, U, k):
    viol, hmax = np.zeros(k), np.zeros(k)
    np.maximum.at(viol, owner, np.einsum("qj,qj->q", G, U[owner]) - h)
    np.maximum.at(hmax, owner, np.abs(h))
    return viol, hmax


def test_violation_matches_numpy():
    k = 7
    b = _block(k)
    U = RNG.normal(size=(k, 2))
    viol, hmax = violation(b.owner, b.G, b.h, U, k)
    ev, eh = _numpy_violation(b.owner, b.G, b.h, U, k)
    np.testing.assert_array_equal(viol, ev)
    np.testing.assert_array_equal(hmax, eh)
    v2, h2 = b.violation(U)
    np.testing.assert_array_equal(v2, ev)
    np.testing.assert_array_equal(h2, eh)
    exp = np.zeros(k, dtype=bool)
    exp[b.owner[np.einsum("qj,qj->q", b.G, U[b.owner]) > b.h]] = True
    np.testing.assert_array_equal(b.violated(U), exp)
    assert exp.any() and not exp.all()       # both outcomes exercised


def test_agents_without_rows_violate_nothing():
    b = RowBlock.empty(3, 4)
    assert len(b) == 0 and b.G.shape == (0, 3)
    viol, hmax = b.violation(RNG.normal(size=(4, 3)))
    np.testing.assert_array_equal(viol, 0.0)
    np.testing.assert_array_equal(hmax, 0.0)
    assert not b.violated(RNG.normal(size=(4, 3))).any()
    assert all(b.range(n) == (0, 0) for n in range(4))


def test_range_and_rows_of_slice_each_agents_rows():
    k = 6
    b = _block(k, Q=25, weights=True)
    seen = 0
    for n in range(k):
        t0, t1 = b.range(n)
        np.testing.assert_array_equal(b.owner[t0:t1], n)
        G, h, w = b.rows_of(n)
        np.testing.assert_array_equal(G, b.G[b.owner == n])
        np.testing.assert_array_equal(h, b.h[b.owner == n])
        np.testing.assert_array_equal(w, b.w[b.owner == n])
        assert G.flags.c_contiguous and h.flags.c_contiguous and w.flags.c_contiguous
        seen += t1 - t0
    assert seen == len(b)
    # Hard rows (no weights): rows_of gives an empty w.
    hard = RowBlock(b.G, b.h, b.owner, k)
    assert hard.rows_of(int(b.owner[0]))[2].shape == (0,)


def test_per_agent_flattens_and_keeps_rows_in_agent_order():
    k, r, nu = 4, 5, 3
    G = RNG.normal(size=(k, r, nu))
    h = RNG.normal(size=(k, r))
    full = RowBlock.per_agent(G, h)
    assert len(full) == k * r and full.k == k
    np.testing.assert_array_equal(full.owner, np.repeat(np.arange(k), r))
    np.testing.assert_array_equal(full.G, G.reshape(k * r, nu))
    keep = RNG.random((k, r)) < 0.5
    keep[1] = False                          # an agent with no kept row
    part = RowBlock.per_agent(G, h, keep)
    assert len(part) == int(keep.sum())
    assert part.range(1)[0] == part.range(1)[1]
    for n in range(k):
        Gn, hn, _ = part.rows_of(n)
        np.testing.assert_array_equal(Gn, G[n][keep[n]])
        np.testing.assert_array_equal(hn, h[n][keep[n]])
    U = RNG.normal(size=(k, nu))
    exp = np.any((np.matmul(G, U[:, :, None])[:, :, 0] > h) & keep, axis=1)
    np.testing.assert_array_equal(part.violated(U), exp)


def test_polygon_keep_matches_numpy():
    k, r = 7, 16
    G = RNG.normal(size=(k, r, 2))
    h = RNG.uniform(-0.5, 1.0, size=(k, r))
    verts = RNG.normal(size=(k, 10, 2))
    keep = polygon_keep(G, h, verts, TOL)
    np.testing.assert_array_equal(
        keep, np.max(np.matmul(G, np.swapaxes(verts, 1, 2)), axis=2) > h - TOL)
    assert keep.any() and not keep.all()
