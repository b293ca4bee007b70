"""Candidate pairs of the CBF-VO controller (mjcbf.controllers.cbfvo.neighbours):
exact neighbour culling against the full pairwise set, and the radius bounds."""

import math

import numpy as np
import pytest

from mjcbf import barriers
from mjcbf.controllers.cbfvo import (ROW_TOL, CbfVoConfig, CbfVoController, brake_radius,
                                     default_sensing_radius, neighbours)
from mjcbf.params import Params
from mjcbf.world import World

from cbfvo_support import random_scene, set_state

RNG = np.random.default_rng(7)


def _violable_pairs(world, ctrl):
    """All (i, j) whose braking row some admissible input violates (full N^2)."""
    states, P, V = world.read()
    veh = world.groups[0].vehicle
    X = states[0]
    p_i, v_i, a, B = veh.point_dynamics(X)
    verts = veh.input_vertices(X)
    p = P[None, :, :] - p_i[:, None, :]
    v = V[None, :, :] - v_i[:, None, :]
    r = ctrl.R[None, :] + ctrl.R[:, None]
    hc, dp, dv, appr = barriers.h_brake(p, v, r, ctrl.u_max[:, None])
    G, b = barriers.cbf_row(hc, dp, dv, v, a[:, None, :], B[:, None], ctrl.alpha_c[:, None])
    support = np.max(np.einsum("kmj,kvj->kmv", G, verts), axis=2)
    mask = appr & (support > b - ROW_TOL)
    np.fill_diagonal(mask, False)
    dist = np.linalg.norm(p, axis=2)
    radius = ctrl.neighbours.query_radius(np.arange(world.n), v_i, a, B, verts)
    return mask, dist, radius


def test_culling_never_drops_a_braking_row_that_could_be_active(monkeypatch):
    monkeypatch.setattr(neighbours, "DENSE_PAIRS", 0)  # force the k-d tree path
    scene = random_scene()
    w_cull, w_full = World(scene), World(scene)
    c_cull = CbfVoController(w_cull, CbfVoConfig(use_vo=False))
    c_full = CbfVoController(w_full, CbfVoConfig(use_vo=False))
    c_full.neighbours.query_radius = lambda *args: math.inf  # every pair, dense
    rng = np.random.default_rng(3)
    n_violable = 0
    for trial in range(4):
        state = rng.bit_generator.state
        for w in (w_cull, w_full):
            rng.bit_generator.state = state
            set_state(w, rng, vmax=2.0)
            w.data.time = 0.05 * (trial + 1)
        U_cull = c_cull.compute(w_cull.data)[0]
        U_full = c_full.compute(w_full.data)[0]
        mask, dist, radius = _violable_pairs(w_cull, c_cull)  # radius of this snapshot
        n_violable += int(mask.sum())
        assert np.all(dist[mask] <= radius)
        np.testing.assert_allclose(U_cull, U_full, atol=1e-12)
    assert n_violable > 20  # the scenario exercises the rows
    assert c_cull.pairs_considered < c_full.pairs_considered / 3


@pytest.mark.parametrize("dense", [True, False])
def test_pairs_are_sorted_within_the_radius_and_exclude_the_agent_itself(monkeypatch, dense):
    if not dense:
        monkeypatch.setattr(neighbours, "DENSE_PAIRS", 0)
    M = 30
    allP = RNG.uniform(-8, 8, size=(M, 2))
    nb = neighbours.Neighbours(np.full(M, 0.55), np.ones(M), np.full(M, 10.0),
                               np.full(M, np.inf), True, True)
    nb.start_step(RNG.normal(size=(M, 2)))
    idx = np.array([2, 5, 11, 17, 29])
    n, j, dist = nb.pairs(idx, allP[idx], allP, 6.0)
    d = np.linalg.norm(allP[None] - allP[idx][:, None], axis=2)
    exp_n, exp_j = np.nonzero(d <= 6.0)
    keep = idx[exp_n] != exp_j
    np.testing.assert_array_equal(n, exp_n[keep])
    np.testing.assert_array_equal(j, exp_j[keep])
    np.testing.assert_allclose(dist, d[exp_n[keep], exp_j[keep]], rtol=1e-14)
    # An infinite radius: every other object, no distances.
    n, j, dist = nb.pairs(idx, allP[idx], allP, math.inf)
    assert dist is None and len(n) == len(idx) * (M - 1)
    assert not np.any(idx[n] == j)


def test_brake_radius_bound_against_sampled_inputs():
    # Pairs just beyond brake_radius: no input on the unit disc violates the row.
    p_ = Params()
    for _ in range(200):
        speed = RNG.uniform(0.0, 4.0)
        d = brake_radius(1.1, speed, p_.u_max, p_.u_max, p_.alpha_c) * (1 + 1e-9)
        ang = RNG.uniform(0, 2 * np.pi)
        pos = d * np.array([np.cos(ang), np.sin(ang)])
        vel = RNG.normal(size=2)
        vel *= speed / max(np.linalg.norm(vel), 1e-12)
        h, dp, dv, _ = barriers.h_brake(pos, vel, 1.1, p_.u_max)
        th = np.linspace(0, 2 * np.pi, 64)
        U = np.stack([np.cos(th), np.sin(th)], axis=1)
        hdot = barriers.h_dot(dp, dv, vel, np.zeros(2), np.eye(2), U)
        assert np.all(hdot + p_.alpha_c * h >= -1e-9)


def test_default_sensing_radius_value():
    assert default_sensing_radius(Params(), 0.05, 0.5, 0.5) == pytest.approx(10.1)
