"""Compiled stretches of steps (mjcbf.sim.stretch): the run loop's results to
the bit, with the steps left to Python, the goal inside a stretch, a MuJoCo
warning and an interruption; and only where the run allows them."""

from __future__ import annotations

import dataclasses
import importlib.util
import time
from pathlib import Path

import numpy as np
import pytest

from mjcbf.scenefile import load_scene
from mjcbf.sim import contacts, stretch
from mjcbf.sim.loop import run

pytestmark = pytest.mark.skipif(stretch._functions() is None,
                                reason="compiled stretches need Linux")

def _script():
    spec = importlib.util.spec_from_file_location(
        "stretch_check", Path(__file__).resolve().parents[1] / "scripts" / "stretch_check.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


differences = _script().differences


def _exact(name: str, duration: float | None = None):
    scene = load_scene(f"scenes/{name}.toml", overrides=['params.qp_solver="exact"'])
    return scene if duration is None else dataclasses.replace(scene, duration=duration)


def assert_same_run(a, b) -> None:
    """Two runs of a scene with the same trajectory, metrics (but timings),
    controller statistics, final state, PD memory and ``last`` entry, to the
    bit (scripts/stretch_check.py's check)."""
    assert differences(a, b) == []


def test_the_check_sees_a_difference():
    scene = _exact("corridor", 3.0)
    a, b = run(scene, stretches=False), run(scene)
    assert differences(a, b) == []
    b.trajectory["pos"][5, 0, 0] += 1e-12
    b.world.data.qvel[0] += 1e-12
    b.controller.stats.exact_solves += 1
    assert differences(a, b) == ["trajectory[pos]", "stats.exact_solves", "data.qvel"]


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


def test_warnings_in_two_stretches_end_the_stretches(monkeypatch):
    scene = _exact("doorway", 8.0)
    slow = run(scene, stretches=False)
    made = []

    def flagged(self, n):
        done = run_stretch(self, n)
        made.append(done)
        self.unstable = len(made) >= 2   # (as if MuJoCo warned in every stretch but the first)
        return done

    run_stretch = stretch.Stretch.run
    monkeypatch.setattr(stretch.Stretch, "run", flagged)
    fast = run(scene)
    assert_same_run(fast, slow)
    assert len(made) == 3 and fast.metrics["stretch_steps"] == made[0]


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


def test_the_run_summary_says_how_many_steps_ran_in_stretches(tmp_path, capsys):
    from mjcbf.cli import main

    args = ["run", "scenes/corridor.toml", "--set", "duration=2.0", "--out"]
    assert main(args + [str(tmp_path / "exact"), "--set", 'params.qp_solver="exact"']) == 0
    assert "39 of 40 steps in compiled stretches" in capsys.readouterr().out
    assert main(args + [str(tmp_path / "piqp")]) == 0
    assert "compiled stretches" not in capsys.readouterr().out


def test_the_step_that_ends_a_stretch_takes_its_kernel_result(monkeypatch):
    # A step whose kernel leaves an agent to Python ends the stretch; the
    # step in Python then takes that kernel's result instead of calling the
    # kernel again on the same state, and its time includes the kernel's.
    from mjcbf.controllers.cbfvo import whole

    scene = _exact("doorway")
    slow = run(scene, stretches=False)
    calls, presets, taken = [0], [], []
    real_call, real_preset, real_after = whole._call, whole.preset, whole.after

    def counting_call(*args):
        calls[0] += 1
        return real_call(*args)

    def counting_preset(ctrl, now, res, ref, X, seconds):
        presets.append((now, seconds))
        real_preset(ctrl, now, res, ref, X, seconds)

    def after(ctrl, res, ref, X, acting, out=None):
        if acting:
            taken.append(ctrl.carried_seconds)
        return real_after(ctrl, res, ref, X, acting, out)

    monkeypatch.setattr(whole, "_call", counting_call)
    monkeypatch.setattr(whole, "preset", counting_preset)
    monkeypatch.setattr(whole, "after", after)
    fast = run(scene)
    assert_same_run(fast, slow)
    st = fast.controller.stats
    by_python = st.steps - st.stretch_steps
    assert len(presets) == st.qp_failures > 0   # (doorway: one failed QP a step)
    # Each step in Python took the kernel's result handed over or called it
    # (and the controller's warm-up called it once).
    assert calls[0] == 1 + by_python - len(presets)
    assert all(s > 0.0 for _, s in presets)
    assert [t for t in taken if t > 0.0] == [s for _, s in presets]
    assert fast.controller.carried_seconds == 0.0


def test_a_result_handed_over_is_dropped_at_another_time():
    from mjcbf.controllers.cbfvo import whole
    from mjcbf.world import World
    from mjcbf.controllers import make_controller

    scene = _exact("corridor", 1.0)
    w = World(scene)
    c = make_controller("cbfvo", w)
    c.act(w.data)
    whole.preset(c, w.data.time + 1.0, None, None, None, 1.0)   # (would fail if taken)
    c.act(w.data)   # (the same time: act repeats its last commands)
    import mujoco
    mujoco.mj_step(w.model, w.data)
    c.act(w.data)
    assert c._whole_preset is None and c.carried_seconds == 0.0
    assert c.stats.step_seconds[-1] < 0.5
