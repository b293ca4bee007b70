"""A greedy nominal policy on the 12-agent circle swap, with and without the
CBF-VO safety filter.

The policy ignores every other agent: full speed (``v_max``) straight at the
goal, slowing down so that it can stop there. Without the filter the agents
meet in the centre; with it, ``SafetyFilter.filter`` changes each command as
little as the CBF-VO QP allows. Each seed reseeds the scene (start-position
noise). Prints one row per configuration: MuJoCo contact onsets, runs in
which every agent reached its goal, the mean filter correction
``|U - nominal|`` in [m/s^2] over agent-steps, and how many agent-steps the
filter answered with a fallback (exact QP not solved).

    python examples/filter_own_policy.py --seeds 10
"""

from __future__ import annotations

import argparse

import mujoco
import numpy as np

import mjcbf
from mjcbf.sim.contacts import ContactMonitor


def greedy(P: np.ndarray, V: np.ndarray, goals: np.ndarray, u_max: np.ndarray,
           v_max: np.ndarray, gain: float = 2.0) -> np.ndarray:
    """Accelerations (N, 2) in [m/s^2] towards the goals, ignoring everyone else.

    Desired velocity ``unit(goal - p) * min(v_max, sqrt(u_max * |goal - p|))``
    (a speed it can stop from within the distance left), tracked with gain
    ``gain`` [1/s] and clipped to ``|u| <= u_max``.
    """
    e = goals - P
    dist = np.linalg.norm(e, axis=1, keepdims=True)
    speed = np.minimum(v_max[:, None], np.sqrt(u_max[:, None] * dist))
    v_des = np.divide(e, dist, out=np.zeros_like(e), where=dist > 1e-9) * speed
    u = gain * (v_des - V)
    norm = np.linalg.norm(u, axis=1, keepdims=True)
    return u * np.minimum(1.0, u_max[:, None] / np.maximum(norm, 1e-12))


def episode(scene: mjcbf.Scene, use_filter: bool, method: str = "cbfvo") -> dict:
    """One episode of the greedy policy; returns contacts, success, mean correction."""
    world = mjcbf.World(scene)
    f = mjcbf.SafetyFilter(world, method)
    model, data = world.model, world.data
    monitor = ContactMonitor(model, world.agent_geoms, world.obstacle_geoms)
    ctrl = world.controlled
    u_max, v_max = world.param_array("u_max")[ctrl], world.param_array("v_max")[ctrl]
    corrections = []
    fallbacks = failures = joint = 0
    success = False
    for _ in range(scene.steps):
        _, P, V = world.read(data)
        nominal = greedy(P[ctrl], V[ctrl], world.goal[ctrl], u_max, v_max)
        if use_filter:
            U, diag = f.filter(data, nominal)
            corrections.append(diag.correction)
            fallbacks += diag.fallbacks
            failures += diag.qp_failures
            joint += diag.joint_resolved
        else:
            U = nominal
        f.apply(data, U)
        mujoco.mj_step(model, data)
        monitor.update(data)
        if np.all(world.at_goal(world.read(data)[1])[ctrl]):
            success = True
            break
    mujoco.mj_forward(model, data)
    monitor.update(data)
    rep = monitor.report
    return {"contacts": rep.collisions + rep.obstacle_collisions, "success": success,
            "correction": float(np.mean(corrections)) if corrections else 0.0,
            "time": float(data.time), "fallbacks": fallbacks, "failures": failures,
            "joint": joint,
            "agent_steps": len(corrections) * len(ctrl)}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10, help="number of seeds (0..N-1)")
    ap.add_argument("--scene", default="scenes/circle12.toml")
    ap.add_argument("--method", nargs="+", default=["cbfvo"],
                    help="one or more of cbfvo, cbf, hvo (a row each)")
    args = ap.parse_args(argv)
    base = mjcbf.load_scene(args.scene)
    configs = [None, *args.method]   # (None: without the filter)
    rows: dict[str | None, list[dict]] = {c: [] for c in configs}
    for seed in range(args.seeds):
        scene = mjcbf.load_scene(args.scene, seed=seed)  # the formation's noise follows the seed
        for method in configs:
            rows[method].append(episode(scene, method is not None, method or "cbfvo"))
    print(f"| {base.name}, greedy nominal, {args.seeds} seeds | contacts (total) | "
          f"runs with contacts | success | mean correction [m/s^2] | fallbacks / agent-steps | "
          f"QP failures (solved jointly) | mean episode time [s] |")
    print("|---|---|---|---|---|---|---|---|")
    for method in configs:
        r, use = rows[method], method is not None
        label = f"with {method} filter" if use else "without filter"
        correction = f"{np.mean([x['correction'] for x in r]):.3f}" if use else "-"
        fallbacks = _fallbacks(r) if use else "-"
        failures = (f"{sum(x['failures'] for x in r)} ({sum(x['joint'] for x in r)})"
                    if use else "-")
        print(f"| {label} | {sum(x['contacts'] for x in r)} | "
              f"{sum(x['contacts'] > 0 for x in r)}/{len(r)} | "
              f"{sum(x['success'] for x in r)}/{len(r)} | {correction} | {fallbacks} | "
              f"{failures} | {np.mean([x['time'] for x in r]):.2f} |")


def _fallbacks(rows: list[dict]) -> str:
    return f"{sum(x['fallbacks'] for x in rows)} / {sum(x['agent_steps'] for x in rows)}"


if __name__ == "__main__":
    main()
