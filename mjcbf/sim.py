"""The simulation loop: one run of a scene, its metrics and its trajectory.

Each step: the controller reads every agent's state from ``MjData`` and writes
all of ``ctrl`` (one snapshot, simultaneous update), ``mj_step`` integrates,
the :class:`~mjcbf.contacts.ContactMonitor` reads MuJoCo's contacts, and the
recorder stores the state.
"""

from __future__ import annotations

import json
import math
import platform
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import mujoco
import numpy as np

from . import deadlock, perturbation
from .contacts import ContactMonitor
from .controllers import Controller, make_controller
from .rundir import json_default, write_run_dir
from .version import __version__
from .metrics import extra_metrics
from .spec import Scene
from .world import World


@dataclass
class RunResult:
    """What :func:`run` returns.

    Attributes:
        metrics: The ``metrics.json`` document.
        trajectory: The ``trajectory.npz`` arrays.
        world: The world that ran (for rendering).
        controller: The controller (its ``stats``).
        monitor: The contact monitor (its ``report``).
    """

    metrics: dict[str, Any]
    trajectory: dict[str, np.ndarray]
    world: World
    controller: Controller
    monitor: ContactMonitor


class Recorder:
    """Stores the trajectory, every ``every``-th step, as ``dtype``."""

    def __init__(self, world: World, every: int = 1, dtype=np.float64):
        self.world = world
        self.every = max(1, int(every))
        self.dtype = dtype
        self.t: list[float] = []
        self.pos: list[np.ndarray] = []
        self.vel: list[np.ndarray] = []
        self.qpos: list[np.ndarray] = []
        self.ctrl: list[np.ndarray] = []
        self.contact: list[np.ndarray] = []
        self._count = 0

    def record(self, data: mujoco.MjData, P: np.ndarray, V: np.ndarray,
               in_contact: np.ndarray, force: bool = False) -> None:
        if self._count % self.every == 0 or force:
            self.t.append(float(data.time))
            self.pos.append(P.astype(self.dtype))
            self.vel.append(V.astype(self.dtype))
            self.qpos.append(data.qpos.astype(self.dtype))
            self.ctrl.append(data.ctrl.astype(self.dtype))
            self.contact.append(in_contact.copy())
        self._count += 1

    def arrays(self) -> dict[str, np.ndarray]:
        w = self.world
        return {
            "t": np.asarray(self.t), "pos": np.stack(self.pos), "vel": np.stack(self.vel),
            "radius": w.radius.copy(), "goal": w.goal.copy(), "passive": w.passive.copy(),
            "qpos": np.stack(self.qpos), "ctrl": np.stack(self.ctrl),
            "contact": np.stack(self.contact),
        }


_UNSTABLE = [int(w) for w in (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQPOS,
                              mujoco.mjtWarning.mjWARN_BADQVEL)]

StepHook = Callable[[World, mujoco.MjData, int], None]


def run(scene: Scene, *, use_callback: bool = False, record_every: int = 1,
        record_dtype=np.float64, progress: bool = False,
        on_step: StepHook | None = None, world: World | None = None) -> RunResult:
    """Simulate a scene.

    Args:
        scene: The scene (see :func:`mjcbf.scene.load_scene`).
        use_callback: Install the controller with ``mujoco.set_mjcb_control``
            and let ``mj_step`` call it (the result is identical).
        record_every: Keep every n-th step of the trajectory (metrics are
            always computed from every step).
        record_dtype: Storage type of the recorded trajectory.
        progress: Show a progress bar (only on a terminal).
        on_step: Called after every step as ``on_step(world, data, step)``.
        world: A world built from ``scene`` already (else one is built).

    Returns:
        A :class:`RunResult`.
    """
    world = world if world is not None else World(scene)
    model, data = world.model, world.data
    controller = make_controller(scene.method, world)
    deadlock.install(controller, scene)  # [deadlock]: rotates u_ref of stalled agents
    # [perturbation]: scales agent masses, wraps the controller (noise, delay, forces).
    controller = perturbation.apply(scene, world, controller)
    rec = scene.tables["record"].to_document() if "record" in scene.tables else None
    if rec:
        record_every, record_dtype = rec["every"], np.dtype(rec["dtype"]).type
    monitor = ContactMonitor(model, world.agent_geoms, world.obstacle_geoms,
                             clearance_every=rec["clearance_every"] if rec else 1)
    recorder = Recorder(world, record_every, record_dtype)
    _, P, V = world.read(data)
    recorder.record(data, P, V, monitor.in_contact, force=True)
    episode_time = None
    steps = scene.steps
    bar = _progress(steps, progress, f"{scene.name} [{scene.method}]")
    path_length = np.zeros(world.n)
    diverged = False
    t_wall = time.perf_counter()
    step = 0
    if use_callback:
        mujoco.set_mjcb_control(controller)
    try:
        for step in range(1, steps + 1):
            if not use_callback:
                controller(model, data)
            mujoco.mj_step(model, data)
            if any(data.warning[w].number > 0 for w in _UNSTABLE):
                # MuJoCo found the simulation unstable and reset the state:
                # stop before that reset state is read as contacts.
                diverged = True
                break
            monitor.update(data)
            P_prev = P
            _, P, V = world.read(data)
            path_length += np.linalg.norm(P - P_prev, axis=1)
            at_goal = world.at_goal(P)
            done = bool(np.all(at_goal[world.controlled])) if len(world.controlled) else False
            last = step == steps or (done and scene.stop_at_goal) or \
                controller.stats.infeasible_stop
            recorder.record(data, P, V, monitor.in_contact, force=last)
            if on_step is not None:
                on_step(world, data, step)
            if bar is not None:
                bar.update(1)
            if not np.all(np.isfinite(P)):
                diverged = True
                break
            if done and episode_time is None:
                episode_time = float(data.time)
                if scene.stop_at_goal:
                    break
            if controller.stats.infeasible_stop:
                break
    finally:
        if use_callback:
            mujoco.set_mjcb_control(None)
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - t_wall
    traj = recorder.arrays()
    metrics = compute_metrics(scene, world, controller, monitor, episode_time, step,
                              float(data.time), wall, path_length, diverged=diverged)
    metrics.update(extra_metrics(scene, world, controller, traj))
    return RunResult(metrics, traj, world, controller, monitor)


def _progress(total: int, enabled: bool, desc: str):
    if not enabled:
        return None
    import sys

    if not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="step", leave=False)


def _stat_us(values: list[float] | np.ndarray, scale: float = 1e6) -> dict[str, float]:
    arr = np.asarray(values, dtype=float) * scale
    if arr.size == 0:
        return {"mean": 0.0, "p95": 0.0}
    return {"mean": float(arr.mean()), "p95": float(np.percentile(arr, 95))}


def compute_metrics(scene: Scene, world: World, controller: Controller,
                    monitor: ContactMonitor, episode_time: float | None, steps: int,
                    sim_time: float, wall: float, path_length: np.ndarray,
                    diverged: bool = False) -> dict[str, Any]:
    """The ``metrics.json`` document of a run (see the README for each key)."""
    st = controller.stats
    rep = monitor.report
    start = np.array([a.position for a in scene.agents])
    straight = np.linalg.norm(world.goal - start, axis=1)
    ctrl = world.controlled
    ratio = path_length[ctrl] / np.maximum(straight[ctrl], 1e-9) if len(ctrl) else np.zeros(0)

    def finite(x: float) -> float | None:
        return float(x) if math.isfinite(x) else None

    return {
        "scene": scene.name,
        "method": scene.method,
        "seed": scene.seed,
        "dynamics": scene.dynamics,
        "agents": world.n,
        "controlled_agents": int(len(ctrl)),
        "obstacles": len(scene.obstacles),
        "timestep": scene.timestep,
        "success": episode_time is not None,
        "episode_time": episode_time,
        "sim_time": sim_time,
        "steps": steps,
        "collisions": rep.collisions,
        "obstacle_collisions": rep.obstacle_collisions,
        "min_clearance": finite(rep.min_clearance),
        "min_obstacle_clearance": finite(rep.min_obstacle_clearance),
        "qp_solves": st.qp_solves,
        "closed_form_solves": int(getattr(controller, "closed_form_solves", 0)),
        "qp_failures": st.qp_failures,
        "fallback_relaxed": st.fallback_relaxed,
        "fallback_brake": st.fallback_brake,
        "hard_row_violations": st.hard_row_violations,
        "infeasible_stop": st.infeasible_stop,
        "min_h_c": finite(st.min_h_c),
        "negative_h_c_steps": st.negative_h_c_steps,
        "diverged": diverged,
        "controller_time_us": _stat_us(st.per_agent_step_us(), 1.0),
        "controller_setup_s": st.setup_seconds,
        "qp_time_us": _stat_us(st.solve_seconds),
        "path_length_ratio": float(ratio.mean()) if ratio.size else None,
        "wall_time_s": wall,
        "contact_events": [[e.time, e.a, e.b] for e in rep.events[:1000]],
        "params": {k: (v if math.isfinite(v) else str(v))
                   for k, v in scene.params.__dict__.items()},
        "versions": {"mujoco": mujoco.__version__, "python": platform.python_version()},
    }


# ---------------------------------------------------------------------------
# Writing a run directory (mjcbf.rundir: whole or not at all, never over a
# file mjcbf did not write).


def write_run(result: RunResult, scene: Scene, out: str | Path,
              extra_files: dict[str, Callable[[Path], None]] | None = None) -> Path:
    """Write ``metrics.json``, ``trajectory.npz`` and ``scene.json`` into ``out``
    (see :mod:`mjcbf.rundir` for what is refused)."""
    files: dict[str, Callable[[Path], None]] = {
        "metrics.json": lambda p: p.write_text(json.dumps(result.metrics, indent=2) + "\n"),
        "trajectory.npz": lambda p: np.savez_compressed(p, **result.trajectory),
        "scene.json": lambda p: p.write_text(json.dumps(scene.to_document(), indent=2,
                                                        default=json_default) + "\n"),
    }
    files.update(extra_files or {})
    return write_run_dir(out, files, version=__version__)
