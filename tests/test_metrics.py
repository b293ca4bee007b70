"""Extra run metrics: jerk, deadlock, path ratio, compute time."""

from pathlib import Path

import numpy as np
import pytest

from mjcbf.sim.metrics import deadlocked, jerk
from mjcbf.scenefile import load_scene
from mjcbf.sim import run

SCENES = Path(__file__).resolve().parents[1] / "scenes"


def test_jerk_hand_computed_skips_initial_record():
    t = np.array([0.0, 0.1, 0.2, 0.3])
    # Record 0 is the zero ctrl before any step (never applied): a jump from it
    # must not count. Agent 0 ramps by 0.1 per 0.1 s in x: jerk 1 m/s^3.
    ctrl = np.array([[0.0, 0.0, 0.0, 0.0],
                     [5.0, 0.0, 1.0, 1.0],
                     [5.1, 0.0, 1.0, 1.0],
                     [5.2, 0.0, 1.0, 1.3]])
    j2 = jerk(t, ctrl, [np.array([0, 1]), np.array([2, 3])])
    assert j2.shape == (2, 2)
    assert np.allclose(j2[:, 0], 1.0)
    assert np.allclose(j2[:, 1], [0.0, 9.0])


def test_deadlock_needs_five_seconds_outside_goal():
    t = np.arange(0, 10.01, 0.5)
    T = len(t)
    pos = np.zeros((T, 2, 2))
    vel = np.zeros((T, 2, 2))
    goal = np.array([[10.0, 0.0], [0.0, 0.0]])          # agent 1 sits on its goal
    tol = np.array([0.5, 0.5])
    vel[:, 0, 0] = 1.0
    vel[4:15, 0, 0] = 0.01                              # stopped from t=2 to t=7 (5 s)
    mask, first = deadlocked(t, vel, pos, goal, tol)
    assert mask.tolist() == [True, False]
    assert first == pytest.approx(7.0)
    vel[4:13, 0, 0] = 0.01
    vel[13:, 0, 0] = 1.0                                # only 4 s stopped
    mask, first = deadlocked(t, vel, pos, goal, tol)
    assert not mask.any() and first is None


def test_run_metrics_include_extra_keys():
    m = run(load_scene(SCENES / "circle2.toml", method="cbfvo")).metrics
    for key in ("jerk_ms", "jerk_rms_max", "path_length_ratio_max", "deadlock",
                "deadlock_agents", "deadlock_time", "compute_us_per_agent_step"):
        assert key in m
    assert m["success"] and not m["deadlock"]
    assert m["jerk_ms"] > 0 and m["compute_us_per_agent_step"] > 0
    # The run ends at the goal tolerance (0.5 m before the goal): ratio ~ 9.5/10.
    assert 0.9 < m["path_length_ratio_max"] < 1.1


def test_orca_deadlock_detected_at_4_agents():
    pytest.importorskip("pyrvo", reason="pyrvo (extra 'peers') not installed")
    m = run(load_scene(SCENES / "circle4.toml", method="orca", overrides=["duration=20"])).metrics
    # Reference notes, section 6: ORCA stops in a ring at N = 4.
    assert m["deadlock"] and not m["success"]


def test_runs_with_only_passive_agents_have_metrics():
    from mjcbf import load_scene, run

    scene = load_scene({
        "name": "all_passive", "timestep": 0.05, "duration": 1.0, "stop_at_goal": False,
        "agents": [{"position": [0.0, 0.0], "goal": [1.0, 0.0], "velocity": [0.5, 0.0],
                    "passive": True}],
    })
    m = run(scene).metrics
    assert m["controlled_agents"] == 0 and m["steps"] == 20
