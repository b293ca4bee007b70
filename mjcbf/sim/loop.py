"""The simulation loop: one run of a scene.

Each step reads one :class:`~mjcbf.state.Snapshot` of every agent's state
(:meth:`mjcbf.world.World.snapshot`, once per step): the recorder and the
optional ``on_step`` hook (the video) take it, and the controller computes
all commands of the next step from it and writes all of ``ctrl``
(simultaneous update); ``mj_step`` integrates and the
:class:`~mjcbf.sim.contacts.ContactMonitor` reads MuJoCo's contacts. Perturbations (:mod:`.perturbation`) and
deadlock handling (:mod:`.deadlock`) act through the controller's explicit
observation and reference hooks (:class:`mjcbf.controllers.base.Controller`).

Where the run allows it (:mod:`.stretch`: the exact solver and the
controller's whole step), the loop runs compiled stretches of steps and
then does each step's bookkeeping from their logs (:func:`run`'s
``after_step``, the same for both): the same results to the bit.
"""

from __future__ import annotations

import inspect
import time
from dataclasses import dataclass
from typing import Any, Callable

import mujoco
import numpy as np

from ..controllers import Controller, make_controller
from ..spec import Scene
from ..state import Snapshot
from ..tables.record import RECORD_DTYPES
from ..errors import MjcbfError
from ..world import World, require_scene
from . import deadlock, perturbation, stretch
from .contacts import ContactMonitor
from .metrics import RunRecord, compute_metrics
from .recorder import Recorder


@dataclass
class RunResult:
    """What :func:`run` returns.

    Attributes:
        metrics: The ``metrics.json`` document.
        trajectory: The ``trajectory.npz`` arrays.
        world: The world that ran (for rendering).
        controller: The method's controller (its ``stats``).
        monitor: The contact monitor (its ``report``).
    """

    metrics: dict[str, Any]
    trajectory: dict[str, np.ndarray]
    world: World
    controller: Controller
    monitor: ContactMonitor


_UNSTABLE = [int(w) for w in (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQPOS,
                              mujoco.mjtWarning.mjWARN_BADQVEL)]

StepHook = Callable[[World, mujoco.MjData, int, Snapshot], None]
"""``on_step(world, data, step, snapshot)``: called after every step with the
step's snapshot."""


def run(scene: Scene, *, use_callback: bool = False, progress: bool = False,
        on_step: StepHook | None = None, world: World | None = None,
        stretches: bool = True) -> RunResult:
    """Simulate a scene.

    Args:
        scene: The scene (see :func:`mjcbf.scenefile.load_scene`); its
            ``[record]`` table sets what is recorded.
        use_callback: Install the controller with ``mujoco.set_mjcb_control``
            and let ``mj_step`` call it (the result is identical).
        progress: Show a progress bar (only on a terminal).
        on_step: Called after every step as ``on_step(world, data, step, snapshot)``
            (``snapshot``: the state after the step, as the recorder and the
            next control step see it); a hook that takes three arguments is
            called as ``on_step(world, data, step)``.
        world: A world built from ``scene`` already (else one is built). A
            :class:`~mjcbf.world.World` that has been stepped (``data.time``
            not 0) is reset to the scene's start first, so a run always
            begins there; a world of another agent count is refused.
        stretches: Run the steps in compiled stretches where the run allows
            it (:mod:`.stretch`: the same results; ``False`` steps in Python).

    Returns:
        A :class:`RunResult`. Ctrl-C ends the run early with outcome
        ``interrupted`` (the result is still complete up to that step).
    """
    require_scene(scene)
    if world is None:
        world = World(scene)
    else:
        if world.n != len(scene.agents):
            raise MjcbfError(f"world: has {world.n} agents, the scene {scene.name!r} "
                             f"{len(scene.agents)}; pass a world built from this scene")
        if world.data.time != 0.0 and type(world).reset is World.reset:
            world.reset()   # (a second run of one world: from the start, as run(scene))
    model, data = world.model, world.data
    controller = make_controller(scene.method, world)
    deadlock.install(controller, scene)  # [deadlock]: rotates u_ref of stalled agents
    # [perturbation]: scales agent masses; noise, delay and forces around the controller.
    acting = perturbation.apply(scene, world, controller)
    rec = scene.table("record")
    monitor = ContactMonitor(model, world.agent_geoms, world.obstacle_geoms,
                             clearance_every=rec.clearance_every,  # type: ignore[attr-defined]
                             dim=world.dim)
    recorder = Recorder(world, rec.every, RECORD_DTYPES[rec.dtype])  # type: ignore[attr-defined]
    snap = world.snapshot(data)
    P = snap.P
    recorder.record(data, P, snap.V, monitor.in_contact, force=True)
    hook = _four_arguments(on_step) if on_step is not None else None
    episode_time = None
    steps = scene.steps
    bar = _progress(steps, progress, f"{scene.name} [{scene.method}]")
    path_length = np.zeros(world.n)
    diverged = interrupted = False
    # Stretches of compiled steps where the run allows them (.stretch).
    fast = stretches and stretch.applies(controller, acting, use_callback, on_step)
    scratch = mujoco.MjData(model) if fast else None
    if fast:
        controller.stats.setup_seconds += stretch.warm_up(controller, model, scratch)
    python_until = 0   # (steps up to this one are done one by one)
    warned = 0         # (stretches that MuJoCo warned in)
    t_wall = time.perf_counter()
    step = 0
    sim_time = float(data.time)

    def after_step(d: mujoco.MjData) -> bool:
        """The bookkeeping of step ``step`` from ``d`` as ``mj_step`` left it;
        True when the run ends here."""
        nonlocal sim_time, snap, P, episode_time, diverged, path_length
        sim_time = float(d.time)
        monitor.update(d)
        P_prev = P
        snap = world.snapshot(d)
        P = snap.P
        path_length += np.linalg.norm(P - P_prev, axis=1)
        at_goal = world.at_goal(P)
        done = bool(np.all(at_goal[world.controlled])) if len(world.controlled) else False
        last = step == steps or (done and scene.stop_at_goal) or \
            controller.stats.infeasible_stop
        recorder.record(d, P, snap.V, monitor.in_contact, force=last)
        if on_step is not None:
            hook(world, d, step, snap)
        if bar is not None:
            bar.update(1)
        if not np.all(np.isfinite(P)):
            diverged = True
            return True
        if done and episode_time is None:
            episode_time = float(d.time)
            if scene.stop_at_goal:
                return True
        return bool(controller.stats.infeasible_stop)

    if use_callback:
        mujoco.set_mjcb_control(acting)
    st, j_done = None, -1   # (the stretch being booked, its last booked step)
    try:
        while step < steps:
            if fast and step >= python_until and stretch.ready(controller):
                st, j_done = stretch.Stretch(controller, model, data), -1
                asked = min(stretch.LENGTH, steps - step)
                st.run(asked)
                if st.unstable:   # (a MuJoCo warning, e.g. a reset: these steps one by one)
                    st.rewind(-1)
                    python_until = step + st.n + 1
                    st = None
                    warned += 1
                    fast = warned < 2   # (warnings that recur: no more stretches)
                    continue
                if st.n == 0:   # (its first step leaves an agent to Python)
                    python_until = step + 1
                    st.hand_over()
                    st = None
                    continue
                ended, short = False, st.n < asked
                for j_done in range(st.n):
                    step += 1
                    if after_step(st.data_after(j_done, scratch)):
                        ended = True
                        break
                stop = ended or step == steps
                if stop:
                    st.rewind(j_done)
                st.account(j_done)
                if short and not stop:   # (the next step leaves an agent to Python)
                    python_until = step + 1
                    st.hand_over()
                st, j_done = None, -1
                if stop:
                    break
                continue
            step += 1
            if not use_callback:
                acting.act(data, snap)
            mujoco.mj_step(model, data)
            if any(data.warning[w].number > 0 for w in _UNSTABLE):
                # MuJoCo found the state at sim_time unstable and reset it (time
                # included): stop before that reset state is read.
                diverged = True
                break
            if after_step(data):
                break
    except KeyboardInterrupt:
        interrupted = True
        if st is not None:   # (as in Python: the step under way counted, data after it)
            if j_done >= 0:
                st.account(j_done)
            st.rewind(j_done)
    finally:
        if use_callback:
            mujoco.set_mjcb_control(None)
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - t_wall
    if not diverged:
        # mj_step detects contacts of the state it starts from, so the monitor
        # has seen every state but the final one: check that one too.
        mujoco.mj_forward(model, data)
        monitor.update(data, force_clearance=True)
        if recorder.t and recorder.t[-1] == float(data.time):
            recorder.contact[-1] = monitor.in_contact.copy()
    if interrupted and recorder.t[-1] != sim_time:
        recorder.record(data, *world.read(data)[1:], monitor.in_contact, force=True)
    traj = recorder.arrays()
    record = RunRecord(scene, world, controller, monitor, traj, episode_time, step,
                       sim_time, wall, path_length, diverged=diverged,
                       interrupted=interrupted)
    return RunResult(compute_metrics(record), traj, world, controller, monitor)


def _four_arguments(on_step: Callable) -> StepHook:
    """``on_step`` as a four-argument hook: one written for the earlier
    ``on_step(world, data, step)`` is called without the snapshot."""
    try:
        inspect.signature(on_step).bind(None, None, None, None)
    except TypeError:
        return lambda world, data, step, snap: on_step(world, data, step)
    except ValueError:  # (no signature: a builtin) pass all four
        pass
    return on_step


def _progress(total: int, enabled: bool, desc: str):
    if not enabled:
        return None
    import sys

    if not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="step", leave=False)
