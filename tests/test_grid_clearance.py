"""The grid clearance of large crowds (ContactMonitor._grid_clearance)
against brute force: exact, below 1 m and above (where the grid widens its
cut-off); given the run's minimum so far, the same running minimum."""

import types

import numpy as np

from mjcbf.sim.contacts import ContactMonitor


def _brute(pos, r):
    d = np.linalg.norm(pos[:, None] - pos[None], axis=2) - r[:, None] - r[None]
    np.fill_diagonal(d, np.inf)
    return float(d.min())


def test_grid_clearance_is_the_smallest_gap_of_any_pair():
    rng = np.random.default_rng(3)
    seen_small = seen_mid = 0
    for t in range(60):
        n = int(rng.integers(201, 600))
        r = rng.uniform(0.2, 0.8, n) if t % 2 else np.full(n, 0.5)
        if t % 4 < 2:   # scattered: overlaps and small gaps
            pos = rng.uniform(0.0, float(rng.uniform(15.0, 120.0)), (n, 2))
        else:           # a jittered grid: gaps from 0.1 to 1.5 m
            side = int(np.ceil(np.sqrt(n)))
            grid = np.stack(np.meshgrid(np.arange(side), np.arange(side)), -1).reshape(-1, 2)
            pos = grid[:n] * (2.0 * r.max() + rng.uniform(0.2, 1.6)) \
                + rng.normal(0.0, 0.03, (n, 2))
        got = ContactMonitor._grid_clearance(types.SimpleNamespace(_sphere_r=r), pos)
        want = _brute(pos, r)
        if want < 1.0 or t % 2 == 0:
            assert got == want, (t, got, want)
        else:   # (unequal radii: d - r_i - r_j in one order or the other, to the last bit)
            assert abs(got - want) <= 4e-16 * abs(want), (t, got, want)
        for below in (want - 0.05, want, want + 1e-12, want + 0.2, 0.9, 5.0):
            part = ContactMonitor._grid_clearance(types.SimpleNamespace(_sphere_r=r), pos, below)
            if want < 1.0 or t % 2 == 0:
                assert min(below, part) == min(below, want), (t, below, part, want)
            else:
                assert abs(min(below, part) - min(below, want)) <= 4e-16 * abs(want)
        seen_small += want < 0.25
        seen_mid += 0.25 <= want < 1.0
    assert seen_small and seen_mid  # both stages of the search were exercised


def test_cell_search_equals_brute_force_in_the_plane_and_in_space():
    """mjcbf.sim.clearance.min_gap_within: the same smallest gap as brute
    force over the pairs closer than the cut-off (bit for bit), in 2-D and
    3-D, also where cells of the cut-off's width would far outnumber the
    centres (the cells grow); nan (the caller's k-d tree instead) only where
    a dense cluster beside a wide extent would make the cells compare far
    more pairs than there are centres."""
    from mjcbf.sim.clearance import min_gap_within

    rng = np.random.default_rng(8)
    grown = 0
    for t in range(80):
        dim = 2 + t % 2
        n = int(rng.integers(2, 400))
        pos = rng.uniform(0.0, float(rng.uniform(3.0, 400.0 if dim == 2 else 60.0)), (n, dim))
        r = rng.uniform(0.1, 0.7, n)
        cut = float(rng.uniform(0.5, 4.0))
        diff = pos[:, None] - pos[None]
        d = np.sqrt(np.sum(diff * diff, axis=2))
        gap = d - r[:, None] - r[None]
        i, j = np.triu_indices(n, 1)
        near = d[i, j] < cut
        want = float(gap[i, j][near].min()) if near.any() else np.inf
        got = min_gap_within(pos, r, cut)
        assert got == want, (t, got, want)
        grown += np.prod((pos.max(0) - pos.min(0)) / cut + 3.0) > 8 * n + 4096
    assert grown >= 10   # the grown cells were exercised
    far = np.array([[0.0, 0.0, 0.0], [1e6, 1e6, 1e6]])
    assert min_gap_within(far, np.ones(2), 1e-3) == np.inf
    cluster = np.vstack([rng.uniform(0.0, 1.0, (3000, 3)), [[1e6, 1e6, 1e6]]])
    assert np.isnan(min_gap_within(cluster, np.full(3001, 0.01), 0.1))
