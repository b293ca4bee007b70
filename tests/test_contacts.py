"""Contact counting on hand-made scenes, from MuJoCo contacts on true geometry."""

import pytest

from mjcbf import load_scene, run


def passive_pair(offset_y, speed=1.0, duration=4.0, dt=0.01):
    return load_scene({
        "name": "pair", "timestep": dt, "duration": duration, "stop_at_goal": False,
        "agents": [
            {"position": [-2.0, 0.0], "goal": [2.0, 0.0], "radius": 0.5,
             "velocity": [speed, 0.0], "passive": True},
            {"position": [2.0, offset_y], "goal": [-2.0, offset_y], "radius": 0.5,
             "velocity": [-speed, 0.0], "passive": True},
        ],
    })


def test_colliding_pair_counts_one_onset_event():
    res = run(passive_pair(0.0))
    m = res.metrics
    assert m["collisions"] == 1
    assert m["obstacle_collisions"] == 0
    assert m["min_clearance"] < 0
    # The contact lasted several steps but is one event, at about t = 1.5 s.
    assert res.trajectory["contact"].sum() > 2
    t_event = m["contact_events"][0][0]
    assert t_event == pytest.approx(1.5, abs=0.02)


def test_pair_passing_at_one_centimetre_has_no_contact():
    res = run(passive_pair(1.01))
    m = res.metrics
    assert m["collisions"] == 0
    assert m["min_clearance"] == pytest.approx(0.01, abs=2e-4)
    assert not res.trajectory["contact"].any()


def test_agent_obstacle_contact_is_counted_separately():
    scene = load_scene({
        "name": "wall", "timestep": 0.01, "duration": 3.0, "stop_at_goal": False,
        "agents": [{"position": [-2.0, 0.0], "goal": [2.0, 0.0], "radius": 0.5,
                    "velocity": [1.0, 0.0], "passive": True}],
        "obstacles": [{"position": [0.0, 0.0], "radius": 0.5}],
    })
    m = run(scene).metrics
    assert m["collisions"] == 0
    assert m["obstacle_collisions"] == 1
    assert m["min_obstacle_clearance"] < 0


def test_separate_contacts_count_again():
    """Two passive agents that meet twice (a third bounces one back) count twice; here
    simply: two disjoint pairs colliding count two events."""
    scene = load_scene({
        "name": "two_pairs", "timestep": 0.01, "duration": 3.0, "stop_at_goal": False,
        "agents": [
            {"position": [-2.0, 0.0], "goal": [0, 0], "velocity": [1.0, 0.0], "passive": True},
            {"position": [2.0, 0.0], "goal": [0, 0], "velocity": [-1.0, 0.0], "passive": True},
            {"position": [-2.0, 5.0], "goal": [0, 5], "velocity": [1.0, 0.0], "passive": True},
            {"position": [2.0, 5.0], "goal": [0, 5], "velocity": [-1.0, 0.0], "passive": True},
        ],
    })
    assert run(scene).metrics["collisions"] == 2


def test_contact_monitor_ignores_the_floor_and_goal_markers():
    # A single agent resting on its goal for a while: the floor and the goal site
    # must never produce contacts.
    scene = load_scene({
        "name": "alone", "timestep": 0.05, "duration": 2.0, "stop_at_goal": False,
        "agents": [{"position": [0.0, 0.0], "goal": [0.0, 0.0], "radius": 0.5}],
    })
    res = run(scene)
    assert res.metrics["collisions"] == 0 and res.metrics["obstacle_collisions"] == 0
    assert res.world.data.ncon == 0


def test_the_final_state_is_checked_for_contacts_too():
    """mj_step finds the contacts of the state it starts from, so a contact
    that begins in the last step is only seen by the final check."""
    # Two passive discs closing at 2 m/s: centre distance 2.2 - 2 t, contact
    # (distance < 1.0) first in the state at t = 0.65 s, the run's last.
    scene = load_scene({
        "name": "last", "duration": 0.65, "timestep": 0.05,
        "agents": [{"position": [-1.1, 0.0], "goal": [-1.1, 0.0], "velocity": [1.0, 0.0],
                    "passive": True},
                   {"position": [1.1, 0.0], "goal": [1.1, 0.0], "velocity": [-1.0, 0.0],
                    "passive": True}]})
    res = run(scene)
    assert res.metrics["collisions"] == 1
    assert res.metrics["contact_events"][0][0] == pytest.approx(0.65)
    assert res.trajectory["contact"][-1].all() and not res.trajectory["contact"][-2].any()
    assert res.metrics["min_clearance"] < 0.0
