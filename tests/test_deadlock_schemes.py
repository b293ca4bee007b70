"""Deadlock-resolution schemes (mjcbf.sim.deadlock*): each changes only u_ref
(the step's hard rows are the same rows and the applied input satisfies
them), the progress trigger fires on a hand-made stall and not on a steady
slow approach, the right-hand rule's temporary goal lies to the right, the
scheme registry, and the [deadlock] table's one-line errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mjcbf.controllers import make_controller
from mjcbf.controllers.cbfvo import ROW_TOL
from mjcbf.errors import MjcbfError, SceneError
from mjcbf.scenefile import load_scene
from mjcbf.sim.deadlock import SCHEMES, SymmetryBreaker, config_of, install
from mjcbf.sim.deadlock_common import StallTrigger
from mjcbf.sim.deadlock_right_hand import RightHandRule
from mjcbf.sim.stall import stalls
from mjcbf.tables.deadlock import DeadlockConfig
from mjcbf.world import World

DT = 0.05


def head_on(**deadlock) -> dict:
    """Two agents 2 m apart closing at 1.2 m/s, each with its goal behind
    the other (their braking rows can bind), and a disc obstacle near their
    path."""
    return {"name": "head_on", "timestep": DT, "duration": 10.0,
            "agents": [{"position": [-1.0, 0.0], "goal": [4.0, 0.0], "velocity": [0.6, 0.0]},
                       {"position": [1.0, 0.0], "goal": [-4.0, 0.0], "velocity": [-0.6, 0.0]}],
            "obstacles": [{"shape": "disc", "position": [0.0, 1.0], "radius": 0.3}],
            "deadlock": {"enabled": True, "yield_distance": 0.0, **deadlock}}


def fire(f, world, steps: int) -> None:
    """Feed the filter ``steps`` control steps of the agents frozen at rest (a
    stall); the scheme stays on for the next step."""
    veh = world.groups[0].vehicle
    X = veh.read_state(world.data).copy()
    X[:, 2:4] = 0.0
    for _ in range(steps):
        f(X, world.goal, DT, veh.reference(X, world.goal, DT))


def blocks(step):
    return [(b.G.copy(), b.h.copy(), b.owner.copy()) for b in (step.hard, step.speed, step.inputs)]


SCHEME_CASES = [("symmetry", "speed"), ("symmetry", "progress"), ("right_hand", "progress"),
                ("right_hand", "speed")]


@pytest.mark.parametrize("scheme,trigger", SCHEME_CASES)
def test_a_scheme_changes_u_ref_only_and_the_input_keeps_every_hard_row(scheme, trigger):
    scene = load_scene(head_on(scheme=scheme, trigger=trigger, stall_time=0.5))
    world = World(scene)
    ctrl = make_controller("cbfvo", world)
    (f,) = install(ctrl, scene)
    assert ctrl.reference_filters[0] is f and ctrl.deadlock_filters == [f]
    del ctrl.reference_filters[0]
    fire(f, world, int(0.5 / DT) + 2)
    assert f.triggers == 2                       # both agents stalled, fired once each
    ctrl.compute(world.data)
    plain = ctrl.last[0]
    ctrl.reference_filters[0] = f
    ctrl.compute(world.data)
    filtered = ctrl.last[0]
    assert f.active_steps >= 2
    # The reference changed for both agents ...
    assert np.all(np.linalg.norm(filtered.u_ref - plain.u_ref, axis=1) > 1e-3)
    # ... and not a single row did: braking, guard, disc-obstacle, speed, input rows.
    assert len(plain.hard) > 0
    for (G0, h0, o0), (G1, h1, o1) in zip(blocks(plain), blocks(filtered)):
        assert np.array_equal(G0, G1) and np.array_equal(h0, h1) and np.array_equal(o0, o1)
    # The applied inputs satisfy every hard row of the step.
    for block in (filtered.hard, filtered.speed, filtered.inputs):
        viol, hmax = block.violation(filtered.u)
        assert np.all(viol <= ROW_TOL * (1.0 + hmax))
    assert ctrl.stats.hard_row_violations == 0


def test_symmetric_crossing_is_resolved_with_no_contact():
    """The right-hand rule turns the exactly symmetric 2 m/s crossing (a
    standoff that creeps otherwise) into passing on the right."""
    from mjcbf.sim import run

    doc = head_on(scheme="right_hand", trigger="progress")
    doc["agents"] = [{"position": [-6.0 * c, -6.0 * s], "goal": [6.0 * c, 6.0 * s],
                      "velocity": [2.0 * c, 2.0 * s]}
                     for c, s in ((1, 0), (-1, 0), (0, 1), (0, -1))]
    doc["obstacles"] = []
    doc["duration"] = 40.0
    res = run(load_scene(doc))
    m = res.metrics
    assert m["success"] and m["collisions"] == 0 and m["hard_row_violations"] == 0
    assert res.controller.deadlock_filters[0].triggers >= 1


def config(**kw) -> DeadlockConfig:
    return DeadlockConfig(enabled=True, **kw)


def drive(trigger: StallTrigger, x: np.ndarray, y: np.ndarray, goal=(10.0, 0.0), tol=0.5):
    """Feed one agent's track (T,) to a trigger; the steps at which it fires."""
    fired = []
    p = np.stack([x, y], axis=1)
    v = np.gradient(p, DT, axis=0)
    for k in range(len(x)):
        dist = np.linalg.norm(np.asarray(goal) - p[k])[None]
        if trigger.update(np.arange(1), np.linalg.norm(v[k])[None], dist,
                          dist > tol, DT)[0]:
            fired.append(k)
            trigger.reset(np.arange(1))
    return fired


T = np.arange(0.0, 20.0, DT)
CHATTER = 2.0 + np.cumsum(np.where(np.arange(len(T)) % 2 == 0, 1, -1) * 0.05 * DT)
SLIDE = 0.8 * np.sin(0.4 * T)                    # along a wall, up to 0.32 m/s, no progress


def test_progress_trigger_fires_on_stalls_and_not_on_a_steady_slow_approach():
    cfg = config(trigger="progress", stall_time=2.0, stall_progress=0.1)
    zeros = np.zeros_like(T)
    # Chattering in place (|v| = u_max dt every other step): fires every window.
    assert drive(StallTrigger(1, cfg), CHATTER, zeros)[:2] == [40, 80]
    # Sliding to and fro beside a wall faster than stall_speed, going nowhere.
    assert len(drive(StallTrigger(1, cfg), zeros + 2.0, SLIDE)) >= 5
    # A steady approach at 0.08 m/s (0.16 m per window): never.
    assert drive(StallTrigger(1, cfg), 0.08 * T, zeros) == []
    # The speed rule gets both the slide and the slow approach wrong.
    spd = config(trigger="speed", stall_time=2.0, stall_speed=0.1)
    assert drive(StallTrigger(1, spd), zeros + 2.0, SLIDE) == []
    assert drive(StallTrigger(1, spd), 0.08 * T, zeros) != []


def test_progress_trigger_is_the_stall_rule_of_the_metric_online():
    cfg = config(trigger="progress", stall_time=3.0, stall_progress=0.2)
    # Moving, pausing, creeping (0.05 m/s: 0.15 m per window), moving, waiting.
    speed = np.select([T < 3, T < 8, T < 12, T < 14], [0.3, 0.0, 0.05, 0.3], 0.0)
    x = np.cumsum(speed) * DT
    pos = np.stack([x, np.zeros_like(x)], axis=1)[:, None, :]
    flags = stalls(T, pos, np.array([[10.0, 0.0]]), np.array([0.5]), window=3.0,
                   min_progress=0.2)[:, 0]
    trig = StallTrigger(1, cfg)
    online = [bool(trig.update(np.arange(1), np.zeros(1),
                               np.array([10.0 - x[k]]), np.array([True]), DT)[0])
              for k in range(len(T))]
    assert flags.any() and not flags.all()
    assert np.array_equal(np.array(online), flags)


def _one_agent_rule(**kw):
    scene = load_scene({"name": "one", "timestep": DT,
                        "agents": [{"position": [0.0, 0.0], "goal": [10.0, 0.0]}],
                        "deadlock": {"enabled": True, "scheme": "right_hand",
                                     "yield_distance": 0.0, **kw}})
    world = World(scene)
    ctrl = make_controller("cbfvo", world)
    (rule,) = install(ctrl, scene)
    return world, rule


def _state(x: float, y: float, vx: float = 0.0, vy: float = 0.0) -> np.ndarray:
    return np.array([[x, y, vx, vy]])


def test_right_hand_rule_fires_on_a_hand_made_stall_and_steers_right():
    world, rule = _one_agent_rule(trigger="progress", stall_time=2.0, waypoint_distance=1.5)
    assert isinstance(rule, RightHandRule)
    veh = world.groups[0].vehicle
    goals = np.array([[10.0, 0.0]])
    outs = []
    for k, x in enumerate(CHATTER[:60]):
        X = _state(x, 0.0, 0.05 if k % 2 == 0 else 0.0)
        U = veh.reference(X, goals, DT)
        outs.append((U, rule(X, goals, DT, U)))
    assert rule.triggers == 1 and rule.active[0]
    w = rule.waypoint[0]
    # 1.5 m away, straight to the right of the goal direction (+x): -y.
    assert abs(np.linalg.norm(w - [CHATTER[40], 0.0]) - 1.5) < 1e-9 and w[1] < -1.49
    assert all(np.array_equal(a, b) for a, b in outs[:40])
    U, out = outs[-1]
    assert out[0, 1] < -0.1 and U[0, 1] == 0.0   # the reference now pulls to the right


def test_right_hand_rule_ignores_a_steady_slow_approach():
    world, rule = _one_agent_rule(trigger="progress")
    veh = world.groups[0].vehicle
    goals = np.array([[10.0, 0.0]])
    for t in T:
        X = _state(0.08 * t, 0.0, 0.08)
        U = veh.reference(X, goals, DT)
        assert np.array_equal(rule(X, goals, DT, U), U)
    assert rule.triggers == 0


def test_temporary_goal_ends_when_reached_and_the_vehicle_memory_is_kept():
    world, rule = _one_agent_rule(trigger="progress", stall_time=1.0, waypoint_distance=1.0)
    veh = world.groups[0].vehicle
    twin = World(world.scene).groups[0].vehicle      # the same law, never filtered
    goals = np.array([[10.0, 0.0]])
    for k in range(30):
        X = _state(0.001 * (k % 2), 0.0)
        U = veh.reference(X, goals, DT)
        # The vehicle's own law (its PD memory) is untouched by the rule's copy.
        assert np.array_equal(U, twin.reference(X, goals, DT))
        rule(X, goals, DT, U)
    assert rule.active[0]
    X = _state(0.0, 0.0)
    X = np.array([[*rule.waypoint[0], 0.0, 0.0]])     # the agent got there
    U = veh.reference(X, goals, DT)
    assert np.array_equal(rule(X, goals, DT, U), U) and not rule.active[0]


@pytest.mark.exact_symmetry
def test_symmetry_breaker_turns_a_cars_goal_not_its_input_pair():
    """(tan phi, a) is no vector to rotate: a car's goal direction is turned."""
    scene = load_scene({"name": "car", "dynamics": "bicycle", "timestep": DT,
                        "agents": [{"position": [0.0, 0.0], "goal": [10.0, 0.0]}],
                        "deadlock": {"enabled": True, "stall_time": 0.5, "jitter": 0.0,
                                     "angle": 0.5, "yield_distance": 0.0}})
    world = World(scene)
    ctrl = make_controller("cbfvo", world)
    (brk,) = install(ctrl, scene)
    assert isinstance(brk, SymmetryBreaker)
    veh = world.groups[0].vehicle
    X = veh.read_state(world.data)                      # at rest, facing the goal
    for _ in range(int(0.5 / DT) + 2):
        U = veh.reference(X, world.goal, DT)
        out = brk(X, world.goal, DT, U)
    assert brk.triggers == 1
    assert U[0, 0] == 0.0 and out[0, 0] < 0.0           # steers right ...
    assert out[0, 1] == pytest.approx(U[0, 1])          # ... same speed law (same distance)


def test_registry_and_plugins():
    assert {"symmetry", "right_hand"} <= set(SCHEMES.names())
    made = []

    class Toy(SymmetryBreaker):
        pass

    def factory(world, group, cfg, rng):
        made.append(group)
        return Toy.for_group(world, group, cfg, rng)

    SCHEMES.register("toy", factory)
    try:
        scene = load_scene(head_on(scheme="toy"))
        ctrl = make_controller("cbfvo", World(scene))
        (f,) = install(ctrl, scene)
        assert isinstance(f, Toy) and made == [0]
    finally:
        SCHEMES.unregister("toy")


def test_enabled_alone_turns_the_default_scheme_on_in_any_scene():
    doc = {"name": "t", "agents": [{"position": [0.0, 0.0], "goal": [3.0, 0.0]}]}
    cfg = config_of(load_scene(doc, overrides=["deadlock.enabled=true"]))
    assert cfg.enabled and cfg.scheme == "symmetry"
    cfg = config_of(load_scene(doc, overrides=["deadlock.enabled=true",
                                               "deadlock.scheme=right_hand",
                                               "deadlock.trigger=progress"]))
    assert (cfg.scheme, cfg.trigger) == ("right_hand", "progress")


@pytest.mark.parametrize("key,value,message", [
    ("trigger", "time", "deadlock.trigger: unknown value 'time' (valid: progress, speed)"),
    ("scheme", "Right Hand", "deadlock.scheme: must be a scheme name"),
    ("scheme", 3, "deadlock.scheme: must be a string"),
    ("stall_progress", 0.0, "deadlock.stall_progress: must be > 0"),
    ("waypoint_distance", -1.0, "deadlock.waypoint_distance: must be > 0"),
    ("waypoint_angle", 4.0, "deadlock.waypoint_angle: must be <= 3.14159"),
    ("waypoint_timeout", 0.0, "deadlock.waypoint_timeout: must be > 0"),
])
def test_bad_values_are_one_line_errors_naming_the_field(key, value, message):
    with pytest.raises(SceneError) as err:
        load_scene(head_on(**{key: value}))
    assert message in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("enabled", [True, False])
def test_an_unknown_scheme_is_a_one_line_error_when_installed(enabled):
    scene = load_scene(head_on(scheme="roundabout", enabled=enabled))
    ctrl = make_controller("cbfvo", World(scene))
    with pytest.raises(MjcbfError) as err:
        install(ctrl, scene)
    assert str(err.value) == (f"{scene.source}: deadlock.scheme: unknown deadlock scheme "
                              "'roundabout' (valid: right_hand, symmetry)")


def test_new_fields_round_trip():
    cfg = config_of(load_scene(head_on(scheme="right_hand", trigger="progress",
                                       waypoint_angle=math.pi / 3)))
    again = load_scene({**head_on(), "deadlock": cfg.to_document()})
    assert config_of(again) == cfg
