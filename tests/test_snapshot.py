"""One state snapshot per step, shared by the controller, recorder and hooks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import mjcbf
from mjcbf.scenefile import load_scene
from mjcbf.sim import run
from mjcbf.world import World


def _counting(world: World) -> list[int]:
    reads = [0]
    for g in world.groups:
        inner = g.vehicle.read_state

        def read_state(data, inner=inner):
            reads[0] += 1
            return inner(data)
        g.vehicle.read_state = read_state
    return reads


def test_the_loop_reads_the_state_once_per_step():
    scene = load_scene("scenes/circle4.toml", overrides=["duration=2.0"])
    world = World(scene)
    reads = _counting(world)
    seen = []
    res = run(scene, world=world, on_step=lambda w, d, k, s: seen.append(s))
    steps = res.metrics["steps"]
    assert steps == len(seen) > 10
    # One read per step, one of the start state and one at the controller's
    # setup (its input polygon): the controller and the hook get the loop's
    # snapshot (one group: one read_state per snapshot).
    assert reads[0] == steps + 2
    assert all(s.time == pytest.approx((k + 1) * scene.timestep) for k, s in enumerate(seen))
    np.testing.assert_array_equal(seen[-1].P, res.trajectory["pos"][-1])


def test_the_callback_path_reads_for_itself_and_gives_the_same_run():
    scene = load_scene("scenes/circle4.toml", overrides=["duration=2.0"])
    a = run(scene).trajectory
    world = World(scene)
    reads = _counting(world)
    b = run(scene, world=world, use_callback=True)
    assert reads[0] > b.metrics["steps"] + 1
    for key in ("pos", "vel", "ctrl"):
        np.testing.assert_array_equal(a[key], b.trajectory[key])


def test_no_consumer_writes_into_a_snapshot():
    # Every step's snapshot, kept, still equals a copy taken when it was made:
    # the recorder, the hook and the next control step only read it.
    scene = load_scene("scenes/circle4.toml", overrides=["duration=2.0"])
    kept = []
    run(scene, on_step=lambda w, d, k, s: kept.append(
        (s, s.P.copy(), s.V.copy(), [x.copy() for x in s.states])))
    assert len(kept) > 10
    for snap, P, V, states in kept:
        np.testing.assert_array_equal(snap.P, P)
        np.testing.assert_array_equal(snap.V, V)
        for x, y in zip(snap.states, states):
            np.testing.assert_array_equal(x, y)
    assert isinstance(kept[0][0], mjcbf.state.Snapshot)


def test_a_three_argument_hook_is_still_called():
    scene = load_scene("scenes/circle4.toml", overrides=["duration=0.5"])
    steps = []
    res = run(scene, on_step=lambda world, data, step: steps.append(step))
    assert steps == list(range(1, res.metrics["steps"] + 1))


@pytest.mark.parametrize("name", ["circle4", "cars4"])
def test_a_world_run_twice_starts_from_the_scene_each_time(name):
    """``run(scene, world=w)`` a second time is ``run(scene)``: the world is
    reset and the vehicles forget the last run's reference-law memory."""
    scene = load_scene(f"scenes/{name}.toml", overrides=["duration=2.0"])
    fresh = run(scene).trajectory
    world = World(scene)
    for _ in range(2):
        again = run(scene, world=world).trajectory
        for key in ("pos", "vel", "ctrl"):
            np.testing.assert_array_equal(fresh[key], again[key])


def test_run_refuses_a_world_of_another_scene_and_a_path():
    from mjcbf.errors import MjcbfError

    scene = load_scene("scenes/circle4.toml", overrides=["duration=1.0"])
    with pytest.raises(MjcbfError, match="world: has 12 agents, the scene 'circle4' 4"):
        run(scene, world=World(load_scene("scenes/circle12.toml")))
    with pytest.raises(MjcbfError, match=r"scene: expected an mjcbf.Scene, got str \(load it"):
        run("scenes/circle4.toml")
    with pytest.raises(MjcbfError, match="scene: expected an mjcbf.Scene, got PosixPath"):
        World(Path("scenes/circle4.toml"))
