"""The sampled-data braking barrier (mjcbf.barriers.sampled_brake_row):
invariance of h_c under the zero-order hold, feasibility, the capacity."""

import math

import numpy as np
import pytest

from mjcbf import barriers

DT = 0.05


def _polygon(n=16, u_max=1.0):
    th = np.arange(n) * 2 * np.pi / n
    return u_max * np.stack([np.cos(th), np.sin(th)], axis=1)


def _h(p, v, delta, cap):
    d = np.linalg.norm(p, axis=-1)
    proj = np.einsum("...i,...i->...", v, p) / d
    nu = np.minimum(proj, 0.0)
    return d - delta - nu * nu / (2 * cap)


def _inputs_in_polygon(rng, verts, m):
    """m points of the polygon: random convex combinations of the vertices and the vertices."""
    w = rng.dirichlet(np.ones(len(verts)) * 0.3, size=m)
    return np.concatenate([w @ verts, verts])


def _safe_states(rng, m, delta, cap, share_v=1.0):
    out = []
    while len(out) < m:
        p = rng.normal(size=2)
        p *= rng.uniform(delta, delta + 6.0) / np.linalg.norm(p)
        v = rng.normal(size=2) * rng.uniform(0.0, 3.0) * share_v
        if _h(p, v, delta, cap) >= 0.0:
            out.append((p, v))
    return out


def test_capacity_is_the_inradius_of_the_regular_polygon():
    for n in (4, 8, 16, 64):
        assert barriers.brake_capacity(_polygon(n, 2.0)) == pytest.approx(2.0 * math.cos(math.pi / n))
    assert barriers.brake_capacity(_polygon(16) + 3.0) == 0.0  # origin outside


@pytest.mark.parametrize("seed", range(3))
def test_h_c_stays_nonnegative_for_every_admissible_input_satisfying_the_row(seed):
    """One agent, one object at constant velocity (obstacle or passive agent):
    random states with h_c >= 0; every input of the polygon that satisfies
    the row keeps h_c(t + dt) >= (1 - gamma) h_c(t) after MuJoCo's Euler step."""
    rng = np.random.default_rng(seed)
    verts = _polygon()
    cap = barriers.brake_capacity(verts)
    delta, alpha = 1.1, 10.0
    gamma = min(1.0, alpha * DT)
    B = np.eye(2)
    checked = 0
    for p, v in _safe_states(rng, 300, delta, cap):
        h, G, b = barriers.sampled_brake_row(p, v, np.zeros(2), B, delta, cap, alpha, DT)
        assert h == pytest.approx(_h(p, v, delta, cap))
        U = _inputs_in_polygon(rng, verts, 60)
        ok = U @ G <= b
        # Braking at the capacity along -p_hat is admissible and satisfies the row.
        p_hat = p / np.linalg.norm(p)
        assert (-cap * p_hat) @ G <= b + 1e-12
        for u in U[ok]:
            v_next = v - DT * u            # relative velocity after the step
            p_next = p + DT * v_next       # semi-implicit Euler
            assert _h(p_next, v_next, delta, cap) >= (1 - gamma) * h - 1e-12
            checked += 1
    assert checked > 5000


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("uneven", [False, True])
def test_two_controlled_agents_each_with_its_half_keep_the_pair_safe(seed, uneven):
    """Two controlled agents, each with its part of the pair's row (the even
    split, or the uneven one with opposite shifts, as the pins give them):
    braking satisfies each row alone, and every pair of inputs satisfying
    both keeps h_c(t + dt) >= (1 - gamma) h_c(t)."""
    rng = np.random.default_rng(10 + seed)
    verts = _polygon()
    cap = barriers.brake_capacity(verts)
    delta, alpha = 1.1, 10.0
    gamma = min(1.0, alpha * DT)
    B = np.eye(2)
    checked = 0
    for p, v in _safe_states(rng, 200, delta, cap):
        shift = rng.uniform(-1.0, 1.0) if uneven else 0.0
        h, Gi, bi = barriers.sampled_brake_row(p, v, np.zeros(2), B, delta, cap, alpha, DT, 2.0,
                                               shift)
        hj, Gj, bj = barriers.sampled_brake_row(-p, -v, np.zeros(2), B, delta, cap, alpha, DT, 2.0,
                                                -shift)
        assert hj == pytest.approx(h)
        p_hat = p / np.linalg.norm(p)
        assert (-cap * p_hat) @ Gi <= bi + 1e-12 and (cap * p_hat) @ Gj <= bj + 1e-12
        Ui = _inputs_in_polygon(rng, verts, 25)
        Uj = _inputs_in_polygon(rng, verts, 25)
        Ui, Uj = Ui[Ui @ Gi <= bi], Uj[Uj @ Gj <= bj]
        for ui in Ui:
            v_next = v[None] + DT * (Uj - ui)      # v_j - v_i after the step
            p_next = p[None] + DT * v_next
            assert np.all(_h(p_next, v_next, delta, cap) >= (1 - gamma) * h - 1e-12)
            checked += len(Uj)
    assert checked > 10000


def test_the_bound_is_exact_for_radial_motion():
    """Head-on (v parallel to p) the row's boundary is exactly h_c(t + dt) = (1 - gamma) h_c."""
    cap, delta, alpha = 1.0, 1.0, 10.0
    gamma = alpha * DT
    p, v = np.array([4.0, 0.0]), np.array([-2.0, 0.0])
    h, G, b = barriers.sampled_brake_row(p, v, np.zeros(2), np.eye(2), delta, cap, alpha, DT)
    u = np.array([b / G[0], 0.0])  # on the row's boundary
    v_next = v - DT * u
    assert _h(p + DT * v_next, v_next, delta, cap) == pytest.approx((1 - gamma) * h, abs=1e-12)


def test_continuous_barrier_with_u_max_is_not_invariant_on_the_polygon():
    """Why the capacity matters: with a = u_max the braking set is larger than
    what the 16-gon can stop, and a state on its boundary, approaching along
    an edge midpoint direction, has no admissible input keeping h_c >= 0."""
    verts = _polygon()
    theta = math.pi / 16  # an edge midpoint direction: support cos(pi/16)
    p_hat = np.array([math.cos(theta), math.sin(theta)])
    speed, delta = 2.0, 1.0
    p = p_hat * (delta + speed ** 2 / 2.0 + 1e-9)   # h_c(u_max = 1) = 0
    v = -speed * p_hat
    best = max(_h(p + DT * (v - DT * u), v - DT * u, delta, 1.0) for u in verts)
    assert best < -1e-4


def _squeeze_rows(speed=2.0, gap=1e-3):
    """Rows of an agent at rest between two controlled neighbours closing
    head-on from opposite sides at ``speed``, each pair at h_c = ``gap``."""
    verts = _polygon()
    cap = barriers.brake_capacity(verts)
    delta = 1.1
    d = delta + speed ** 2 / (2 * cap) + gap
    P = np.array([[d, 0.0], [-d, 0.0]])
    V = np.array([[-speed, 0.0], [speed, 0.0]])
    h, G, b = barriers.sampled_brake_row(P, V, np.zeros((2, 2)), np.broadcast_to(np.eye(2), (2, 2, 2)),
                                         delta, cap, 10.0, DT, 2.0)
    return h, G, b, verts


def test_conflicting_neighbours_leave_no_admissible_input():
    """Each row alone is feasible, but together no input of the polygon satisfies
    them: the exact solver's Farkas certificate and a dense grid agree."""
    from mjcbf.controllers.cbfvo.fallback import certified_infeasible

    h, G, b, verts = _squeeze_rows()
    assert np.all(h >= 0.0)
    normals = np.stack([np.cos(np.arange(16) * 2 * np.pi / 16 + np.pi / 16)] * 1
                       + [np.sin(np.arange(16) * 2 * np.pi / 16 + np.pi / 16)], axis=1)
    h_in = np.full(16, math.cos(math.pi / 16))
    for q in range(2):   # each row alone: braking along -p_hat satisfies it
        assert np.min(verts @ G[q] - b[q]) <= 0.0
    assert certified_infeasible(np.zeros(2), [(G, b), (normals, h_in)])
    g = np.linspace(-1, 1, 201)
    U = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
    U = U[np.all(U @ normals.T <= h_in, axis=1)]
    assert np.all(np.max(U @ G.T - b, axis=1) > 0.0)
    # Farther apart, the same pair of rows has a solution.
    _, G2, b2, _ = _squeeze_rows(gap=0.5)
    assert not certified_infeasible(np.zeros(2), [(G2, b2), (normals, h_in)])


def test_the_controller_counts_a_squeeze_as_a_certified_conflict():
    import mjcbf

    speed, cap = 2.0, math.cos(math.pi / 16)
    d = 1.1 + speed ** 2 / (2 * cap) + 1e-3
    doc = {"name": "squeeze", "dynamics": "double_integrator", "method": "cbfvo",
           "timestep": DT, "duration": 0.1, "seed": 0,
           "agents": [{"position": [0.0, 0.0], "goal": [0.0, 5.0]},
                      {"position": [d, 0.0], "goal": [-9.0, 0.0], "velocity": [-speed, 0.0]},
                      {"position": [-d, 0.0], "goal": [9.0, 0.0], "velocity": [speed, 0.0]}]}
    m = mjcbf.run(mjcbf.load_scene(doc)).metrics
    assert m["qp_failures"] >= 1 and m["qp_conflicts"] >= 1
    assert m["qp_conflicts"] <= m["qp_failures"]
