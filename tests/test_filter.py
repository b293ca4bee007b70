"""mjcbf.filter.SafetyFilter: the filter on the vehicles' own reference is
``mjcbf run`` exactly; a nominal policy that collides does not under the
filter; diagnostics; the array form; the filter keeps no hidden state."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import mjcbf
from mjcbf.errors import MjcbfError
from mjcbf.filter import ANSWERS, FilterDiagnostics, SafetyFilter
from mjcbf.sim.contacts import ContactMonitor


def _load(name: str, *overrides: str) -> mjcbf.Scene:
    from conftest import SCENES

    return mjcbf.load_scene(SCENES / f"{name}.toml", overrides=list(overrides))


def greedy(P, V, goals, u_max, v_max, gain=2.0):
    """Full speed at the goal, ignoring everyone; |u| <= u_max."""
    e = goals - P
    dist = np.linalg.norm(e, axis=1, keepdims=True)
    speed = np.minimum(v_max[:, None], np.sqrt(u_max[:, None] * dist))
    v_des = np.divide(e, dist, out=np.zeros_like(e), where=dist > 1e-9) * speed
    u = gain * (v_des - V)
    norm = np.linalg.norm(u, axis=1, keepdims=True)
    return u * np.minimum(1.0, u_max[:, None] / np.maximum(norm, 1e-12))


@pytest.mark.parametrize("name,overrides", [
    ("circle12", ()), ("doorway", ("duration=15",)), ("passive_cross", ("duration=15",)),
    ("cars4", ("duration=8",))])
def test_pd_nominal_is_mjcbf_run(name, overrides):
    """nominal = the vehicles' PD reference, filter, apply, mj_step: every qpos
    and ctrl equals the recorded trajectory of mjcbf.run bit for bit."""
    scene = _load(name, *overrides)
    ref = mjcbf.run(scene).trajectory
    world = mjcbf.World(scene)
    f = SafetyFilter(world, scene.method)
    model, data = world.model, world.data
    assert np.array_equal(data.qpos, ref["qpos"][0])
    for k in range(1, len(ref["t"])):
        U, _ = f.filter(data, f.reference(data))
        f.apply(data, U)
        mujoco.mj_step(model, data)
        assert np.array_equal(data.ctrl, ref["ctrl"][k]), f"ctrl differs at step {k}"
        assert np.array_equal(data.qpos, ref["qpos"][k]), f"qpos differs at step {k}"


def _greedy_episode(use_filter: bool):
    scene = _load("circle12")
    world = mjcbf.World(scene)
    f = SafetyFilter(world)
    model, data = world.model, world.data
    monitor = ContactMonitor(model, world.agent_geoms, world.obstacle_geoms)
    c = world.controlled
    u_max, v_max = world.param_array("u_max")[c], world.param_array("v_max")[c]
    diags = []
    for _ in range(scene.steps):
        _, P, V = world.read(data)
        U = greedy(P[c], V[c], world.goal[c], u_max, v_max)
        if use_filter:
            U, diag = f.filter(data, U)
            diags.append(diag)
        f.apply(data, U)
        mujoco.mj_step(model, data)
        monitor.update(data)
        if np.all(world.at_goal(world.read(data)[1])[c]):
            break
    mujoco.mj_forward(model, data)
    monitor.update(data)
    rep = monitor.report
    return rep.collisions + rep.obstacle_collisions, bool(np.all(world.at_goal(
        world.read(data)[1]))), diags


def test_greedy_nominal_collides_without_filter_and_not_with_it():
    contacts, _, _ = _greedy_episode(False)
    assert contacts > 0
    contacts, done, diags = _greedy_episode(True)
    assert contacts == 0 and done
    n = 12
    for d in diags:
        assert isinstance(d, FilterDiagnostics)
        for field, dtype in (("answer", np.integer), ("correction", np.floating),
                             ("slack", np.floating), ("active_hard", np.integer),
                             ("min_h_c", np.floating)):
            arr = getattr(d, field)
            assert arr.shape == (n,) and np.issubdtype(arr.dtype, dtype), field
        assert isinstance(d.qp_failures, int) and isinstance(d.fallbacks, int)
        assert np.all((d.answer >= 0) & (d.answer < len(ANSWERS)))
        assert np.all(d.correction[d.answer == 0] == 0.0)
        assert np.all(d.slack >= 0) and np.all(d.active_hard >= 0)
        # h_c uses the inflated radii; a sampled-data step may end slightly
        # below 0, never by the inflation margin (2 * 0.1 * 0.5 m).
        assert np.all(d.min_h_c > -0.1)
    answers = np.concatenate([d.answer for d in diags])
    assert {0, 2} <= set(answers.tolist())  # kept and corrected commands both occur
    # At 2 m/s a few exact QPs are infeasible (a pair ended a step just inside
    # h_c < 0); each is answered by a fallback, which the answer codes show.
    fallbacks = sum(d.fallbacks for d in diags)
    assert fallbacks == sum(d.qp_failures for d in diags)
    assert fallbacks == sum(int(np.count_nonzero(d.answer >= 3)) for d in diags)
    assert max(float(d.correction.max()) for d in diags) > 0.1


def _advance(world, f, steps):
    c = world.controlled
    u_max, v_max = world.param_array("u_max")[c], world.param_array("v_max")[c]
    for _ in range(steps):
        _, P, V = world.read(world.data)
        U, _ = f.filter(world.data, greedy(P[c], V[c], world.goal[c], u_max, v_max))
        f.apply(world.data, U)
        mujoco.mj_step(world.model, world.data)


@pytest.mark.parametrize("name", ["circle12", "doorway", "passive_cross"])
def test_filter_arrays_equals_filter(name):
    scene = _load(name)
    world = mjcbf.World(scene)
    f = SafetyFilter(world)
    _advance(world, f, 120)  # agents close to each other (circle12: the centre)
    _, P, V = world.read(world.data)
    rng = np.random.default_rng(0)
    nominal = rng.uniform(-1.0, 1.0, (f.n_controlled, 2))
    U1, d1 = f.filter(world.data, nominal)
    U2, d2 = f.filter_arrays(P, V, nominal)
    # Same rows and QPs; a reused PIQP solver may differ in the last bits.
    np.testing.assert_allclose(U1, U2, rtol=0, atol=1e-12)
    assert np.array_equal(d1.answer, d2.answer)
    assert np.array_equal(d1.min_h_c, d2.min_h_c)
    for field in ("correction", "slack"):
        np.testing.assert_allclose(getattr(d1, field), getattr(d2, field), rtol=0, atol=1e-9)
    assert not np.array_equal(U1, nominal)  # the state is one where the filter acts


def test_filter_recomputes_and_leaves_the_pd_memory_alone():
    world = mjcbf.World(_load("circle12"))
    f = SafetyFilter(world)
    _advance(world, f, 100)
    veh = world.groups[0].vehicle
    memory = None if veh._prev_err is None else veh._prev_err.copy()
    U1, _ = f.filter(world.data, np.zeros((12, 2)))
    U2, _ = f.filter(world.data, np.ones((12, 2)))   # same data.time
    U3, _ = f.filter(world.data, np.zeros((12, 2)))
    assert not np.allclose(U1, U2)
    np.testing.assert_allclose(U1, U3, rtol=0, atol=1e-12)  # PIQP reuse: last bits only
    after = veh._prev_err
    assert (memory is None and after is None) or np.array_equal(memory, after)


def test_apply_writes_ctrl_in_controlled_order():
    world = mjcbf.World(_load("passive_cross"))
    f = SafetyFilter(world)
    assert f.n_controlled == 4 and len(world.passive) == 14
    U = np.arange(8, dtype=float).reshape(4, 2) / 10.0
    f.apply(world.data, U)
    veh = world.groups[0].vehicle
    rows = np.searchsorted(world.groups[0].index, world.controlled)
    assert np.array_equal(world.data.ctrl[veh.ax[rows]], U[:, 0])
    assert np.array_equal(world.data.ctrl[veh.ay[rows]], U[:, 1])


@pytest.mark.parametrize("method", ["cbf", "hvo"])
def test_variants_filter(method):
    world = mjcbf.World(_load("circle12"))
    f = SafetyFilter(world, method)
    U, diag = f.filter(world.data, np.zeros((12, 2)))
    assert U.shape == (12, 2) and diag.answer.shape == (12,)


def test_user_errors_are_one_line():
    world = mjcbf.World(_load("circle12"))
    with pytest.raises(MjcbfError, match="method: 'orca' is not a CBF-VO family method"):
        SafetyFilter(world, "orca")
    with pytest.raises(MjcbfError, match="method"):
        SafetyFilter(world, "nope")
    f = SafetyFilter(world)
    with pytest.raises(MjcbfError, match=r"nominal: expected shape \(12, 2\), got \(11, 2\)"):
        f.filter(world.data, np.zeros((11, 2)))
    with pytest.raises(MjcbfError, match="nominal: must be finite"):
        f.filter(world.data, np.full((12, 2), np.nan))
    with pytest.raises(MjcbfError, match="nominal: must be real, got complex values"):
        f.filter(world.data, np.zeros((12, 2)) + 1j)
    with pytest.raises(MjcbfError, match=r"positions: expected shape \(12, 2\)"):
        f.filter_arrays(np.zeros((3, 2)), np.zeros((12, 2)), np.zeros((12, 2)))
    P = world.read(world.data)[1].copy()
    P[3] = np.nan
    with pytest.raises(MjcbfError, match="positions: must be finite .agent 'agent_3' is not"):
        f.filter_arrays(P, np.zeros((12, 2)), np.zeros((12, 2)))
    data = mujoco.MjData(world.model)
    data.qvel[:] = np.inf
    with pytest.raises(MjcbfError, match="data: velocities: must be finite .agent 'agent_0'"):
        f.filter(data, np.zeros((12, 2)))
    other = mjcbf.World(_load("circle4"))
    with pytest.raises(MjcbfError, match="data: not an MjData of this world's model"):
        f.filter(other.data, np.zeros((12, 2)))
    with pytest.raises(MjcbfError, match="world: expected an mjcbf.World"):
        SafetyFilter(_load("circle4"))
    cars = mjcbf.World(_load("cars4"))
    with pytest.raises(MjcbfError, match="filter_arrays: needs double-integrator agents"):
        SafetyFilter(cars).filter_arrays(np.zeros((4, 2)), np.zeros((4, 2)), np.zeros((4, 2)))


def test_answer_codes_are_named_and_infeasible_is_per_call():
    """Every answer code has a name (the exact solver's 5 included), and
    ``infeasible`` reports each call with an infeasible hVO QP, not only the
    first of the filter's life."""
    world = mjcbf.World(_load("circle12", 'params.qp_solver="exact"'))
    f = SafetyFilter(world)
    seen = set()
    for _ in range(40):
        U, diag = f.filter(world.data, f.reference(world.data))
        seen |= set(diag.answer.tolist())
        f.apply(world.data, U)
        mujoco.mj_step(world.model, world.data)
    assert 5 in seen and all(ANSWERS[a] for a in seen) and len(ANSWERS) == 8
    world = mjcbf.World(_load("circle12"))
    f = SafetyFilter(world, "hvo")
    c, data = world.controlled, world.data
    u_max, v_max = world.param_array("u_max")[c], world.param_array("v_max")[c]
    grew, flagged = [], []
    for k in range(12):
        _, P, V = world.read(data)
        n_inf = len(f.controller.stats.infeasible_agents)
        U, diag = f.filter(data, greedy(P[c], V[c], world.goal[c], u_max, v_max))
        if len(f.controller.stats.infeasible_agents) > n_inf:
            grew.append(k)
        if diag.infeasible:
            flagged.append(k)
        f.apply(data, U)
        mujoco.mj_step(world.model, data)
    assert len(grew) >= 2 and flagged == grew


def test_public_api():
    assert mjcbf.SafetyFilter is SafetyFilter
    assert "SafetyFilter" in mjcbf.__all__ and "attach" in mjcbf.__all__
