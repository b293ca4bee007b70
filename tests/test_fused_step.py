"""The fused CBF-VO group step (mjcbf.controllers.cbfvo.fused, mjcbf.qp.step_kernel)
gives exactly what the unfused path gives: inputs, answers, row blocks and
statistics, with PIQP and with the exact solver, for every candidate-pair mode."""

import dataclasses

import mujoco
import numpy as np
import pytest

from mjcbf.controllers import make_controller
from mjcbf.controllers.cbfvo import CbfVoController
from mjcbf.controllers.cbfvo import neighbours
from mjcbf.controllers.cbfvo.neighbours import Neighbours
from mjcbf.controllers.cbfvo import kernel
from mjcbf.qp import step_kernel
from mjcbf.scenefile import load_scene
from mjcbf.world import World

from cbfvo_support import random_agents, set_state

TIMINGS = {"step_seconds", "solve_seconds", "setup_seconds"}
KERNEL = kernel.step


def _crowd(n, box, solver, sensing, seed=0, passive=False):
    """``n`` disc agents at least 1.3 m apart in a ``box`` square (m), random
    goals; with ``passive``, every fourth agent passive, two disc obstacles
    and the uneven split of the sampled row (pins) on."""
    doc = {"name": "crowd", "timestep": 0.05, "duration": 5.0,
           "params": {"qp_solver": solver, "sensing_radius": sensing},
           "agents": random_agents(n, box, seed)}
    if passive:
        for a in doc["agents"][::4]:
            a.update(passive=True, velocity=[0.3, -0.2], goal=a["position"])
        doc["params"]["pin_range"] = 1.0
        doc["obstacles"] = [{"shape": "disc", "position": [float(box), 0.0], "radius": 0.4},
                            {"shape": "disc", "position": [0.0, float(box)], "radius": 0.6}]
    return load_scene(doc)


def _block(b):
    return (b.G.tolist(), b.h.tolist(), b.owner.tolist(), b.w.tolist(), b.k, b._offsets(),
            b.obj.tolist())


def _run(scene, fused, steps, vmax=None, monkeypatch=None, past_failure=None):
    """Per step: commands, and every GroupStep field; then the statistics.
    With ``past_failure = k`` the run ends ``k`` steps after its first failed
    QP (at most ``steps``): that step moves with the machine's rounding."""
    monkeypatch.setattr(CbfVoController, "use_fused", fused)
    monkeypatch.setattr(CbfVoController, "use_whole", False)   # (tests/test_whole_step.py)
    monkeypatch.setattr(kernel, "step", KERNEL)
    world = World(scene)
    if vmax is not None:
        set_state(world, np.random.default_rng(1), vmax)
    ctrl = make_controller(scene.method, world)
    calls = []
    monkeypatch.setattr(kernel, "step", lambda *a: calls.append(a[10]) or KERNEL(*a))
    out = []
    end = steps
    for t in range(steps):
        if t >= end:
            break
        ctrl(world.model, world.data)
        if past_failure is not None and end == steps and ctrl.stats.qp_failures:
            end = min(steps, t + 1 + past_failure)
        out.append((world.data.ctrl.tolist(), [
            (g.index.tolist(), g.u_ref.tolist(), g.u.tolist(), g.answer.tolist(),
             *(_block(b) for b in (g.soft, g.hard, g.speed, g.inputs))) for g in ctrl.last]))
        mujoco.mj_step(world.model, world.data)
    stats = {k: v for k, v in dataclasses.asdict(ctrl.stats).items() if k not in TIMINGS}
    stats.update(closed_form=ctrl.closed_form_solves, pairs=ctrl.pairs_considered)
    return out, stats, calls


def _same(scene, steps, monkeypatch, vmax=None, past_failure=None):
    a, sa, ca = _run(scene, False, steps, vmax, monkeypatch, past_failure)
    steps = len(a)
    b, sb, cb = _run(scene, True, steps, vmax, monkeypatch)
    assert not ca and len(cb) == steps          # the switch works; every step fused
    assert sa == sb
    for t, (x, y) in enumerate(zip(a, b)):
        assert x == y, f"step {t} differs"
    return sb, set(cb)


@pytest.mark.parametrize("solver", ["piqp", "exact"])
def test_circle12_fused_equals_unfused(solver, monkeypatch):
    scene = load_scene("scenes/circle12.toml", overrides=[f'params.qp_solver="{solver}"'])
    stats, modes = _same(scene, 150, monkeypatch)
    assert modes == {step_kernel.EVERY}
    assert stats["closed_form"] > 0
    assert (stats["exact_solves"] > 0) if solver == "exact" else (stats["qp_solves"] > 0)


@pytest.mark.parametrize("solver", ["piqp", "exact"])
def test_boxes_fused_equals_unfused(solver, monkeypatch):
    """doorway_narrow (boxes: closest points merged as objects) past its
    first failed QPs (fallback), 5 steps on."""
    scene = load_scene("scenes/doorway_narrow.toml",
                       overrides=[f'params.qp_solver="{solver}"'])
    stats, modes = _same(scene, 400, monkeypatch, past_failure=5)
    assert modes == {step_kernel.EVERY} and stats["qp_failures"] > 0


@pytest.mark.parametrize("solver", ["piqp", "exact"])
def test_passive_agents_discs_and_pins_fused_equals_unfused(solver, monkeypatch):
    scene = _crowd(40, 12.0, solver, 6.0, passive=True)
    stats, modes = _same(scene, 12, monkeypatch, vmax=1.5)
    assert modes == {step_kernel.DENSE}
    assert stats["qp_solves"] + stats["exact_solves"] > 0


@pytest.mark.parametrize("solver", ["piqp", "exact"])
@pytest.mark.parametrize("n, box, sensing, mode", [
    (30, 10.0, float("inf"), step_kernel.EVERY),
    (45, 13.0, 6.0, step_kernel.DENSE),
    (45, 13.0, 6.0, step_kernel.EDGES)])
def test_dense_crowd_fused_equals_unfused(solver, n, box, sensing, mode, monkeypatch):
    if mode == step_kernel.EDGES:   # the k-d tree path without a large scene
        monkeypatch.setattr(neighbours, "DENSE_PAIRS", 1000)
    scene = _crowd(n, box, solver, sensing)
    stats, modes = _same(scene, 10, monkeypatch, vmax=1.5)
    assert modes == {mode}
    assert stats["qp_solves"] + stats["exact_solves"] > 0


def test_candidate_pairs_are_the_neighbours_pairs():
    """Dense and k-d tree candidate pairs of a subset of agents among discs:
    the same pairs, order and distances as Neighbours.pairs."""
    rng = np.random.default_rng(3)
    for N, M, radius in ((50, 60, 4.0), (400, 420, 3.0), (400, 420, 0.0)):
        P = rng.uniform(-20.0, 20.0, size=(M, 2))
        idx = np.sort(rng.choice(N, size=N // 2, replace=False)).astype(np.int64)
        nb = Neighbours(np.full(M, 0.5), np.ones(N), np.ones(N), np.full(N, 10.0), True, True)
        n, j, dist = nb.pairs(idx, P[idx], P, radius)
        mode = step_kernel.DENSE if len(idx) * M <= 40000 else step_kernel.EDGES
        src, dst = nb.tree_edges(P, radius) if mode == step_kernel.EDGES else (n, j)
        n2, j2, d2 = step_kernel.candidate_pairs(mode, idx, P, np.ascontiguousarray(P[idx]),
                                                 radius, src, dst)
        assert n.tolist() == n2.tolist() and j.tolist() == j2.tolist()
        assert dist.tobytes() == d2.tobytes()
