"""Compiled stretches of steps (mjcbf.sim.stretch): the run loop's results to
the bit, with the steps left to Python, the goal inside a stretch, a MuJoCo
warning and an interruption; and only where the run allows them."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest

from mjcbf.scenefile import load_scene
from mjcbf.sim import contacts, stretch
from mjcbf.sim.loop import run

pytestmark = pytest.mark.skipif(stretch._functions() is None,
                                reason="compiled stretches need Linux")

TIMING = {"controller_time_us", "controller_setup_s", "qp_time_us", "wall_time_s",
          "compute_us_per_agent_step", "stretch_steps"}


def _exact(name: str, duration: float | None = None):
    scene = load_scene(f"scenes/{name}.toml", overrides=['params.qp_solver="exact"'])
    return scene if duration is None else dataclasses.replace(scene, duration=duration)


def assert_same_run(a, b) -> None:
    """Two runs of a scene with the same trajectory, metrics (but timings),
    controller statistics and final state, to the bit."""
    assert a.trajectory.keys() == b.trajectory.keys()
    for k in a.trajectory:
        assert np.array_equal(a.trajectory[k], b.trajectory[k]), k
    ma = {k: v for k, v in a.metrics.items() if k not in TIMING}
    mb = {k: v for k, v in b.metrics.items() if k not in TIMING}
    assert ma == mb
    sa, sb = a.controller.stats, b.controller.stats
    for f in dataclasses.fields(sa):
        if f.name not in ("step_seconds", "solve_seconds", "setup_seconds", "stretch_steps"):
            assert getattr(sa, f.name) == getattr(sb, f.name), f.name
    assert len(sa.step_seconds) == len(sb.step_seconds) == sa.steps
    assert np.array_equal(a.world.data.qpos, b.world.data.qpos)
    assert np.array_equal(a.world.data.qvel, b.world.data.qvel)
    assert a.world.data.time == b.world.data.time
    assert np.array_equal(a.controller._whole.vehicle.pd_memory,
                          b.controller._whole.vehicle.pd_memory)
    la, lb = a.controller.last, b.controller.last
    assert len(la) == len(lb) == 1
    for f in ("index", "u_ref", "u", "answer"):
        assert np.array_equal(getattr(la[0], f), getattr(lb[0], f)), f
    assert np.array_equal(la[0].hard.G, lb[0].hard.G) and np.array_equal(la[0].hard.h, lb[0].hard.h)


@pytest.mark.parametrize("name, duration", [
    ("doorway", None),      # steps with a failed QP (left to Python), stops at the goal
    ("circle12", None),     # the goal reached inside a stretch
    ("corridor", 12.0),     # the duration ends the run
])
def test_stretches_give_the_python_loops_run_to_the_bit(name, duration):
    scene = _exact(name, duration)
    slow = run(scene, stretches=False)
    fast = run(scene)
    assert_same_run(fast, slow)
    assert slow.metrics["stretch_steps"] == 0
    # Every step but the first (the PD law's memory) and those left to Python.
    by_python = fast.controller.stats.steps - fast.metrics["stretch_steps"]
    assert 1 <= by_python <= 1 + fast.controller.stats.qp_failures
    if name == "doorway":
        assert fast.controller.stats.qp_failures > 0


def test_a_stretch_with_a_mujoco_warning_is_done_again_step_by_step(monkeypatch):
    scene = _exact("doorway", 8.0)   # (its first failed QP comes later)
    slow = run(scene, stretches=False)
    made = []

    def flagged(self, n):
        done = run_stretch(self, n)
        made.append(done)
        if len(made) == 2:   # (as if MuJoCo had reset an unstable state in it)
            self.unstable = True
        return done

    run_stretch = stretch.Stretch.run
    monkeypatch.setattr(stretch.Stretch, "run", flagged)
    fast = run(scene)
    assert_same_run(fast, slow)
    assert fast.metrics["stretch_steps"] == fast.controller.stats.steps - 1 - made[1] - 1


def test_an_interrupted_run_ends_at_the_step_it_booked(monkeypatch):
    scene = _exact("corridor", 20.0)
    update = contacts.ContactMonitor.update

    def interrupting(self, data, force_clearance=False):
        if data.time > 7.0 + 1e-9 and not force_clearance:
            raise KeyboardInterrupt
        update(self, data, force_clearance)

    monkeypatch.setattr(contacts.ContactMonitor, "update", interrupting)
    slow = run(scene, stretches=False)
    fast = run(scene)
    assert slow.metrics["interrupted"] and fast.metrics["interrupted"]
    assert fast.metrics["stretch_steps"] > 0
    assert_same_run(fast, slow)


def test_stretches_only_where_the_run_allows_them():
    exact = _exact("corridor", 2.0)
    assert run(exact).metrics["stretch_steps"] > 0
    piqp = load_scene("scenes/corridor.toml", overrides=["duration=2.0"])
    assert run(piqp).metrics["stretch_steps"] == 0
    assert run(exact, on_step=lambda world, data, step: None).metrics["stretch_steps"] == 0
    assert run(exact, use_callback=True).metrics["stretch_steps"] == 0
    assert run(exact, stretches=False).metrics["stretch_steps"] == 0


def test_the_loops_clock_is_perf_counters():
    fns = stretch._functions()
    ts = np.zeros(2, dtype=np.int64)
    a = time.perf_counter()
    t = stretch._now(fns[2], ts)
    b = time.perf_counter()
    assert a - 1e-3 <= t <= b + 1e-3
