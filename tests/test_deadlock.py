"""The [deadlock] option: parsing, stall detection, seeded rotation of u_ref only."""

import numpy as np
import pytest

from mjcbf.controllers import make_controller
from mjcbf.sim.deadlock import DeadlockConfig, config_of, install
from mjcbf.errors import SceneError
from mjcbf.scenefile import load_scene
from mjcbf.world import World


def doc(**deadlock):
    d = {"name": "t", "agents": [{"position": [-3.0, 0.0], "goal": [3.0, 0.0]},
                                 {"position": [0.0, 3.0], "goal": [0.0, 3.0]}]}
    if deadlock:
        # (The scheme's own filter: yielding, on by default, would wrap it.)
        d["deadlock"] = {"yield_distance": 0.0, **deadlock}
    return d


def test_absent_table_is_disabled_and_install_wraps_nothing():
    scene = load_scene(doc())
    assert config_of(scene) == DeadlockConfig()
    world = World(scene)
    ref = world.groups[0].vehicle.reference
    ctrl = make_controller("cbfvo", world)
    assert install(ctrl, scene) == [] and ctrl.symmetry_breakers == []
    assert world.groups[0].vehicle.reference == ref


def test_table_defaults_and_errors():
    scene = load_scene(doc(enabled=True, angle=0.3))
    cfg = config_of(scene)
    assert cfg.enabled and cfg.angle == 0.3 and cfg.direction == "right"
    with pytest.raises(SceneError, match="deadlock.speed: unknown key"):
        load_scene(doc(enabled=True, speed=1.0))
    with pytest.raises(SceneError, match="deadlock.direction"):
        load_scene(doc(enabled=True, direction="up"))
    with pytest.raises(SceneError, match="deadlock.stall_time"):
        load_scene(doc(enabled=True, stall_time=0.0))


def rotation(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def test_stalled_agent_gets_rotated_reference_and_agent_at_goal_does_not():
    scene = load_scene(doc(enabled=True, stall_time=0.5, hold_time=1.0, angle=0.4, jitter=0.0))
    world = World(scene)
    ctrl = make_controller("cbfvo", world)
    (brk,) = install(ctrl, scene)
    veh = world.groups[0].vehicle
    X = veh.read_state(world.data)            # both agents at rest
    goals = world.goal
    dt = scene.timestep
    base = veh.reference
    assert ctrl.reference_filters[0] is brk
    outs = [ctrl.reference(0, X, goals, dt) for _ in range(int(0.5 / dt) + 1)]
    raw = base(X, goals, dt)
    assert brk.triggers == 1                  # agent 0 only: agent 1 sits on its goal
    assert np.allclose(outs[0], raw)          # not yet stalled long enough
    assert np.allclose(outs[-1][0], rotation(-0.4) @ raw[0])   # "right" = clockwise
    assert np.allclose(outs[-1][1], raw[1])
    # The rotation ends after hold_time; the next trigger turns the other way.
    for _ in range(int(1.0 / dt) + int(0.5 / dt) + 2):
        out = ctrl.reference(0, X, goals, dt)
    assert brk.triggers == 2
    assert np.allclose(out[0], rotation(0.4) @ base(X, goals, dt)[0])


def test_random_direction_is_seeded():
    def thetas(seed):
        scene = load_scene(doc(enabled=True, direction="random"), seed=seed)
        world = World(scene)
        return install(make_controller("cbfvo", world), scene)[0].theta

    assert np.array_equal(thetas(3), thetas(3))
    assert not np.array_equal(thetas(3), thetas(4))
