"""The compiled whole step (mjcbf.controllers.cbfvo.whole) gives exactly what
the fused step gives: commands written to ``ctrl``, inputs, answers, row
blocks, statistics and PD memory, reading ``MjData`` itself or given the
loop's snapshot; and it steps aside where its scope ends."""

import dataclasses
from fractions import Fraction

import mujoco
import numpy as np
import pytest

from mjcbf import sim
from mjcbf.controllers import make_controller
from mjcbf.controllers.cbfvo import CbfVoController, kernel, whole
from mjcbf.fma import speed_offsets
from mjcbf.scenefile import load_scene
from mjcbf.world import World

from cbfvo_support import random_agents, set_state

TIMINGS = {"step_seconds", "solve_seconds", "setup_seconds"}
TIMING_KEYS = {"wall_time_s", "controller_time_us", "controller_setup_s", "qp_time_us",
               "compute_us_per_agent_step", "versions", "provenance", "wall_time"}


def _block(b):
    return (b.G.tobytes(), b.h.tobytes(), b.owner.tolist(), b.w.tobytes(), b.k, b.obj.tolist())


def _run(scene, use_whole, steps, monkeypatch, vmax=None, past_failure=None):
    """Per step: ``ctrl``, every GroupStep field, the PD memory; then the
    statistics and the number of whole steps taken. With ``past_failure = k``
    the run ends ``k`` steps after its first failed QP (at most ``steps``):
    where that step falls moves with the machine's rounding (195 on one Intel
    Xeon, 212 on one AMD EPYC for doorway_narrow), so no fixed count is used."""
    monkeypatch.setattr(CbfVoController, "use_whole", use_whole)
    world = World(scene)
    if vmax is not None:
        set_state(world, np.random.default_rng(1), vmax)
    ctrl = make_controller(scene.method, world)
    assert (ctrl._whole is not None) == use_whole
    taken = []
    original = kernel.step
    monkeypatch.setattr(kernel, "step", lambda *a: taken.append(a[0]) or original(*a))
    out = []
    veh = world.groups[0].vehicle
    end = steps
    for t in range(steps):
        if t >= end:
            break
        ctrl(world.model, world.data)
        if past_failure is not None and end == steps and ctrl.stats.qp_failures:
            end = min(steps, t + 1 + past_failure)
        out.append((world.data.ctrl.tobytes(), veh.pd_memory.tobytes(), [
            (g.index.tolist(), g.u_ref.tobytes(), g.u.tobytes(), g.answer.tolist(),
             *(_block(b) for b in (g.soft, g.hard, g.speed, g.inputs))) for g in ctrl.last]))
        mujoco.mj_step(world.model, world.data)
    stats = {k: v for k, v in dataclasses.asdict(ctrl.stats).items() if k not in TIMINGS}
    stats.update(closed_form=ctrl.closed_form_solves, pairs=ctrl.pairs_considered)
    return out, stats, sum(taken)   # (the whole mode's calls)


def _same(scene, steps, monkeypatch, vmax=None, past_failure=None):
    a, sa, na = _run(scene, False, steps, monkeypatch, vmax, past_failure)
    steps = len(a)
    b, sb, nb = _run(scene, True, steps, monkeypatch, vmax)
    assert na == 0 and nb == steps          # the switch works; every step whole
    assert sa == sb
    for t, (x, y) in enumerate(zip(a, b)):
        assert x == y, f"step {t} differs"
    return sb


@pytest.mark.parametrize("solver", ["piqp", "exact"])
def test_circle12_whole_equals_fused(solver, monkeypatch):
    """Through the first conflicts: PIQP's agents are left to Python (ctrl
    written by the controller), the exact solver's mostly are not."""
    scene = load_scene("scenes/circle12.toml", overrides=[f'params.qp_solver="{solver}"'])
    stats = _same(scene, 160, monkeypatch)
    assert stats["closed_form"] > 0
    assert (stats["exact_solves"] > 0) if solver == "exact" else (stats["qp_solves"] > 0)


@pytest.mark.parametrize("solver", ["piqp", "exact"])
def test_passive_agents_and_discs_whole_equals_fused(solver, monkeypatch):
    """Passive agents (a group not all controlled), disc obstacles, moving
    starts."""
    doc = {"name": "crowd", "timestep": 0.05, "duration": 5.0,
           "params": {"qp_solver": solver}, "agents": random_agents(14, 8.0, 2),
           "obstacles": [{"shape": "disc", "position": [4.0, 0.0], "radius": 0.4},
                         {"shape": "disc", "position": [0.0, -4.0], "radius": 0.6}]}
    for a in doc["agents"][::4]:
        a.update(passive=True, velocity=[0.3, -0.2], goal=a["position"])
    stats = _same(load_scene(doc), 40, monkeypatch, vmax=1.5)
    assert stats["qp_solves"] + stats["exact_solves"] > 0


@pytest.mark.parametrize("solver", ["piqp", "exact"])
@pytest.mark.parametrize("name, steps", [("doorway_narrow", 400), ("pillars", 120)])
def test_boxes_capsules_and_discs_whole_equals_fused(name, steps, solver, monkeypatch):
    """Closest points of boxes and capsules found in the kernel; doorway_narrow
    5 steps past its first failed QPs (the fallback, in Python)."""
    scene = load_scene(f"scenes/{name}.toml", overrides=[f'params.qp_solver="{solver}"'])
    stats = _same(scene, steps, monkeypatch,
                  past_failure=5 if name == "doorway_narrow" else None)
    assert stats["qp_failures"] > 0 if name == "doorway_narrow" else stats["closed_form"] > 0


def test_loop_snapshot_trajectories_equal(monkeypatch):
    """sim.run hands the controller its snapshot (the kernel does not read
    MjData): the same trajectory and metrics as the fused step."""
    scene = dataclasses.replace(load_scene("scenes/circle8.toml"), duration=12.0)
    runs = []
    for flag in (False, True):
        monkeypatch.setattr(CbfVoController, "use_whole", flag)
        res = sim.run(scene)
        taken = res.controller._whole is not None
        runs.append(([(k, v.tobytes()) for k, v in sorted(res.trajectory.items())],
                     {k: v for k, v in res.metrics.items() if k not in TIMING_KEYS}))
        assert taken == flag
    assert runs[0] == runs[1]


def test_scope_and_filters(monkeypatch):
    """Finite sensing, cars, two groups: no plan. A filter added after the
    start: the fused step takes over for that step, with the same result."""
    for name in ("circle100", "cars4", "hard/mixed_cars_discs"):
        world = World(load_scene(f"scenes/{name}.toml"))
        assert make_controller("cbfvo", world)._whole is None, name
    scene = load_scene("scenes/circle4.toml")
    results = []
    for flag in (False, True):
        monkeypatch.setattr(CbfVoController, "use_whole", flag)
        world = World(scene)
        ctrl = make_controller("cbfvo", world)
        for t in range(30):
            if t == 10:
                ctrl.reference_filters[0] = lambda X, goals, dt, U: 0.5 * U
            ctrl(world.model, world.data)
            if t == 10:
                assert not whole.applies(ctrl)
            mujoco.mj_step(world.model, world.data)
        results.append(world.data.qpos.tobytes())
        if flag:   # (a vehicle method replaced on the instance: the kernel would skip it)
            ctrl.reference_filters.clear()
            assert whole.applies(ctrl)
            world.groups[0].vehicle.write_ctrl = lambda *a: None
            assert not whole.applies(ctrl)
    assert results[0] == results[1]


def test_compute_alone_writes_no_ctrl():
    """Only Controller.act writes data.ctrl: compute called directly (a
    wrapper computing commands to filter them) leaves it as it was."""
    world = World(load_scene("scenes/circle4.toml"))
    ctrl = make_controller("cbfvo", world)
    assert ctrl._whole is not None
    world.data.ctrl[:] = 7.0
    U = ctrl.compute(world.data)[0]
    assert np.all(world.data.ctrl == 7.0) and not ctrl._ctrl_written
    ctrl.act(world.data)
    assert np.array_equal(world.data.ctrl.reshape(-1, 2), U)


def test_speed_offsets_round_the_dot_product_once():
    """h0 - fma(v1, n1, v0 n0): the exact value of v1 n1 + fl(v0 n0),
    rounded once (Fraction arithmetic), then subtracted from h0."""
    rng = np.random.default_rng(5)
    for scale in (1e-3, 1.0, 1e3):
        V = rng.normal(size=(7, 2)) * scale
        ang = rng.uniform(0, 2 * np.pi, 9)
        N = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        h0 = rng.random((7, 9))
        got = speed_offsets(h0, V, N)
        for n in range(7):
            for j in range(9):
                dot = float(Fraction(V[n, 1]) * Fraction(N[j, 1]) + Fraction(V[n, 0] * N[j, 0]))
                assert got[n, j] == h0[n, j] - dot


def test_whole_step_writes_the_steps_positions_and_velocities(monkeypatch):
    """The whole step's positions and velocities, written into its plan's
    buffer (kernel.Consts), are the state the step read: the agents', then
    the disc obstacles' (at rest); and the fused step makes its kernel
    constants once while the vehicle's arrays are frozen."""
    scene = load_scene("scenes/pillars.toml")   # disc obstacles, boxes and capsules
    world = World(scene)
    ctrl = make_controller(scene.method, world)
    assert ctrl._whole is not None and len(ctrl.obs_pos)
    n = world.n
    for _ in range(40):
        ctrl(world.model, world.data)
        snap = world.snapshot(world.data)
        P, V = ctrl._PV
        assert np.array_equal(P[:n], snap.P) and np.array_equal(V[:n], snap.V)
        assert np.array_equal(P[n:], ctrl.obs_pos) and not V[n:].any()
        mujoco.mj_step(world.model, world.data)
    monkeypatch.setattr(CbfVoController, "use_whole", False)
    world = World(scene)
    ctrl = make_controller(scene.method, world)
    made = set()
    for _ in range(5):
        ctrl(world.model, world.data)
        made.add(id(ctrl._args._step[0][1]))
        mujoco.mj_step(world.model, world.data)
    assert len(made) == 1
