"""``floor_contacts``: a sphere agent flying into the floor is counted (it
never collides with the floor in MuJoCo), a quadrotor resting on it at the
start is not, and planar runs have ``None`` with every other metric as it was."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import mjcbf
from mjcbf.sim.contacts import ContactMonitor
from mjcbf.world import World


def _dive(goal_z: float, duration: float = 4.0):
    """One sphere agent (r = 0.5 m) from z = 1.5 m to ``goal_z``, one at rest far off."""
    return mjcbf.load_scene({
        "name": "dive", "dynamics": "double_integrator_3d", "timestep": 0.05,
        "duration": duration, "stop_at_goal": False,
        "agents": [{"position": [0.0, 0.0, 1.5], "goal": [0.0, 0.0, goal_z], "radius": 0.5},
                   {"position": [6.0, 0.0, 3.0], "goal": [6.0, 0.0, 3.0], "radius": 0.5}]})


def test_a_sphere_flying_into_the_floor_is_counted_once():
    res = mjcbf.run(_dive(-2.0))
    m = res.metrics
    assert res.trajectory["pos"][:, 0, 2].min() < 0.5      # it went through the floor plane
    assert m["floor_contacts"] == 1                         # one onset: it stays below
    assert m["collisions"] == 0 and m["obstacle_collisions"] == 0
    assert not res.trajectory["contact"].any()             # not an agent contact


def test_a_sphere_that_stays_above_the_floor_has_none():
    res = mjcbf.run(_dive(1.0))
    assert res.trajectory["pos"][:, 0, 2].min() > 0.5 and res.metrics["floor_contacts"] == 0


def test_monitor_counts_each_onset_and_not_the_initial_rest():
    world = World(_dive(-2.0))
    model, data = world.model, world.data
    mon = ContactMonitor(model, world.agent_geoms, world.obstacle_geoms, dim=3)
    qz = world.groups[0].vehicle.q[0, 2]
    heights = [0.4, 0.6, 0.3, 0.2, 0.7, 0.5]    # r = 0.5: touching at 0.4, 0.3, 0.2, 0.5
    for z in heights:
        data.qpos[qz] = z
        mujoco.mj_forward(model, data)
        mon.update(data)
    # The first state touches (at rest there, not an onset); then 0.3 and 0.5 are onsets.
    assert mon.report.floor_contacts == 2
    assert mon.floor_distance(data)[0] == pytest.approx(0.0, abs=1e-12)


def test_quadrotors_resting_at_the_start_are_not_floor_contacts():
    scene = mjcbf.load_scene({"name": "q", "dynamics": "quadrotor", "timestep": 0.01,
                              "duration": 1.5, "formation": {"kind": "quad", "agents": 2,
                                                              "radius": 1.0}})
    res = mjcbf.run(scene)
    assert res.trajectory["pos"][0, :, 2] == pytest.approx(0.02)   # on the floor at t = 0
    assert res.metrics["floor_contacts"] == 0
    assert res.metrics["quadrotor"]["crashes"] == 0
    # Its box geometry is measured through mj_geomDistance (0 when resting).
    world = World(scene)
    mon = ContactMonitor(world.model, world.agent_geoms, world.obstacle_geoms, dim=3)
    assert np.allclose(mon.floor_distance(world.data), 0.0, atol=1e-9)


def test_planar_runs_have_none_and_no_floor_logic():
    scene = mjcbf.load_scene({"name": "c", "timestep": 0.05, "duration": 1.0,
                              "formation": {"kind": "circle", "agents": 3, "radius": 3.0}})
    res = mjcbf.run(scene)
    assert res.metrics["floor_contacts"] is None
    world = World(scene)
    assert ContactMonitor(world.model, world.agent_geoms, world.obstacle_geoms).floor == -1
