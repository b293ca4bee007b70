"""Every per-run metric of ``metrics.json``, in one module.

:func:`compute_metrics` builds the document of a finished run: outcome,
safety (MuJoCo contacts, clearances, QP failures, fallbacks, ``h_c``),
timing, and these derived metrics:

* ``jerk_ms`` — mean squared jerk of the applied input, in [(m/s^3)^2] for
  the double integrator (its ``ctrl`` is the acceleration): finite
  differences of the recorded ``ctrl`` of consecutive steps divided by their
  time difference, ``|du|^2`` summed over an agent's actuators, averaged over
  controlled agents and steps. The first record (the zero ``ctrl`` before any
  step) is left out: it was never applied.
* ``jerk_rms_max`` — the largest per-agent RMS jerk, in [m/s^3].
* ``path_length_ratio_max`` — the largest per-agent path length over its
  straight start-goal distance (the mean is ``path_length_ratio``), from the
  recorded positions (exact with ``[record] every = 1``).
* ``stalled_agents``, ``stalled_at_end``, ``stall_time``, ``stall_events`` —
  the progress-based stall detector (:mod:`mjcbf.sim.stall`): no net progress
  toward the goal over a window, whatever the speed.
* ``deadlock`` — some controlled agent was slower than ``DEADLOCK_SPEED``
  (0.05 m/s) for ``DEADLOCK_SECONDS`` (5 s) without a break while outside its
  goal tolerance; ``deadlock_agents`` counts such agents and
  ``deadlock_time`` is the first instant one was detected (s, or ``None``).
* ``compute_us_per_agent_step`` — total controller wall time over all
  controlled agent-steps, in [us] (``controller_time_us`` gives per-step
  mean and p95).
* ``outcome`` — how the run ended, one of :data:`OUTCOMES`, and
  ``outcome_reason`` — the same in words (which agents, at what time).
* ``provenance`` — mjcbf's version and commit, dependency versions, Python,
  platform; ``agent_params`` — each agent's resolved parameters, grouped.
* ``floor_contacts`` — in a 3-D scene, onsets of an agent's true geometry
  touching the floor plane after it had left it (a sphere agent flying into
  the floor, a quadrotor landing or crashing; the initial rest on the floor
  is not one; :class:`mjcbf.sim.contacts.ContactMonitor`); ``None`` in a
  planar scene, where agents never leave their plane.
* ``quadrotor`` — tracking error, tilt and crashes of a run with
  quadrotors, ``None`` otherwise (:func:`mjcbf.vehicles.quadrotor.quadrotor_metrics`).
* every metric registered in :data:`METRICS` (plug-ins), under its name.

Non-finite numbers are written as the strings ``"inf"``, ``"-inf"``,
``"nan"`` (:func:`mjcbf.rundir.json_safe`); ``None`` means "not defined".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import mujoco
import numpy as np

from ..errors import MjcbfError
from ..registry import Registry
from ..spec import Scene
from ..world import World
from .contacts import ContactMonitor
from .provenance import provenance
from .stall import stall_report

OUTCOMES = ("success", "timeout", "deadlock", "infeasible", "diverged", "interrupted")
"""``success``: every controlled agent reached its goal; ``timeout``: the
duration ran out; ``deadlock``: it ran out with stalled agents (``deadlock``);
``infeasible``: the method stopped on an infeasible QP (hVO); ``diverged``:
MuJoCo reported an unstable simulation; ``interrupted``: stopped by Ctrl-C."""

DEADLOCK_SPEED = 0.05
"""Speed below which an agent counts as stopped, in [m/s]."""
DEADLOCK_SECONDS = 5.0
"""How long a stop outside the goal must last to be a deadlock, in [s]."""


def agent_actuators(model: mujoco.MjModel, n: int) -> list[np.ndarray]:
    """Actuator ids of each agent (namescope ``agent<i>/``), list of n arrays."""
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, j) or ""
             for j in range(model.nu)]
    return [np.array([j for j, s in enumerate(names) if s.startswith(f"agent{i}/")],
                     dtype=np.int64) for i in range(n)]


def jerk(t: np.ndarray, ctrl: np.ndarray, actuators: list[np.ndarray]
         ) -> np.ndarray:
    """Squared jerk per step and agent, shape (T-2, n), from recorded inputs.

    Args:
        t: Record times (T,), in [s]; ``t[0]`` is the initial state.
        ctrl: Recorded ``ctrl`` (T, nu); row ``k >= 1`` was applied in step ``k``.
        actuators: Actuator ids of each agent considered.
    """
    if len(t) < 3 or not actuators:
        return np.zeros((max(len(t) - 2, 0), len(actuators)))
    dt = np.diff(t[1:])[:, None]
    du = np.diff(ctrl[1:], axis=0) / np.where(dt > 0, dt, np.inf)
    return np.stack([np.sum(du[:, a] ** 2, axis=1) for a in actuators], axis=1)


def deadlocked(t: np.ndarray, vel: np.ndarray, pos: np.ndarray, goal: np.ndarray,
               tol: np.ndarray, speed: float = DEADLOCK_SPEED,
               seconds: float = DEADLOCK_SECONDS) -> tuple[np.ndarray, float | None]:
    """Which agents stalled outside their goal for ``seconds``.

    Args:
        t: Times (T,), in [s].
        vel, pos: Velocities and positions (T, n, 2).
        goal: Goals (n, 2); tol: goal tolerances (n,), in [m].

    Returns:
        ``(mask (n,), first detection time or None)``.
    """
    stopped = (np.linalg.norm(vel, axis=2) < speed) & \
        (np.linalg.norm(pos - goal[None], axis=2) > tol[None])
    n = stopped.shape[1] if stopped.ndim == 2 else 0
    mask = np.zeros(n, dtype=bool)
    first: float | None = None
    for a in range(n):
        start = None
        for k in range(len(t)):
            if stopped[k, a]:
                start = t[k] if start is None else start
                if t[k] - start >= seconds - 1e-9:
                    mask[a] = True
                    first = t[k] if first is None else min(first, t[k])
                    break
            else:
                start = None
    return mask, (float(first) if first is not None else None)


def extra_metrics(scene, world, controller, trajectory: dict[str, np.ndarray]
                  ) -> dict[str, Any]:
    """Smoothness, path, deadlock and compute metrics (module docstring)."""
    ctrl_ids = world.controlled
    t = np.asarray(trajectory["t"])
    acts = agent_actuators(world.model, world.n)
    j2 = jerk(t, np.asarray(trajectory["ctrl"]), [acts[i] for i in ctrl_ids])
    pos = np.asarray(trajectory["pos"])[:, ctrl_ids]
    vel = np.asarray(trajectory["vel"])[:, ctrl_ids]
    start = np.array([scene.agents[i].position for i in ctrl_ids]).reshape(-1, world.dim)
    goal = world.goal[ctrl_ids]
    length = np.sum(np.linalg.norm(np.diff(pos, axis=0), axis=2), axis=0) if len(pos) > 1 \
        else np.zeros(len(ctrl_ids))
    straight = np.maximum(np.linalg.norm(goal - start, axis=1), 1e-9)
    tol = np.array([world.params[i].goal_tolerance for i in ctrl_ids])
    mask, first = deadlocked(t, vel, pos, goal, tol)
    stall = stall_report(t, pos, goal, tol, ctrl_ids)
    st = controller.stats
    total_us = float(np.sum(st.step_seconds)) * 1e6
    return {
        "jerk_ms": float(j2.mean()) if j2.size else 0.0,
        "jerk_rms_max": float(np.sqrt(j2.mean(axis=0)).max()) if j2.size else 0.0,
        "path_length_ratio_max": float((length / straight).max()) if len(ctrl_ids) else None,
        "deadlock": bool(mask.any()),
        "deadlock_agents": int(mask.sum()),
        "deadlock_time": first,
        "compute_us_per_agent_step": total_us / st.agent_steps if st.agent_steps else 0.0,
        **stall,
    }


@dataclass
class RunRecord:
    """What a finished run leaves for its metrics.

    Attributes:
        scene, world: What ran. controller: The method's controller (its
            ``stats``). monitor: The contact monitor (its ``report``).
        trajectory: The ``trajectory.npz`` arrays.
        episode_time: When every controlled agent was at its goal [s], or None.
        steps: Steps simulated. sim_time: Simulated time [s]. wall: Wall time [s].
        path_length: Distance travelled by each agent (N,), in [m].
        diverged: MuJoCo reported an unstable simulation.
        interrupted: Stopped by Ctrl-C.
    """

    scene: Scene
    world: World
    controller: Any
    monitor: ContactMonitor
    trajectory: dict[str, np.ndarray]
    episode_time: float | None
    steps: int
    sim_time: float
    wall: float
    path_length: np.ndarray
    diverged: bool = False
    interrupted: bool = False


Metric = Callable[[RunRecord], Any]
METRICS: Registry[Metric] = Registry(
    "metric", "mjcbf.metrics",
    {"quadrotor": "mjcbf.vehicles.quadrotor:quadrotor_metrics"}, field="metric")
"""Extra metrics: ``fn(record: RunRecord) -> JSON value``, stored in
``metrics.json`` under the registered name; numeric ones also get a column
(mean over the runs) in sweep tables (:mod:`mjcbf.experiments.tables`)."""


def _stat_us(values, scale: float = 1e6) -> dict[str, float]:
    arr = np.asarray(values, dtype=float) * scale
    if arr.size == 0:
        return {"mean": 0.0, "p95": 0.0}
    return {"mean": float(arr.mean()), "p95": float(np.percentile(arr, 95))}


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _agents(world: World, ids) -> str:
    names = [world.scene.agents[i].name or f"agent {i}" for i in ids]
    return ", ".join(names[:5]) + (f" and {len(names) - 5} more" if len(names) > 5 else "")


def outcome(r: RunRecord, deadlock: bool, deadlock_time: float | None
            ) -> tuple[str, str]:
    """``(outcome, reason)`` of a run (:data:`OUTCOMES`). A run that did not
    reach every goal is a ``deadlock`` if the speed-based metric flagged one
    (``deadlock``) or agents were stalled (no progress, :mod:`.stall`) at the end."""
    w = r.world
    st = r.controller.stats
    if r.interrupted:
        return "interrupted", f"interrupted at t = {r.sim_time:.2f} s"
    if r.diverged:
        return "diverged", (f"MuJoCo reported an unstable simulation at t = {r.sim_time:.2f} s "
                            "(the state was reset; the run stops there)")
    if st.infeasible_stop:
        who = f" of {_agents(w, st.infeasible_agents)}" if st.infeasible_agents else ""
        return "infeasible", f"the exact QP{who} had no solution at t = {r.sim_time:.2f} s"
    if r.episode_time is not None:
        return "success", (f"every controlled agent reached its goal at "
                           f"t = {r.episode_time:.2f} s")
    P = np.asarray(r.trajectory["pos"][-1], dtype=float)
    dist = np.linalg.norm(P - w.goal, axis=1)
    tol = w.param_array("goal_tolerance")
    away = [int(i) for i in w.controlled if dist[i] > tol[i]]
    worst = max(away, key=lambda i: dist[i]) if away else None
    detail = (f"{len(away)} of {len(w.controlled)} agents not at their goal"
              + (f", farthest {_agents(w, [worst])} {dist[worst]:.2f} m away" if away else ""))
    if deadlock:
        since = "" if deadlock_time is None else f" from t = {deadlock_time:.2f} s"
        return "deadlock", f"stalled agents{since}; at t = {r.sim_time:.2f} s {detail}"
    return "timeout", f"the duration ran out at t = {r.sim_time:.2f} s; {detail}"


def agent_params(world: World) -> list[dict[str, Any]]:
    """Each agent's resolved parameters, agents with equal parameters grouped:
    ``[{"agents": [i, ...], "dynamics": name, "params": {...}}, ...]``."""
    groups: dict[str, dict[str, Any]] = {}
    for doc in world.agent_params_doc():
        key = repr((doc["dynamics"], sorted(doc["params"].items())))
        g = groups.setdefault(key, {"agents": [], "dynamics": doc["dynamics"],
                                    "params": doc["params"]})
        g["agents"].append(doc["agent"])
    return list(groups.values())


CONSTRUCTIVE_BARRIERS = frozenset({"sampled", "bicycle"})
"""Barrier modes whose rows hold between the control instants too (the
sampled-data barriers, exact under the zero-order hold): with them a run
with every exact QP solved and ``min_h_c >= 0`` is safe by construction
(``docs/safety.md``); the others hold at the instants only."""


def barrier_modes(world, controller) -> list[str] | None:
    """The braking barrier each vehicle group with controlled agents used
    (:func:`mjcbf.controllers.cbfvo.barrier.barrier_of_groups`: ``"sampled"``,
    ``"bicycle"``, ``"stopping"`` or ``"continuous"``), sorted and unique;
    ``None`` for a method without one."""
    modes = getattr(controller, "modes", None)
    if modes is None:
        return None
    used = {m for g, m in zip(world.groups, modes) if np.any(~world.passive[g.index])}
    return sorted(used)


def compute_metrics(r: RunRecord) -> dict[str, Any]:
    """The ``metrics.json`` document of a finished run (see the README)."""
    scene, world, st, rep = r.scene, r.world, r.controller.stats, r.monitor.report
    start = np.array([a.position for a in scene.agents])
    straight = np.linalg.norm(world.goal - start, axis=1)
    ctrl = world.controlled
    ratio = r.path_length[ctrl] / np.maximum(straight[ctrl], 1e-9) if len(ctrl) \
        else np.zeros(0)
    m: dict[str, Any] = {
        "scene": scene.name, "method": scene.method, "seed": scene.seed,
        "dynamics": scene.dynamics, "agents": world.n, "controlled_agents": int(len(ctrl)),
        "obstacles": len(scene.obstacles), "timestep": scene.timestep,
        "success": r.episode_time is not None, "episode_time": r.episode_time,
        "sim_time": r.sim_time, "steps": r.steps,
        "collisions": rep.collisions, "obstacle_collisions": rep.obstacle_collisions,
        "min_clearance": _finite(rep.min_clearance),
        "min_obstacle_clearance": _finite(rep.min_obstacle_clearance),
        "floor_contacts": rep.floor_contacts,
        "qp_solves": st.qp_solves,
        "closed_form_solves": int(getattr(r.controller, "closed_form_solves", 0)),
        "exact_solves": st.exact_solves,
        "qp_failures": st.qp_failures, "qp_conflicts": st.qp_conflicts,
        "joint_resolved": st.joint_resolved, "joint_failed": st.joint_failed,
        "joint_infeasible": st.joint_infeasible,
        "fallback_relaxed": st.fallback_relaxed, "joint_relaxed": st.joint_relaxed,
        "fallback_brake": st.fallback_brake, "hard_row_violations": st.hard_row_violations,
        "infeasible_stop": st.infeasible_stop, "min_h_c": _finite(st.min_h_c),
        "barrier_modes": barrier_modes(world, r.controller),
        "negative_h_c_steps": st.negative_h_c_steps, "diverged": r.diverged,
        "controller_time_us": _stat_us(st.per_agent_step_us(), 1.0),
        "controller_setup_s": st.setup_seconds, "qp_time_us": _stat_us(st.solve_seconds),
        "stretch_steps": st.stretch_steps,
        "path_length_ratio": float(ratio.mean()) if ratio.size else None,
        "wall_time_s": r.wall,
        "contact_events": [[e.time, e.a, e.b] for e in rep.events[:1000]],
        "params": {k: (str(v) if isinstance(v, float) and not math.isfinite(v) else v)
                   for k, v in scene.params.__dict__.items()},
        "versions": {"mujoco": mujoco.__version__,
                     "python": provenance()["python"]},
    }
    m.update(extra_metrics(scene, world, r.controller, r.trajectory))
    stalled = m["deadlock"] or m["stalled_at_end"] > 0
    first = min((x for x in (m["deadlock_time"], m["stall_time"]) if x is not None), default=None)
    m["outcome"], m["outcome_reason"] = outcome(r, stalled, first)
    m["interrupted"] = r.interrupted
    m["provenance"] = provenance()
    m["agent_params"] = agent_params(world)
    for name, fn in METRICS.items():
        if name in m:   # (a plug-in must not replace a built-in number: collisions, min_h_c)
            raise MjcbfError(f"metrics: the plug-in metric {name!r} has the name of a built-in "
                             f"metrics.json key; give its entry point another name")
        m[name] = fn(r)
    return m
