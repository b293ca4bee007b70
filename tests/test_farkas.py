"""Farkas certificates of the joint conflicts (:mod:`mjcbf.qp.farkas`): a
certificate is a proof, so it must exist for rows that admit no input of the
polygons, never exist for rows that admit one, and a recorded doorway_narrow
conflict must be certified and confirmed infeasible by an independent check."""

from __future__ import annotations

import numpy as np
import pytest

from mjcbf.qp import farkas


def _polygon(sides: int, r: float = 1.0) -> np.ndarray:
    a = 2 * np.pi * np.arange(sides) / sides
    return r * np.stack([np.cos(a), np.sin(a)], axis=1)


def _polygon_rows(V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows ``G x <= h`` of the convex polygon with vertices ``V`` (counter-clockwise)."""
    E = np.roll(V, -1, axis=0) - V
    N = np.stack([E[:, 1], -E[:, 0]], axis=1)
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    return N, np.einsum("ij,ij->i", N, V)


def _check(G, h, y, V):
    assert y is not None
    assert np.all(y >= 0.0)
    assert h @ y == pytest.approx(-1.0, abs=1e-9)
    assert farkas.lower_bound(G, y, V) > h @ y


def _stack(blocks, q, nu=2):
    """Rows of several agents: ``blocks`` of ``(member, G (r, nu), h)`` or
    ``(None, G (r, q nu), h)`` for joint rows."""
    G = np.zeros((sum(len(h) for _, _, h in blocks), q * nu))
    h = np.zeros(G.shape[0])
    t = 0
    for m, Gb, hb in blocks:
        if m is None:
            G[t:t + len(hb)] = Gb
        else:
            G[t:t + len(hb), m * nu:(m + 1) * nu] = Gb
        h[t:t + len(hb)] = hb
        t += len(hb)
    return G, h


def test_one_agent_asked_for_two_opposite_brakes_is_certified():
    V = _polygon(16)
    Gp, hp = _polygon_rows(V)
    G = np.vstack([Gp, [[-1.0, 0.0], [1.0, 0.0]]])
    h = np.concatenate([hp, [-0.5, 0.2]])      # u_x >= 0.5 and u_x <= 0.2
    _check(G, h, farkas.certificate(G, h, [V]), [V])


def test_a_row_outside_the_polygon_is_certified_without_the_polygon_rows():
    V = _polygon(16)
    G, h = np.array([[-1.0, 0.0]]), np.array([-1.01])   # u_x >= 1.01 > the polygon's reach
    _check(G, h, farkas.certificate(G, h, [V]), [V])
    h_ok = np.array([-0.99])                             # the vertex (1, 0) satisfies it
    assert farkas.certificate(G, h_ok, [V]) is None


def test_a_pair_row_beyond_both_agents_braking_together_is_certified():
    V = _polygon(16)
    Gp, hp = _polygon_rows(V)
    joint = np.array([[1.0, 0.0, -1.0, 0.0]])
    for need, infeasible in ((2.0 + 1e-3, True), (2.0 - 1e-3, False)):
        G, h = _stack([(0, Gp, hp), (1, Gp, hp), (None, joint, np.array([-need]))], 2)
        y = farkas.certificate(G, h, [V, V])
        if infeasible:
            _check(G, h, y, [V, V])
        else:
            assert y is None


def test_never_a_certificate_for_rows_with_an_admissible_point():
    rng = np.random.default_rng(0)
    V = _polygon(16)
    Gp, hp = _polygon_rows(V)
    for _ in range(200):
        q = int(rng.integers(1, 4))
        x = np.concatenate([V[rng.integers(16)] * rng.uniform(0, 1) for _ in range(q)])
        G = rng.normal(size=(int(rng.integers(1, 12)), 2 * q))
        h = G @ x + rng.uniform(0.0, 0.2, size=G.shape[0])   # x satisfies every row
        G, h = np.vstack([G] + [_stack([(m, Gp, hp)], q)[0] for m in range(q)]), \
            np.concatenate([h] + [hp] * q)
        assert farkas.certificate(G, h, [V] * q) is None


def test_random_infeasible_systems_are_certified():
    """Rows that push a point of each polygon's far side further out: the
    polygon's own support bounds them, so no admissible point exists."""
    rng = np.random.default_rng(1)
    V = _polygon(16)
    found = 0
    for _ in range(100):
        q = int(rng.integers(1, 4))
        g = rng.normal(size=2 * q)
        # max over the product of polygons of -g.x is sum_m max_v -g_m.v
        reach = sum(np.max(V @ -g[2 * m:2 * m + 2]) for m in range(q))
        G = np.vstack([-g[None, :], rng.normal(size=(3, 2 * q))])
        h = np.concatenate([[-(reach + 0.01)], rng.uniform(0.5, 2.0, size=3)])
        y = farkas.certificate(G, h, [V] * q)
        _check(G, h, y, [V] * q)
        found += 1
    assert found == 100


def test_doorway_narrow_conflicts_are_certified_and_confirmed_infeasible():
    """The joint QPs of doorway_narrow (the first jittered seed of the hard
    suite's run with any) that PIQP does not solve: each has a certificate,
    and an independent feasibility LP over the same rows (largest violation
    minimised) stays positive. Which seeds have them moves with the
    machine's rounding (seed 5 on one Intel Xeon, 8 on one AMD EPYC); a run
    takes about 0.4 s."""
    from mjcbf import qp
    from mjcbf.controllers.cbfvo import joint
    from mjcbf.scenefile import load_scene, with_agents
    from mjcbf.sim import run
    from dataclasses import replace
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    cases = []
    original = farkas.certificate

    def recording(G, h, V):
        y = original(G, h, V)
        cases.append((G.copy(), h.copy(), [v.copy() for v in V], y))
        return y

    joint.farkas.certificate = recording
    try:
        for seed in (5, 8, *range(20)):   # (where two machines saw them first)
            scene = load_scene(root / "scenes" / "doorway_narrow.toml", seed=seed,
                               overrides=["deadlock.enabled=true", "duration=24"])
            rng = np.random.default_rng(seed)
            scene = with_agents(scene, [
                replace(a, position=(a.position[0] + float(rng.normal(0, 0.05)),
                                     a.position[1] + float(rng.normal(0, 0.05))))
                for a in scene.agents])
            m = run(scene).metrics
            if m["joint_failed"]:
                break
    finally:
        joint.farkas.certificate = original
    assert m["joint_failed"] > 0 and cases
    assert m["joint_infeasible"] == m["joint_failed"]
    pool = qp.SolverPool()
    for G, h, V, y in cases:
        _check(G, h, y, V)
        # min t  s.t.  G_n x - t <= h_n (unit rows): t* > 0 means no x meets every row.
        n = np.linalg.norm(G, axis=1)
        Gn, hn = G / n[:, None], h / n
        r, nx = Gn.shape
        A = np.hstack([Gn, -np.ones((r, 1))])
        P = np.diag(np.r_[np.full(nx, 1e-9), 1e-9])
        sol = pool.solve(qp.Problem(P, np.r_[np.zeros(nx), 1.0], A, hn,
                                    np.full(nx + 1, -np.inf), np.full(nx + 1, np.inf), nx))
        assert sol.ok and sol.x[-1] > 1e-6
