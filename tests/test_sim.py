"""End-to-end runs: zero contacts, determinism, callback equivalence, QP constraints,
fallback accounting."""

import numpy as np
import pytest

from mjcbf import load_scene, run
from mjcbf.qp import SolverPool


@pytest.fixture(scope="module")
def circle4(request):
    from pathlib import Path

    return load_scene(Path(__file__).resolve().parents[1] / "scenes" / "circle4.toml")


def test_four_agent_swap_reaches_goals_with_zero_contacts(circle4):
    m = run(circle4).metrics
    assert m["success"] and m["collisions"] == 0
    assert m["min_clearance"] > 0
    assert m["qp_failures"] == 0 and m["hard_row_violations"] == 0
    # Paper Table II: 17.39 +- 0.76 s.
    assert 14.0 < m["episode_time"] < 21.0


def test_same_seed_same_trajectory_other_seed_differs(circle4):
    a = run(circle4).trajectory
    b = run(circle4).trajectory
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])
    c = run(load_scene(circle4.to_document())).trajectory
    np.testing.assert_array_equal(a["pos"], c["pos"])  # rebuilt from the saved document
    from pathlib import Path

    other = run(load_scene(Path(circle4.source), seed=7)).trajectory
    assert other["pos"].shape != a["pos"].shape or not np.array_equal(other["pos"], a["pos"])


def test_mjcb_control_callback_gives_the_identical_run(circle4):
    explicit = run(circle4)
    via_cb = run(circle4, use_callback=True)
    np.testing.assert_array_equal(explicit.trajectory["qpos"], via_cb.trajectory["qpos"])
    assert explicit.metrics["episode_time"] == via_cb.metrics["episode_time"]


def test_controller_called_twice_at_same_time_does_not_advance(circle4):
    from mjcbf.world import World
    from mjcbf.controllers import make_controller

    world = World(circle4)
    ctrl = make_controller("cbfvo", world)
    ctrl(world.model, world.data)
    first = world.data.ctrl.copy()
    world.data.ctrl[:] = 0
    ctrl(world.model, world.data)  # e.g. an mj_forward from a viewer at the same time
    np.testing.assert_array_equal(world.data.ctrl, first)
    assert ctrl.stats.steps == 1


def test_every_qp_solution_satisfies_its_hard_rows_and_bounds(monkeypatch, circle4):
    # (SolverPool.solve_arrays: every PIQP solve of the controller and its
    # fallbacks goes through it; SolverPool.solve wraps it)
    checked = []
    original = SolverPool.solve_arrays

    def checking_solve(self, P, c, G, h, lb, ub):
        x, ok, status, seconds = original(self, P, c, G, h, lb, ub)
        if ok:
            viol = G @ x - h
            checked.append(max(float(np.max(viol, initial=0.0)),
                               float(np.max(lb - x, initial=0.0))))
        return x, ok, status, seconds

    monkeypatch.setattr(SolverPool, "solve_arrays", checking_solve)
    scene = load_scene(circle4.to_document(), overrides=["duration=12", "stop_at_goal=false"])
    run(scene)
    # Steps where u_ref satisfies every row skip the solver (exact), so count solves.
    assert len(checked) > 100
    assert max(checked) < 1e-6


def _always_fail(self, P, c, G, h, lb, ub):
    return np.zeros(P.shape[0]), False, "PIQP_MAX_ITER_REACHED", 0.0


def test_failed_qps_fall_back_to_braking_and_are_counted(monkeypatch, circle4):
    monkeypatch.setattr(SolverPool, "solve_arrays", _always_fail)
    scene = load_scene(circle4.to_document(), overrides=["duration=2"])
    m = run(scene).metrics
    assert m["qp_failures"] == m["qp_solves"] == 4 * 40
    assert m["fallback_brake"] == m["qp_failures"] and m["fallback_relaxed"] == 0
    assert np.isfinite(m["min_clearance"])


def test_relaxed_fallback_is_used_when_only_the_exact_qp_fails(monkeypatch, circle4):
    original = SolverPool.solve_arrays
    calls = {"n": 0}

    def fail_odd(self, *arrays):
        calls["n"] += 1
        if calls["n"] % 2 == 1:  # every exact solve fails; its fallback solve succeeds
            return _always_fail(self, *arrays)
        return original(self, *arrays)

    monkeypatch.setattr(SolverPool, "solve_arrays", fail_odd)
    scene = load_scene(circle4.to_document(), overrides=["duration=2"])
    m = run(scene).metrics
    assert m["qp_failures"] == m["qp_solves"] > 0
    assert m["fallback_relaxed"] == m["qp_failures"] and m["fallback_brake"] == 0


def test_passive_agent_keeps_its_velocity_and_is_avoided():
    scene = load_scene({
        "name": "passive", "timestep": 0.05, "duration": 20.0,
        "agents": [
            {"position": [-4.0, 0.0], "goal": [4.0, 0.0], "radius": 0.5},
            {"position": [0.0, -6.0], "goal": [0.0, 6.0], "radius": 0.5,
             "velocity": [0.0, 0.6], "passive": True},
        ],
    })
    res = run(scene)
    vel = res.trajectory["vel"][:, 1]
    np.testing.assert_allclose(vel, [[0.0, 0.6]] * len(vel), atol=1e-9)
    assert res.metrics["collisions"] == 0 and res.metrics["success"]


def test_unstable_simulation_stops_the_run_and_is_marked_diverged(circle4):
    def poison(world, data, step, snapshot):
        if step == 5:
            data.qvel[0] = float("nan")

    m = run(circle4, on_step=poison).metrics
    assert m["diverged"] and not m["success"]
    assert m["steps"] == 6 and m["collisions"] == 0
