"""The PettingZoo and Gymnasium environments on 3-D scenes: API conformance
(PettingZoo's and Gymnasium's own checkers), observations with 3-vectors,
3 inputs per agent, the global state; planar layouts unchanged."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402
from pettingzoo.test import parallel_api_test, parallel_seed_test  # noqa: E402

from mjcbf.envs import SwapEnv, parallel_env  # noqa: E402
from mjcbf.envs.observations import ObservationLayout, Observer  # noqa: E402

SPHERES = dict(scene={"name": "sph", "dynamics": "double_integrator_3d", "timestep": 0.05,
                      "duration": 0.75, "seed": 0,
                      "formation": {"kind": "sphere", "agents": 4, "radius": 3.0,
                                    "agent_radius": 0.4, "noise_std": 0.01}})


def head_on_3d() -> dict:
    """Two spheres (r = 0.5 m) 3 m apart along z, goals swapped past each
    other; a sphere obstacle off to the side."""
    return {"name": "head_on_3d", "dynamics": "double_integrator_3d", "duration": 3.0,
            "timestep": 0.05,
            "agents": [{"position": [0.0, 0.0, 1.0], "goal": [0.0, 0.0, 6.0], "radius": 0.5},
                       {"position": [0.0, 0.0, 4.0], "goal": [0.0, 0.0, -1.0], "radius": 0.5,
                        "name": "upper"}],
            "obstacles": [{"position": [2.0, 1.0, 1.0], "radius": 0.7}]}


@pytest.mark.parametrize("safety_filter", [True, False])
def test_parallel_api_in_space(safety_filter):
    env = parallel_env(safety_filter=safety_filter, **SPHERES)
    parallel_api_test(env, num_cycles=20)


def test_parallel_seed_in_space():
    parallel_seed_test(lambda: parallel_env(safety_filter=False, **SPHERES), num_cycles=10)


def test_gymnasium_check_env_in_space():
    env = SwapEnv(**SPHERES)
    check_env(env, skip_render_check=True)
    assert env.action_space.shape == (4 * 3,)
    assert env.observation_space.shape == (4 * (6 + 7 * 4 + 4 * 2),)


def test_quadrotor_env_flies_its_commands():
    env = parallel_env(scene="quad4", safety_filter=True, overrides=["duration=1.0"])
    obs, _ = env.reset(seed=0)
    a = env.possible_agents[0]
    assert env.action_space(a).shape == (3,) and obs[a].shape == (42,)
    assert env.state().shape == env.state_space.shape == (4 * 6,)
    for _ in range(50):                             # 0.5 s of "climb at 2 m/s^2"
        env.step({b: np.array([0.0, 0.0, 2.0], np.float32) for b in env.agents})
    z = env.world.read()[1][:, 2]
    assert z.min() > 0.1                            # every quadrotor left the floor


def test_observation_layout_in_space():
    env = parallel_env(scene=head_on_3d(), safety_filter=False, max_neighbours=2,
                       max_obstacles=1)
    obs, _ = env.reset(seed=0)
    o = obs["agent_0"]
    assert o.shape == (6 + 7 * 2 + 4 * 1,) and o.dtype == np.float32
    assert np.allclose(o[0:3], [0.0, 0.0, 5.0]) and np.allclose(o[3:6], 0.0)
    assert np.allclose(o[6:13], [0.0, 0.0, 3.0, 0.0, 0.0, 0.0, 1.0])    # the other agent
    assert np.allclose(o[13:20], 0.0)                                   # empty slot
    assert np.allclose(o[20:24], [2.0, 1.0, 0.0, 0.7])                  # the obstacle
    assert o in env.observation_space("agent_0")
    state = env.state()
    assert state.shape == (12,) and np.allclose(state[:6], [0, 0, 1, 0, 0, 0])
    # A push along z moves the agent along z only.
    env.step({"agent_0": np.array([0.0, 0.0, 1.0], np.float32), "upper": np.zeros(3)})
    v = env.world.read()[2][0]
    assert v[2] > 0 and np.allclose(v[:2], 0.0)


def _reference(P, V, idx, goals, C, R, k, k_obs):
    """Slot-by-slot observation (plain Python), any dimension."""
    d = P.shape[1]
    out = []
    for n, i in enumerate(idx):
        row = list(goals[n] - P[i]) + list(V[i])
        near = sorted((np.linalg.norm(P[j] - P[i]), j) for j in range(len(P)) if j != i)[:k]
        for _, j in near:
            row += list(P[j] - P[i]) + list(V[j] - V[i]) + [1.0]
        row += [0.0] * ((2 * d + 1) * (k - len(near)))
        obs = sorted((np.linalg.norm(C[j] - P[i]) - R[j], j) for j in range(len(R)))[:k_obs]
        for _, j in obs:
            row += list(C[j] - P[i]) + [R[j]]
        row += [0.0] * ((d + 1) * (k_obs - len(obs)))
        out.append(row)
    return np.array(out, dtype=np.float32)


@pytest.mark.parametrize("dim", [2, 3])
def test_observer_matches_reference_in_any_dimension(dim):
    rng = np.random.default_rng(dim)
    P, V = rng.uniform(-5, 5, (9, dim)), rng.normal(size=(9, dim))
    C, R = rng.uniform(-5, 5, (3, dim)), rng.uniform(0.2, 1.0, 3)
    idx = np.array([0, 2, 3, 8])
    goals = rng.uniform(-5, 5, (4, dim))
    lay = ObservationLayout(3, 2, dim)
    obs = Observer(lay, idx, goals, C, R)(P, V)
    assert obs.shape == (4, lay.size)
    assert np.allclose(obs, _reference(P, V, idx, goals, C, R, 3, 2), atol=1e-6)


def test_planar_layout_is_unchanged():
    lay = ObservationLayout(4, 2)
    assert lay.dim == 2 and lay.size == 4 + 5 * 4 + 3 * 2
    low, high = lay.bounds()
    flags = 4 + 5 * np.arange(4) + 4
    radii = 4 + 5 * 4 + 3 * np.arange(2) + 2
    assert np.all(low[flags] == 0) and np.all(high[flags] == 1) and np.all(low[radii] == 0)
    rest = np.setdiff1d(np.arange(lay.size), np.concatenate([flags, radii]))
    assert np.all(np.isinf(low[rest])) and np.all(np.isinf(high[rest]))
