"""The progress-based stall detector flags a chattering stall, which the
speed threshold misses, and not a slow steady approach."""

from __future__ import annotations

import numpy as np
import pytest

import mjcbf
from mjcbf.sim.metrics import deadlocked
from mjcbf.sim.stall import stall_report, stalls

DT = 0.05
T = np.arange(0.0, 30.0 + DT / 2, DT)
GOAL = np.array([[10.0, 0.0]])
TOL = np.array([0.5])


def _track(x: np.ndarray) -> np.ndarray:
    return np.stack([x, np.zeros_like(x)], axis=1)[:, None, :]


def test_a_chattering_stall_is_flagged_where_the_speed_rule_sees_none():
    # u = +-1 alternating: the speed alternates between 0 and 0.05 m/s (= u_max dt),
    # the position oscillates by 1.25 mm around x = 2.
    v = np.where(np.arange(len(T)) % 2 == 0, 0.05, 0.0)
    x = 2.0 + np.cumsum(np.where(np.arange(len(T)) % 2 == 0, 1, -1) * 0.05 * DT)
    pos, vel = _track(x), _track(v)
    mask, _ = deadlocked(T, vel, pos, GOAL, TOL)
    assert not mask.any()                      # the blind spot of the speed rule
    rep = stall_report(T, pos, GOAL, TOL, np.array([3]))
    assert rep["stalled_agents"] == 1 and rep["stalled_at_end"] == 1
    assert rep["stall_events"][0]["agent"] == 3
    assert abs(rep["stall_time"] - 10.0) < 1e-9


def test_a_slow_steady_approach_is_not_a_stall():
    x = 0.03 * T                               # 0.3 m per 10 s, never at the goal
    assert not stalls(T, _track(x), GOAL, TOL).any()


def test_an_agent_waiting_at_its_goal_is_not_stalled():
    x = np.minimum(T, 10.0)                    # arrives at t = 10 s and stays
    assert not stalls(T, _track(x), GOAL, TOL).any()


def test_a_run_behind_a_wall_reports_a_stall_and_a_deadlock():
    doc = {"name": "wall", "duration": 30.0,
           "agents": [{"position": [-2.0, 0.0], "goal": [2.0, 0.0]}],
           "obstacles": [{"shape": "box", "position": [0.0, 0.0], "size": [0.2, 6.0]}]}
    m = mjcbf.run(mjcbf.load_scene(doc)).metrics
    assert m["stalled_agents"] == 1 and m["stalled_at_end"] == 1
    assert m["outcome"] == "deadlock" and m["obstacle_collisions"] == 0
    ev = m["stall_events"][0]
    assert ev["agent"] == 0 and ev["distance_to_goal"] > 2.0 and ev["time"] >= 10.0


@pytest.mark.exact_symmetry
def test_a_slow_approach_behind_a_passive_agent_is_not_a_stall():
    """The speed rule calls this agent deadlocked (< 0.05 m/s for 5 s), but it
    keeps closing in on its goal at about 0.04 m/s."""
    doc = {"name": "blocked", "duration": 30.0,
           "agents": [{"position": [-3.0, 0.0], "goal": [3.0, 0.0]},
                      {"position": [3.0, 0.0], "goal": [3.0, 0.0], "passive": True}]}
    m = mjcbf.run(mjcbf.load_scene(doc)).metrics
    assert m["deadlock"] and m["stalled_agents"] == 0
