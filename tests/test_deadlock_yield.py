"""Parked agents yield to a blocked agent ([deadlock] yield_distance)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mjcbf.errors import MjcbfError
from mjcbf.scenefile import load_scene
from mjcbf.sim import run
from mjcbf.sim.deadlock_yield import _on_path


def _ring(yield_distance: float) -> dict:
    # Agent 0's goal is the centre of a ring of six agents parked at their
    # goals, 0.3 m apart: narrower than its diameter, so it cannot get in
    # unless one of them steps aside.
    agents = [{"position": [-5.0, 0.0], "goal": [0.0, 0.0], "radius": 0.5}]
    for k in range(6):
        p = [1.3 * math.cos(math.pi * k / 3), 1.3 * math.sin(math.pi * k / 3)]
        agents.append({"position": p, "goal": p, "radius": 0.5})
    # 90 s: the symmetric ring resolves at 27 s on one Intel Xeon and 61 s on
    # one AMD EPYC (rounding-level differences pick which neighbours yield).
    return {"name": "ring", "timestep": 0.05, "duration": 90.0, "agents": agents,
            "deadlock": {"enabled": True, "yield_distance": yield_distance}}


@pytest.mark.slow
def test_a_walled_in_goal_is_reached_only_when_parked_agents_yield():
    stuck = run(load_scene(_ring(0.0)))
    assert not stuck.metrics["success"]
    res = run(load_scene(_ring(3.0)))
    m, st = res.metrics, res.controller.stats
    assert m["success"] and m["collisions"] == 0
    # Only u_ref changed: every exact QP solved, no fallback, h_c >= 0.
    assert st.qp_failures == 0 and st.hard_row_violations == 0 and st.min_h_c >= 0.0
    f = res.controller.deadlock_filters[0]
    assert f.yields >= 1 and f.yield_steps > 0
    # Everyone is back at its own goal at the end.
    final = res.trajectory["pos"][-1]
    assert np.all(np.linalg.norm(final - res.trajectory["goal"], axis=1) <= 0.5)


def test_on_path_geometry():
    a = np.array([[0.0, 0.0], [0.0, 0.0]])
    b = np.array([[4.0, 0.0], [4.0, 0.0]])
    q = np.array([[1.0, -0.5], [2.0, 0.0]])
    lam, e, n = _on_path(a, b, q)
    np.testing.assert_allclose(lam, [0.25, 0.5])
    np.testing.assert_allclose(e, [0.5, 0.0])
    np.testing.assert_allclose(n, [[0.0, -1.0], [0.0, 1.0]])  # on the path: its left


def test_bad_yield_settings_are_one_line_errors():
    doc = _ring(-1.0)
    with pytest.raises(MjcbfError, match=r"deadlock\.yield_distance"):
        load_scene(doc)


def test_yielding_is_part_of_the_default_scheme():
    """``deadlock.enabled = true`` alone installs the yielding wrapper
    (``yield_distance`` 3 m by default); 0 installs the bare scheme."""
    from mjcbf.controllers import make_controller
    from mjcbf.sim.deadlock import install
    from mjcbf.sim.deadlock_yield import Yielding
    from mjcbf.tables.deadlock import DeadlockConfig
    from mjcbf.world import World

    assert DeadlockConfig().yield_distance == 3.0
    doc = {"name": "two", "agents": [{"position": [-3.0, 0.0], "goal": [3.0, 0.0]},
                                     {"position": [3.0, 0.0], "goal": [-3.0, 0.0]}]}
    for extra, wrapped in (({}, True), ({"yield_distance": 0.0}, False)):
        scene = load_scene({**doc, "deadlock": {"enabled": True, **extra}})
        (f,) = install(make_controller("cbfvo", World(scene)), scene)
        assert isinstance(f, Yielding) == wrapped


class _Bare:
    """A scheme filter that leaves u_ref alone (for the yielding wrapper)."""

    def __init__(self, vehicle, k):
        self.vehicle, self.controlled, self.triggers, self.active_steps = \
            vehicle, np.arange(k), 0, 0

    def __call__(self, X, goals, dt, U):
        return U


@pytest.mark.parametrize("moving", [False, True])
def test_two_blocked_agents_give_way_by_index_only_with_yield_moving(moving):
    """Agent 1 stands on agent 0's path and agent 0 on agent 1's, neither
    moving (both blocked): with ``yield_moving`` the higher index steps off
    the other's path from where it stands (its reference turns away from the
    path, agent 0's is untouched); without it nobody yields (neither is parked)."""
    from mjcbf.sim.deadlock_yield import Yielding
    from mjcbf.tables.deadlock import DeadlockConfig
    from mjcbf.world import World

    doc = {"name": "pair", "agents": [{"position": [0.0, 0.0], "goal": [4.0, 0.0]},
                                      {"position": [1.5, 0.1], "goal": [-3.0, 0.1]}]}
    world = World(load_scene(doc))
    veh = world.groups[0].vehicle
    cfg = DeadlockConfig(enabled=True, yield_moving=moving)
    f = Yielding(_Bare(veh, 2), np.full(2, 0.55), np.full(2, 0.1), cfg)
    X = np.array([[0.0, 0.0, 0.0, 0.0], [1.5, 0.1, 0.0, 0.0]])
    goals = np.array([[4.0, 0.0], [-3.0, 0.1]])
    U_ref = veh.reference(X, goals, 0.05)
    for _ in range(int(cfg.stall_time / 0.05) + 2):
        U = f(X, goals, 0.05, U_ref)
    if not moving:
        assert f.yields == 0 and np.array_equal(U, U_ref)
        return
    assert f.for_agent.tolist() == [-1, 0] and f.moving.tolist() == [False, True]
    assert f.yields == 1
    np.testing.assert_array_equal(U[0], U_ref[0])
    assert U[1, 1] > 0.0 and abs(U[1, 1]) > abs(U[1, 0])   # off the path, to its side (+y)


@pytest.mark.parametrize("room", [True, False])
def test_a_parked_agent_that_only_crowds_a_path_yields_only_where_there_is_room(room):
    """Agent 1 is parked 1.2 m beside blocked agent 0's path: its inflated
    disc does not touch the path (1.1 m of radii) but is within the 0.2 m
    margin, so it would step 0.1 m further off, to (2, 1.3). Agent 2 is
    parked there on that side. With ``yield_room`` (the default) agent 1
    stays while agent 2's disc overlaps that spot, and yields once agent 2
    has moved away; without it, it yields either way. A parked agent that
    truly blocks the path (agent 1 at 0.05 m from it) yields whatever stands
    beside it."""
    from mjcbf.sim.deadlock_yield import Yielding
    from mjcbf.tables.deadlock import DeadlockConfig
    from mjcbf.world import World

    doc = {"name": "trio", "agents": [{"position": [4.0 * k, 5.0], "goal": [4.0 * k, 5.0]}
                                      for k in range(3)]}
    world = World(load_scene(doc))   # (the vehicle only: the states are X below)
    veh = world.groups[0].vehicle
    assert DeadlockConfig().yield_room
    cfg = DeadlockConfig(enabled=True, yield_room=room)
    R = np.full(3, 0.55)

    def yields_after_stall(parked, third):
        f = Yielding(_Bare(veh, 3), R, np.full(3, 0.1), cfg)
        X = np.zeros((3, 4))
        X[:, :2] = [[0.0, 0.0], parked, third]
        G = np.array([[4.0, 0.0], parked, third])
        U_ref = veh.reference(X, G, 0.05)
        for _ in range(int(cfg.stall_time / 0.05) + 2):
            f(X, G, 0.05, U_ref)
        return f.for_agent.tolist()

    # Agent 2 at (2, 2.3): 1.0 m from (2, 1.3), inside the 1.1 m of radii;
    # itself 2.3 m from agent 0's path, off it.
    assert yields_after_stall([2.0, 1.2], [2.0, 2.3]) == \
        ([-1, -1, -1] if room else [-1, 0, -1])
    # At (2, 2.5) the spot is free.
    assert yields_after_stall([2.0, 1.2], [2.0, 2.5]) == [-1, 0, -1]
    # On the path: agent 1 must step 1.25 m to (2, 1.3), into agent 2; it does.
    assert yields_after_stall([2.0, 0.05], [2.0, 2.3]) == [-1, 0, -1]
