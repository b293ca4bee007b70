"""The PettingZoo and Gymnasium environments (mjcbf.envs): API conformance,
seeding, contacts with and without the safety filter, observations, parking,
rendering, the rollout example."""

from __future__ import annotations

import runpy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
pytest.importorskip("gymnasium")

import gymnasium  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402
from pettingzoo.test import parallel_api_test, parallel_seed_test  # noqa: E402

from mjcbf.envs import CIRCLE_SWAP_ID, SwapEnv, parallel_env  # noqa: E402
from mjcbf.envs.observations import ObservationLayout  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SMALL = dict(scene="circle4", overrides=["duration=1.5"])   # 4 agents, 30 steps


def head_on(gap: float = 3.0, obstacle: bool = False) -> dict:
    """Two discs (r = 0.5 m) facing each other ``gap`` apart (centres), goals
    swapped; optionally a disc obstacle far off to the side."""
    doc = {"name": "head_on", "duration": 6.0, "timestep": 0.05,
           "agents": [{"position": [-gap / 2, 0.0], "goal": [gap / 2 + 2.0, 0.0], "radius": 0.5},
                      {"position": [gap / 2, 0.0], "goal": [-gap / 2 - 2.0, 0.0],
                       "radius": 0.5, "name": "right"}]}
    if obstacle:
        doc["obstacles"] = [{"position": [0.0, 4.0], "radius": 0.7}]
    return doc


def push_together(env, steps: int) -> list[dict]:
    """Drive the two head-on agents into each other at full acceleration."""
    infos = []
    a, b = env.possible_agents
    for _ in range(steps):
        if not env.agents:
            break
        _, _, _, _, info = env.step({a: np.array([1.0, 0.0], np.float32),
                                     b: np.array([-1.0, 0.0], np.float32)})
        infos.append(info)
    return infos


@pytest.mark.parametrize("safety_filter", [True, False])
def test_parallel_api(safety_filter):
    env = parallel_env(safety_filter=safety_filter, **SMALL)
    parallel_api_test(env, num_cycles=40)


def test_parallel_seed():
    parallel_seed_test(lambda: parallel_env(**SMALL), num_cycles=10)


@pytest.mark.filterwarnings("ignore:.*Box observation space (minimum|maximum) value")
def test_gymnasium_check_env():
    env = SwapEnv(**SMALL)
    check_env(env, skip_render_check=True)
    assert env.observation_space.shape == (4 * ObservationLayout().size,)
    assert env.action_space.shape == (8,)


def test_gymnasium_make():
    env = gymnasium.make(CIRCLE_SWAP_ID, safety_filter=False, **SMALL)
    obs, info = env.reset(seed=1)
    assert obs.shape == env.observation_space.shape and obs.dtype == np.float32
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert isinstance(reward, float) and info["contact"].shape == (4,)
    assert "filter_correction" not in info
    env.close()


def test_defaults_are_circle12(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the default scene path is found outside the repository too
    env = parallel_env()
    assert env.possible_agents == [f"agent_{i}" for i in range(12)]
    assert env.observation_space("agent_0") is env.observation_space("agent_0")
    assert env.action_space("agent_3") is env.action_space("agent_3")
    assert env.observation_space("agent_0").shape == (30,)
    assert env.metadata["render_fps"] == pytest.approx(20.0)


def test_contact_without_filter_never_with_it():
    off = parallel_env(scene=head_on(), safety_filter=False)
    off.reset(seed=0)
    infos = push_together(off, 60)
    assert any(i[a]["contact"] for i in infos for a in i)
    assert off.core.collisions >= 1
    on = parallel_env(scene=head_on(), safety_filter=True)
    on.reset(seed=0)
    infos = push_together(on, 60)
    assert len(infos) == 60
    assert not any(i[a]["contact"] for i in infos for a in i)
    assert on.core.collisions == 0
    assert max(i[a]["filter_correction"] for i in infos for a in i) > 0.1


def test_contact_penalty_in_reward():
    env = parallel_env(scene=head_on(), safety_filter=False, contact_penalty=7.0)
    env.reset(seed=0)
    for info in push_together(env, 60):
        if info["right"]["contact"]:
            break
    else:
        pytest.fail("no contact")
    # Still pressed together: the step costs the penalty (progress and action terms are small).
    _, rewards, _, _, infos = env.step({a: np.zeros(2, np.float32) for a in env.agents})
    assert infos["right"]["contact"]
    assert -7.2 < rewards["right"] < -6.8


def test_same_seed_same_episode_other_seed_other_starts():
    env = parallel_env(**SMALL)
    obs1, _ = env.reset(seed=3)
    rng = np.random.default_rng(0)
    acts = [{a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.possible_agents}
            for _ in range(15)]
    run1 = [env.step({a: act[a] for a in env.agents})[0] for act in acts]
    obs2, _ = env.reset(seed=3)
    run2 = [env.step({a: act[a] for a in env.agents})[0] for act in acts]
    fresh = parallel_env(**SMALL)
    obs3, _ = fresh.reset(seed=3)
    for a in env.possible_agents:
        assert np.array_equal(obs1[a], obs2[a]) and np.array_equal(obs1[a], obs3[a])
    for s1, s2 in zip(run1, run2):
        assert all(np.array_equal(s1[a], s2[a]) for a in s1)
    obs4, _ = env.reset(seed=4)
    assert not all(np.array_equal(obs1[a], obs4[a]) for a in obs1)
    # Without a seed: the scene's own seed first, then a reproducible sequence.
    e1, e2 = parallel_env(**SMALL), parallel_env(**SMALL)
    for _ in range(2):
        o1, _ = e1.reset()
        o2, _ = e2.reset()
        assert all(np.array_equal(o1[a], o2[a]) for a in o1)


def test_frame_skip_and_time_limit():
    env = parallel_env(frame_skip=3, safety_filter=False, **SMALL)   # 30 physics steps
    env.reset(seed=0)
    assert env.metadata["render_fps"] == pytest.approx(20.0 / 3)
    steps = 0
    while env.agents:
        _, _, _, trunc, _ = env.step({a: np.zeros(2, np.float32) for a in env.agents})
        steps += 1
    assert steps == 10 and all(trunc.values())
    assert env.world.data.time == pytest.approx(1.5)


def test_observation_layout():
    env = parallel_env(scene=head_on(gap=3.0, obstacle=True), safety_filter=False,
                       max_neighbours=2, max_obstacles=2)
    obs, _ = env.reset(seed=0)
    o = obs["agent_0"]
    assert o.shape == (4 + 5 * 2 + 3 * 2,) and o.dtype == np.float32
    assert np.allclose(o[0:2], [5.0, 0.0]) and np.allclose(o[2:4], 0.0)
    assert np.allclose(o[4:9], [3.0, 0.0, 0.0, 0.0, 1.0])      # the other agent
    assert np.allclose(o[9:14], 0.0)                           # empty slot
    assert np.allclose(o[14:17], [1.5, 4.0, 0.7])              # the obstacle
    assert np.allclose(o[17:20], 0.0)                          # empty slot
    assert o in env.observation_space("agent_0")


def test_actions_are_clipped_to_the_input_set():
    env = parallel_env(scene=head_on(), safety_filter=False)
    env.reset(seed=0)
    env.step({"agent_0": np.array([50.0, 50.0]), "right": np.zeros(2)})
    v = env.world.read()[2][0]
    dt = env.world.scene.timestep
    assert np.linalg.norm(v) <= 1.0 * dt + 1e-9          # |u| <= u_max = 1 m/s^2
    assert v[0] == pytest.approx(v[1])                     # direction kept


def test_terminated_agents_leave_and_stay_parked():
    doc = head_on(gap=6.0)
    doc["agents"][0]["goal"] = [-2.5, 0.0]                 # 0.5 m ahead of agent_0
    env = parallel_env(scene=doc, safety_filter=True)
    env.reset(seed=0)
    done_at = None
    for k in range(120):
        if not env.agents:
            break
        _, _, term, _, _ = env.step({a: np.array([1.0, 0.0], np.float32) for a in env.agents})
        if term.get("agent_0"):
            done_at = k
    assert done_at is not None and "agent_0" not in env.agents
    dist = np.linalg.norm(env.world.read()[1][0] - np.array([-2.5, 0.0]))
    assert dist < 0.3


def test_render_shapes(gl):
    env = parallel_env(render_mode="rgb_array", render_size=(160, 120), **SMALL)
    env.reset(seed=0)
    env.step({a: env.action_space(a).sample() for a in env.agents})
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8 and frame.std() > 0
    env.close()
    genv = SwapEnv(render_mode="rgb_array", render_size=(160, 120), **SMALL)
    genv.reset(seed=0)
    assert genv.render().shape == (120, 160, 3)
    genv.close()
    with pytest.warns(UserWarning, match="render_mode"):
        assert parallel_env(**SMALL).render() is None


def test_aec_form():
    from mjcbf.envs import swap_v0

    aec = swap_v0.env(**SMALL)
    aec.reset(seed=0)
    assert aec.agent_selection == "agent_0"


def test_rollout_example(capsys):
    mod = runpy.run_path(str(ROOT / "examples" / "pettingzoo_rollout.py"))
    assert mod["main"](["--scene", "circle4", "--steps", "20"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("filter off: 20 steps") and out[1].startswith("filter on : 20 steps")
    assert " 0 contacts" in out[1]


def test_import_mjcbf_does_not_import_envs():
    code = ("import sys, mjcbf; bad = [m for m in ('mjcbf.envs', 'gymnasium', 'pettingzoo') "
            "if m in sys.modules]; print(bad); sys.exit(1 if bad else 0)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


@pytest.fixture(scope="module")
def gl():
    from render_support import gl_or_skip

    gl_or_skip()


def _reference_observation(P, V, idx, goals, C, R, k, k_obs, sensing):
    """Slot-by-slot observation of agents ``idx`` (plain Python)."""
    out = []
    for n, i in enumerate(idx):
        row = list(goals[n] - P[i]) + list(V[i])
        d = [(np.linalg.norm(P[j] - P[i]), j) for j in range(len(P)) if j != i]
        d = sorted(x for x in d if x[0] <= sensing)[:k]
        for _, j in d:
            row += list(P[j] - P[i]) + list(V[j] - V[i]) + [1.0]
        row += [0.0] * (5 * (k - len(d)))
        g = sorted((np.linalg.norm(C[j] - P[i]) - R[j], j) for j in range(len(R)))[:k_obs]
        for _, j in g:
            row += list(C[j] - P[i]) + [R[j]]
        row += [0.0] * (3 * (k_obs - len(g)))
        out.append(row)
    return np.array(out, dtype=np.float32)


@pytest.mark.parametrize("k,k_obs,sensing", [(4, 2, np.inf), (3, 0, 2.0), (12, 5, 3.0)])
def test_observer_matches_reference(k, k_obs, sensing):
    from mjcbf.envs.observations import Observer

    rng = np.random.default_rng(k)
    P, V = rng.uniform(-5, 5, (9, 2)), rng.normal(size=(9, 2))
    C, R = rng.uniform(-5, 5, (3, 2)), rng.uniform(0.2, 1.0, 3)
    idx = np.array([0, 2, 3, 8])
    goals = rng.uniform(-5, 5, (4, 2))
    obs = Observer(ObservationLayout(k, k_obs), idx, goals, C, R, sensing)(P, V)
    ref = _reference_observation(P, V, idx, goals, C, R, k, k_obs, sensing)
    assert obs.shape == ref.shape and np.allclose(obs, ref, atol=1e-6)


@pytest.mark.parametrize("section", ["## PettingZoo environment", "## Gymnasium environment"])
def test_api_doc_snippets_run(section, capsys):
    text = (ROOT / "docs" / "api.md").read_text()
    body = text.split(section, 1)[1].split("\n## ", 1)[0]
    blocks = [b.split("```", 1)[0] for b in body.split("```python\n")[1:]]
    assert blocks
    for code in blocks:
        exec(compile(code, f"docs/api.md {section}", "exec"), {})
    assert capsys.readouterr().out


def test_bad_arguments_and_actions_are_one_line_errors():
    from mjcbf.errors import MjcbfError

    for kw, message in ((dict(contact_penalty="10"), "contact_penalty: must be a finite number"),
                        (dict(action_penalty=float("nan")), "action_penalty: must be a finite"),
                        (dict(sensing_radius=-1.0), "sensing_radius: must be a number > 0"),
                        (dict(sensing_radius=float("nan")), "sensing_radius: must be a number"),
                        (dict(method="bogus", safety_filter=False), "method: unknown method")):
        with pytest.raises(MjcbfError, match=message) as err:
            parallel_env(**SMALL, **kw)
        assert "\n" not in str(err.value)
    env = parallel_env(**SMALL)
    for seed in (-1, 1.5, True):
        with pytest.raises(MjcbfError, match="seed: must be a non-negative integer"):
            env.reset(seed=seed)
    env.reset(seed=0)
    a = env.possible_agents[0]
    with pytest.raises(MjcbfError, match=rf"actions\['{a}'\]: expected 2 values, got shape \(3,\)"):
        env.step({a: np.zeros(3)})
    with pytest.raises(MjcbfError, match="actions: expected a dict of agent name -> action"):
        env.step([np.zeros(2)] * 4)
    gym_env = SwapEnv(**SMALL)
    gym_env.reset(seed=0)
    with pytest.raises(MjcbfError, match=r"action: expected 8 values \(4 agents x 2\), got"):
        gym_env.step(np.zeros(7))
    with pytest.raises(MjcbfError, match="seed: must be a non-negative integer"):
        gym_env.reset(seed=-2)


def test_gymnasium_at_goal_is_the_parallel_envs_and_seeding_ignores_np_random():
    """``info["at_goal"]`` is within tolerance now in both environments (an
    agent that starts on its goal is at it at the reset); reading
    ``env.np_random`` before the first reset does not change its seed."""
    doc = head_on()
    doc["agents"][0]["goal"] = list(doc["agents"][0]["position"])
    pz, gym_env = parallel_env(scene=doc), SwapEnv(scene=doc)
    _, infos = pz.reset()
    _, info = gym_env.reset()
    assert [infos[a]["at_goal"] for a in pz.agents] == info["at_goal"].tolist() == [True, False]
    assert info["reached"].tolist() == [False, False]
    zero = np.zeros(4, np.float32)
    _, _, _, _, info = gym_env.step(zero)
    _, _, _, _, infos = pz.step({a: zero[:2] for a in pz.agents})
    assert info["at_goal"].tolist() == [infos[a]["at_goal"] for a in pz.possible_agents]
    plain, touched = SwapEnv(**SMALL), SwapEnv(**SMALL)
    touched.np_random.integers(10)
    assert np.array_equal(plain.reset()[0], touched.reset()[0])


def test_swap_v0_is_an_attribute_of_mjcbf_envs():
    import mjcbf.envs

    assert callable(mjcbf.envs.swap_v0.parallel_env) and callable(mjcbf.envs.swap_v0.env)
