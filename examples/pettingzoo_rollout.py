"""Random-policy rollouts of the PettingZoo environment, with and without the
CBF-VO safety filter.

Each agent's action is its own uniform sample of the action space (an
acceleration in [m/s^2]) mixed with a pull towards its goal, so that agents
meet in the middle of the circle. Prints, per run, the steps, the MuJoCo
contact onsets, the agent-steps spent in contact, the agents that reached
their goal and the mean return::

    python examples/pettingzoo_rollout.py [--scene scenes/circle12.toml] [--steps 400]
                                          [--seed 0] [--goal-pull 0.7]

Needs the ``envs`` extra (``pip install 'mjcbf[envs]'``).
"""

from __future__ import annotations

import argparse
import os
import sys

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402


def rollout(scene: str, safety_filter: bool, steps: int, seed: int, goal_pull: float
            ) -> dict[str, float]:
    """One episode of at most ``steps`` environment steps; its summary."""
    from mjcbf.envs import parallel_env

    env = parallel_env(scene=scene, safety_filter=safety_filter)
    obs, _ = env.reset(seed=seed)
    for i, agent in enumerate(env.agents):
        env.action_space(agent).seed(seed + i)
    returns = dict.fromkeys(env.possible_agents, 0.0)
    contact_steps = 0
    reached: set[str] = set()
    n = 0
    while env.agents and n < steps:
        actions = {}
        for agent in env.agents:
            to_goal = obs[agent][0:2] - obs[agent][2:4]   # (goal - p) - v: a PD pull
            noise = env.action_space(agent).sample()
            actions[agent] = goal_pull * to_goal + (1.0 - goal_pull) * noise
        obs, rewards, terminations, truncations, infos = env.step(actions)
        n += 1
        for agent, r in rewards.items():
            returns[agent] += r
            contact_steps += int(infos[agent]["contact"])
            if terminations[agent]:
                reached.add(agent)
    summary = {"steps": n, "contacts": env.core.collisions, "contact_agent_steps": contact_steps,
               "reached": len(reached), "agents": len(env.possible_agents),
               "mean_return": float(np.mean(list(returns.values())))}
    env.close()
    return summary


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="scenes/circle12.toml")
    ap.add_argument("--steps", type=int, default=400, help="environment steps per run")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--goal-pull", type=float, default=0.7,
                    help="weight of the pull to the goal against the random action")
    args = ap.parse_args(argv)
    for on in (False, True):
        s = rollout(args.scene, on, args.steps, args.seed, args.goal_pull)
        print(f"filter {'on ' if on else 'off'}: {s['steps']} steps, {s['contacts']} contacts "
              f"({s['contact_agent_steps']} agent-steps in contact), "
              f"{s['reached']}/{s['agents']} at goal, mean return {s['mean_return']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
