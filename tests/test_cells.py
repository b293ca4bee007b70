"""The cell grid's pairs (mjcbf.cells.pairs_within) against brute force, and
the candidate pairs it gives the controller against the k-d tree's."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from mjcbf.cells import PAD, bin_points, pairs_within


def _brute(pos, radius):
    d = np.sqrt(((pos[:, None] - pos[None]) ** 2).sum(-1))
    a, b = np.nonzero(np.triu(d <= radius, 1))
    return set(zip(a.tolist(), b.tolist())), d


@pytest.mark.parametrize("dim", [2, 3])
def test_pairs_within_are_every_pair_within_the_radius(dim):
    rng = np.random.default_rng(dim)
    for t in range(40):
        n = int(rng.integers(2, 400))
        radius = float(rng.uniform(0.5, 12.0))
        pos = rng.uniform(-1.0, 1.0, (n, dim)) * radius * float(rng.uniform(1.0, 25.0 if dim == 2 else 7.0))
        if t % 3 == 0:   # pairs exactly at the radius along an axis, and on cell edges
            pos[1::2] = pos[0:n - 1:2] + radius * np.eye(dim)[t % dim]
            pos[::5, 0] = np.round(pos[::5, 0] / radius) * radius
        a, b, d2, ok = pairs_within(pos, radius)
        assert ok
        got = {(min(i, j), max(i, j)) for i, j in zip(a.tolist(), b.tolist())}
        assert len(got) == len(a), "a pair twice"
        assert np.array_equal(d2, ((pos[b] - pos[a]) ** 2).sum(-1))
        want, d = _brute(pos, radius)
        assert want <= got, sorted(want - got)[:5]
        extra = [d[i, j] for i, j in got - want]
        assert all(radius < x <= radius * (1 + 2 * PAD) for x in extra)
        tree = {tuple(p) for p in cKDTree(pos).query_pairs(radius).__iter__()}
        assert {(min(p), max(p)) for p in tree} <= got


def test_bin_points_declines_a_sparse_crowd():
    pos = np.array([[0.0, 0.0], [1e6, 1e6], [3.0, 4.0]])
    assert bin_points(pos, 1.0)[1].shape[0] == 0
    assert not pairs_within(pos, 1.0)[3]
    assert bin_points(pos, 1e5)[1].shape[0] > 0
    assert bin_points(pos, 0.0)[1].shape[0] == 0      # (a zero radius: the tree's case)


def test_bin_points_orders_each_cell_by_index():
    rng = np.random.default_rng(0)
    pos = rng.uniform(0.0, 10.0, (300, 2))
    key, first, order, delta = bin_points(pos, 1.5)
    assert sorted(order.tolist()) == list(range(300))
    for c in range(first.shape[0] - 1):
        run = order[first[c]:first[c + 1]]
        assert np.all(np.diff(run) > 0) and np.all(key[run] == c)
    assert len(delta) == 4 and np.all(delta > 0)
