"""Speed of the reinforcement-learning environments (mjcbf.envs).

Two measurements, both in this one process:

1. **Environment steps per second** of the PettingZoo environment
   (``parallel_env``) at N = 12 (``scenes/circle12.toml``) and N = 100
   (``scenes/circle100.toml``), safety filter on and off, over the first
   ``--steps`` steps of an episode. The policy pulls each agent towards its
   goal (``a = (goal - p) - v``, clipped by the environment), computed from
   the observations outside the timed ``env.step`` calls.
2. **Cost of a filtered environment step relative to a ``mjcbf.run`` step**
   at N = 12: a full circle12 episode with ``mjcbf.run`` (its loop time
   ``wall_time_s / steps``) against the same number of steps of the
   PettingZoo and Gymnasium environments whose actions are the vehicles'
   own reference law (``SafetyFilter.reference``, outside the timed calls),
   so that the filter solves the same problems as the run's controller.
   The environment step is split into the filter's CBF-VO compute
   (``controller.stats.step_seconds``), the rest of ``SafetyFilter.filter``
   (its diagnostics) and the environment's own work.

Runs alternate and each figure is the median over ``--repeats``; timings
depend on the machine and its load.

Usage::

    python scripts/bench_envs.py [--steps 400] [--repeats 3] [--sizes 12 100]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
from _args import positive_int  # noqa: E402  (scripts/_args.py)

ROOT = Path(__file__).resolve().parents[1]
SCENES = {12: "scenes/circle12.toml", 100: "scenes/circle100.toml"}


def goal_policy(obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """``(goal - p) - v`` per agent (the environment clips it)."""
    return {a: o[0:2] - o[2:4] for a, o in obs.items()}


def steps_per_second(n: int, safety_filter: bool, steps: int) -> tuple[float, int]:
    """PettingZoo environment steps per second over the first ``steps`` steps
    (or to the end of the episode), and the contact onsets."""
    from mjcbf.envs import parallel_env

    scene = SCENES.get(n, "circle")
    env = parallel_env(scene=scene, safety_filter=safety_filter,
                       n_agents=None if n in SCENES else n)
    obs, _ = env.reset(seed=0)
    timed = 0.0
    k = 0
    while env.agents and k < steps:
        actions = goal_policy(obs)
        t = time.perf_counter()
        obs, _, _, _, _ = env.step(actions)
        timed += time.perf_counter() - t
        k += 1
    env.close()
    return k / timed, env.core.collisions


def run_step_seconds() -> tuple[float, int]:
    """``mjcbf.run`` on circle12: loop time per step and the steps."""
    import mjcbf
    from mjcbf.envs.scenes import resolve_scene

    src, ovr, _ = resolve_scene(SCENES[12])
    result = mjcbf.run(mjcbf.load_scene(src, overrides=ovr))
    m = result.metrics
    return m["wall_time_s"] / m["steps"], int(m["steps"])


def env_step_seconds(kind: str, steps: int) -> dict[str, float]:
    """Per-step times of a filtered circle12 environment driven by the
    vehicles' reference law: total, filter compute, filter rest, in [s], over
    ``steps`` steps or, for PettingZoo, to the end of the episode if sooner."""
    if kind == "pettingzoo":
        from mjcbf.envs import parallel_env

        env = parallel_env(scene=SCENES[12], safety_filter=True)
    else:
        from mjcbf.envs import SwapEnv

        env = SwapEnv(scene=SCENES[12], safety_filter=True)
    env.reset(seed=0)
    core = env.core
    names = core.agent_names
    filt = core.filter
    inner = filt.filter
    spent = [0.0]

    def timed_filter(data, nominal, **kwargs):
        t = time.perf_counter()
        out = inner(data, nominal, **kwargs)
        spent[0] += time.perf_counter() - t
        return out

    filt.filter = timed_filter  # instance attribute: this environment's filter only
    total = 0.0
    taken = 0  # the steps actually taken: a PettingZoo episode may end before ``steps``
    for _ in range(steps):
        U = filt.reference(core.world.data)
        action = {a: U[i] for i, a in enumerate(names)} if kind == "pettingzoo" else U.ravel()
        t = time.perf_counter()
        env.step(action)
        total += time.perf_counter() - t
        taken += 1
        if kind == "pettingzoo" and not env.agents:
            break
    compute = float(np.sum(filt.controller.stats.step_seconds))
    env.close()
    return {"total": total / taken, "compute": compute / taken,
            "filter_rest": (spent[0] - compute) / taken, "env": (total - spent[0]) / taken}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=positive_int, default=400,
                    help="PettingZoo steps per steps/s measurement (the comparison with "
                         "mjcbf.run runs a whole circle12 episode) [%(default)s]")
    ap.add_argument("--repeats", type=positive_int, default=3,
                    help="runs per figure; the median is reported [%(default)s]")
    ap.add_argument("--sizes", type=positive_int, nargs="+", default=[12, 100],
                    help="N of the steps/s rows (12, 100: circle12, circle100; else a circle of "
                         "N agents) [12 100]")
    args = ap.parse_args(argv)

    print(f"environment steps per second (PettingZoo, first {args.steps} steps, "
          f"median of {args.repeats})")
    print(f"{'N':>5} {'filter':>7} {'steps/s':>9} {'agent-steps/s':>14} {'contacts':>9}")
    for n in args.sizes:
        for on in (False, True):
            rates, contacts = [], 0
            for _ in range(args.repeats):
                r, contacts = steps_per_second(n, on, args.steps)
                rates.append(r)
            rate = statistics.median(rates)
            print(f"{n:>5} {'on' if on else 'off':>7} {rate:>9.0f} {rate * n:>14.0f} "
                  f"{contacts:>9}")

    print("\nfiltered environment step vs mjcbf.run step, circle12 (median of "
          f"{args.repeats}, in [us])")
    rows: dict[str, list] = {"run": [], "pettingzoo": [], "gymnasium": []}
    for _ in range(args.repeats):
        run_s, steps = run_step_seconds()
        rows["run"].append(run_s)
        for kind in ("pettingzoo", "gymnasium"):
            rows[kind].append(env_step_seconds(kind, steps))
    run_us = statistics.median(rows["run"]) * 1e6
    print(f"  mjcbf.run step: {run_us:8.1f}")
    for kind in ("pettingzoo", "gymnasium"):
        med = {k: statistics.median(r[k] for r in rows[kind]) * 1e6 for k in rows[kind][0]}
        print(f"  {kind:>10} step: {med['total']:8.1f}  = filter compute {med['compute']:.1f}"
              f" + filter diagnostics/rest {med['filter_rest']:.1f} + env {med['env']:.1f};"
              f"  ratio {med['total'] / run_us:.2f}x (target <= 1.2x)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
