"""When the zero-collision guarantee holds and when it cannot (docs/safety.md), and
the barrier audit in metrics.json (``min_h_c``, ``negative_h_c_steps``).

The line: the braking barrier ``h_c = d - delta - nu^2 / (2 u_max)`` (inflated
radii, closing speed ``nu`` braked by the CBF-VO agent alone) must be >= 0 at
the start for every pair. A passive agent or a static disc that starts inside
that distance can be hit; one that starts outside it is avoided. Each case is
judged by MuJoCo contacts.
"""

from __future__ import annotations

import numpy as np
import pytest

import mjcbf  # noqa: F401
from mjcbf.formations.random import random_scene_document
from mjcbf.scenefile import load_scene
from mjcbf.sim import run

INFL = 1.1   # 1 + default inflation
U_MAX = 1.0  # default u_max, in [m/s^2]


def _h_c0(gap_centres: float, r_sum: float, closing: float) -> float:
    return gap_centres - INFL * r_sum - closing ** 2 / (2.0 * U_MAX)


def head_on_passive(speed: float, distance: float):
    """A CBF-VO agent resting at its goal; a passive disc comes straight at it."""
    doc = {"name": "headon", "stop_at_goal": False, "duration": (distance + 6.0) / speed,
           "agents": [{"position": [0.0, 0.0], "goal": [0.0, 0.0], "radius": 0.5},
                      {"position": [-distance, 0.0], "goal": [-distance, 0.0], "radius": 0.5,
                       "velocity": [speed, 0.0], "passive": True}]}
    return run(load_scene(doc)).metrics


def towards_disc(speed: float, gap: float):
    """A CBF-VO agent starting at ``speed`` straight at a static disc ``gap`` m away."""
    doc = {"name": "disc", "stop_at_goal": False, "duration": 8.0,
           "agents": [{"position": [0.0, 0.0], "goal": [12.0, 0.0], "radius": 0.5,
                       "velocity": [speed, 0.0]}],
           "obstacles": [{"position": [1.0 + gap, 0.0], "radius": 0.5}]}
    return run(load_scene(doc)).metrics


@pytest.mark.parametrize("speed, distance", [(1.5, 6.0), (1.9, 3.0), (3.0, 20.0)])
def test_passive_agent_starting_outside_the_braking_distance_is_avoided(speed, distance):
    assert _h_c0(distance, 1.0, speed) > 0
    m = head_on_passive(speed, distance)
    assert m["collisions"] == 0
    assert m["min_clearance"] > 0


# (2.0, 3.0), with h_c(0) = -0.1 m, is no longer hit since the discrete-time
# guard row (params.discrete_guard) spends the rest of the inflation margin:
# inside the line contact is possible, not certain.
@pytest.mark.parametrize("speed, distance", [(2.2, 3.0), (3.0, 3.0)])
def test_passive_agent_starting_inside_the_braking_distance_hits(speed, distance):
    assert _h_c0(distance, 1.0, speed) < 0
    m = head_on_passive(speed, distance)
    assert m["collisions"] >= 1
    # The audit shows it: the barrier was negative and QPs had no solution.
    assert m["min_h_c"] < 0 and m["negative_h_c_steps"] > 0 and m["qp_failures"] > 0


@pytest.mark.parametrize("speed, gap, safe", [(2.0, 3.0, True), (1.0, 1.0, True),
                                              (2.0, 1.9, False), (1.0, 0.3, False)])
def test_static_disc_on_both_sides_of_the_braking_distance(speed, gap, safe):
    h0 = _h_c0(1.0 + gap, 1.0, speed)
    assert (h0 > 0) == safe
    m = towards_disc(speed, gap)
    if safe:
        assert m["obstacle_collisions"] == 0 and m["min_obstacle_clearance"] > 0
    else:
        assert m["obstacle_collisions"] >= 1 and m["min_h_c"] < 0


def _h_c_min_from_trajectory(scene, traj) -> tuple[float, int]:
    """min h_c and negative steps over the states the controller saw (every state
    but the last), controlled agents vs every other agent and disc."""
    infl = 1.0 + scene.params.inflation
    P, V = traj["pos"][:-1], traj["vel"][:-1]                     # (T, N, 2)
    r = traj["radius"] * infl
    obs = np.array([o.position for o in scene.obstacles]).reshape(-1, 2)
    obs_r = np.array([o.radius for o in scene.obstacles]) * infl
    allP = np.concatenate([P, np.broadcast_to(obs, (len(P),) + obs.shape)], axis=1)
    allV = np.concatenate([V, np.zeros((len(P),) + obs.shape)], axis=1)
    allR = np.concatenate([r, obs_r])
    ctrl = np.nonzero(~traj["passive"])[0]
    p = allP[:, None, :, :] - P[:, ctrl, None, :]                 # (T, n_c, M, 2)
    v = allV[:, None, :, :] - V[:, ctrl, None, :]
    d = np.linalg.norm(p, axis=3)
    proj = np.einsum("tkmi,tkmi->tkm", v, p) / np.maximum(d, 1e-12)
    nu = np.minimum(proj, 0.0)
    h = d - (allR[None, None, :] + r[ctrl][None, :, None]) - nu ** 2 / (2 * scene.params.u_max)
    h[:, np.arange(len(ctrl)), ctrl] = np.inf                    # no self pairs
    per_step = h.min(axis=(1, 2))
    return float(per_step.min()), int(np.sum(per_step < 0))


@pytest.mark.parametrize("doc", [
    random_scene_document(4, 6, obstacles=2, duration=15.0),
    random_scene_document(9, 5, passive=2, passive_speed=(0.8, 1.2), duration=15.0),
])
def test_barrier_audit_matches_an_independent_recomputation(doc):
    scene = load_scene(doc)
    res = run(scene)
    h_min, neg = _h_c_min_from_trajectory(scene, res.trajectory)
    assert res.metrics["min_h_c"] == pytest.approx(h_min, abs=1e-9)
    assert res.metrics["negative_h_c_steps"] == neg

