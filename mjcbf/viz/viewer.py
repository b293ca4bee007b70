"""``mjcbf view SCENE``: MuJoCo's interactive viewer with the controller live.

The viewer is MuJoCo's passive viewer (``mujoco.viewer.launch_passive``) and
the loop is :func:`run_viewer`: at every step it calls the controller and
``mj_step``, keeping simulation time with wall time (slower than real time
when the controller cannot keep up), and at every frame it draws the agents'
trails into the viewer's ``user_scn`` and syncs. The window opens on the
framing of the videos (:func:`~mjcbf.viz.render.camera.framing_camera`): a
top-down view of a planar scene (:class:`~mjcbf.viz.render.camera.TopCamera`),
an oblique view of a scene in space
(:class:`~mjcbf.viz.render.camera.SwarmCamera`), with the goal markers (MJCF
sites) shown; trails of agents in space are drawn through their centres. Stepping ends with the scene's duration; the window stays open
until it is closed. The space bar pauses and resumes; Ctrl-C closes the
window (exit status 130).

Needs a display (GLFW); without one, :func:`view` raises a one-line
:class:`~mjcbf.errors.MjcbfError`. The pieces that take a ``MjvScene``,
``MjvCamera`` or ``MjvOption`` work headless.
"""

from __future__ import annotations

import math
import os
import threading
import time
import warnings
from collections import deque
from typing import Callable

import mujoco
import numpy as np

from ..errors import MjcbfError
from ..world import World

TRAIL_SECONDS = 3.0
"""Length of the trails, in [s] of simulation time (as in videos)."""

TRAIL_RATE = 15.0
"""Trail points per second of simulation time, in [1/s]."""

TRAIL_WIDTH = 2.0
"""Width of the trail lines, in [px]."""

TRAIL_FLOOR = np.array([0.95, 0.95, 0.95, 1.0], dtype=np.float32)  # trails fade to this

FRAME_SECONDS = 1.0 / 60.0
"""Wall time between two syncs of the window, in [s]."""

_TIME_EPS = 1e-9  # [s]
_ZERO3 = np.zeros(3)
_EYE9 = np.eye(3).ravel()


# -- headless pieces ---------------------------------------------------------------


def frame_camera(cam: mujoco.MjvCamera, world: World, size: tuple[int, int],
                 margin: float = 1.15) -> mujoco.MjvCamera:
    """Point the free camera ``cam`` at the whole scene, as the videos do.

    A planar scene is seen straight down, every start, goal and obstacle in
    view of a (width, height) ``size`` [px] viewport (:meth:`TopCamera.framing`);
    a 3-D one obliquely, its starts and goals in view
    (:meth:`SwarmCamera.framing`). Returns ``cam``.
    """
    from .render.camera import framing_camera

    w, h = size
    top = framing_camera(world, (max(int(w), 1), max(int(h), 1)), margin).mjv_camera()
    cam.type = top.type
    cam.fixedcamid = -1
    cam.trackbodyid = -1
    cam.lookat[:] = top.lookat
    cam.distance = top.distance
    cam.azimuth = top.azimuth
    cam.elevation = top.elevation
    return cam


def show_goals(opt: mujoco.MjvOption, model: mujoco.MjModel) -> mujoco.MjvOption:
    """Turn on the site groups of the goal markers (sites ``goal<i>``) in ``opt``."""
    site = mujoco.mjtObj.mjOBJ_SITE
    for k in range(model.nsite):
        name = mujoco.mj_id2name(model, site, k) or ""
        if name.startswith("goal"):
            opt.sitegroup[int(model.site_group[k])] = 1
    return opt


def agent_colours(world: World) -> np.ndarray:
    """Colour (N, 4) float32 of every agent: the rgba of its first geom."""
    model = world.model
    return np.array([model.geom_rgba[g[0]] if len(g) else (0, 0, 0, 1)
                     for g in world.agent_geoms], dtype=np.float32)


class Trails:
    """Recent positions of every agent, for trails ``seconds`` long.

    Keeps the first position of every ``1 / rate`` interval of simulation time
    (as the trails of videos, :class:`~mjcbf.viz.render.frames.FrameSampler`).
    """

    def __init__(self, seconds: float = TRAIL_SECONDS, rate: float = TRAIL_RATE):
        self.seconds = float(seconds)
        self.rate = float(rate)
        self._history: deque[tuple[float, np.ndarray]] = deque()
        self._last_bin: int | None = None

    def clear(self) -> None:
        self._history.clear()
        self._last_bin = None

    def _bin(self, t: float) -> int:
        return int(math.floor(t * self.rate + _TIME_EPS))

    def due(self, t: float) -> bool:
        """Whether a position at time ``t`` [s] would be kept by :meth:`add`."""
        return self._last_bin is None or self._bin(t) > self._last_bin

    def add(self, t: float, P: np.ndarray) -> None:
        """Positions ``P`` (N, d) [m] at time ``t`` [s], if :meth:`due`."""
        if self.due(t):
            self._history.append((float(t), np.array(P, dtype=float)))
            self._last_bin = self._bin(t)

    def points(self, t: float, P: np.ndarray) -> np.ndarray:
        """The trail (L, N, d) [m] at time ``t`` [s]: kept positions of the last
        ``seconds``, oldest first, then the current positions ``P`` (N, d)."""
        while self._history and self._history[0][0] < t - self.seconds - _TIME_EPS:
            self._history.popleft()
        return np.stack([p for _, p in self._history] + [np.asarray(P, dtype=float)])


def draw_trails(scn: mujoco.MjvScene, trail: np.ndarray, rgba: np.ndarray,
                width: float = TRAIL_WIDTH, z: float = 0.02) -> int:
    """Append the trail (L, N, d) [m] to ``scn`` as line segments; returns how many.

    Segment ``k`` of agent ``i`` joins points ``k`` and ``k + 1``: planar
    points (``d`` = 2) at height ``z`` [m] (just above the floor: agents and
    goal markers draw over it), points in space (``d`` = 3) where they are;
    its colour fades from the floor's (oldest) to ``rgba[i]`` (N, 4) (newest).
    Segments of an agent that did not move are skipped; geoms beyond
    ``scn.maxgeom`` are dropped. ``width`` is in [px].
    """
    trail = np.asarray(trail, dtype=float)
    L, n = trail.shape[0], trail.shape[1]
    if L < 2 or n == 0:
        return 0
    pts = np.empty((L, n, 3))
    if trail.shape[2] == 3:
        pts[...] = trail
    else:
        pts[..., :2] = trail
        pts[..., 2] = z
    # Fade towards the floor colour rather than alpha, as the videos do.
    f = (np.arange(1, L) / (L - 1))[:, None, None]
    colour = (TRAIL_FLOOR + f * (np.asarray(rgba, dtype=np.float32)[None] - TRAIL_FLOOR))
    colour = colour.astype(np.float32)
    colour[..., 3] = 1.0
    seg, agent = np.nonzero(np.any(trail[1:] != trail[:-1], axis=2))
    room = max(scn.maxgeom - scn.ngeom, 0)
    count = min(len(seg), room)
    line = mujoco.mjtGeom.mjGEOM_LINE
    decor = int(mujoco.mjtCatBit.mjCAT_DECOR)
    start = scn.ngeom
    for j, (k, i) in enumerate(zip(seg[:count].tolist(), agent[:count].tolist())):
        g = scn.geoms[start + j]
        mujoco.mjv_initGeom(g, line, _ZERO3, _ZERO3, _EYE9, colour[k, i])
        mujoco.mjv_connector(g, line, width, pts[k, i], pts[k + 1, i])
        g.category = decor
    scn.ngeom = start + count
    return count


# -- the loop -----------------------------------------------------------------------


class PauseKey:
    """The space bar pauses and resumes stepping (the viewer's own Pause button
    is for its own physics loop, which a passive viewer does not run).

    Pass it as ``key_callback`` of ``mujoco.viewer.launch_passive``; it is
    called on the window's thread with GLFW key codes.
    """

    SPACE = 32  # GLFW_KEY_SPACE

    def __init__(self) -> None:
        self.paused = False

    def __call__(self, key: int) -> None:
        if key == self.SPACE:
            self.paused = not self.paused


def run_viewer(handle, world: World, controller: Callable, *, steps: int,
               trail_seconds: float = TRAIL_SECONDS, pause: PauseKey | None = None,
               clock: Callable[[], float] = time.perf_counter,
               sleep: Callable[[float], None] = time.sleep) -> int:
    """Step ``world`` with ``controller`` at real time while ``handle`` is open.

    Args:
        handle: A ``mujoco.viewer.Handle`` (or anything with its ``lock``,
            ``sync``, ``is_running``, ``user_scn``, ``cam``, ``opt`` and
            ``viewport``).
        world: The world; its ``data`` is what the viewer shows.
        controller: Called as ``controller(model, data)`` before every step.
        steps: Steps to simulate; afterwards the last state stays on screen.
        trail_seconds: Length of the trails, in [s] of simulation time.
        pause: While ``pause.paused``, nothing is stepped.
        clock, sleep: Wall time in [s], and waiting (for tests).

    Returns:
        The number of steps simulated. Ctrl-C (``KeyboardInterrupt``) passes
        through; the caller closes the viewer.
    """
    model, data = world.model, world.data
    trails = Trails(trail_seconds)
    rgba = agent_colours(world)
    with handle.lock():
        show_goals(handle.opt, model)
        frame_camera(handle.cam, world, _viewport_size(handle))
    step = 0
    wall0, sim0, last_t = clock(), float(data.time), float(data.time)
    while handle.is_running():
        frame_start = clock()
        with handle.lock():
            if data.time < last_t:  # reset from the viewer's UI: the scene's start
                world.reset()
                trails.clear()
                step = 0
                wall0, sim0 = frame_start, float(data.time)
            if pause is not None and pause.paused:
                wall0, sim0 = frame_start, float(data.time)  # resume without a jump
            target = sim0 + (frame_start - wall0)
            while step < steps and data.time < target - _TIME_EPS \
                    and not controller_stopped(controller):
                if trails.due(data.time):
                    trails.add(data.time, world.read(data)[1])
                controller(model, data)
                mujoco.mj_step(model, data)
                step += 1
                if clock() - frame_start > FRAME_SECONDS:
                    # Slower than real time: carry on from here, in slow motion.
                    wall0, sim0 = clock(), float(data.time)
                    break
            last_t = float(data.time)
            P = world.read(data)[1]
            handle.user_scn.ngeom = 0
            draw_trails(handle.user_scn, trails.points(data.time, P), rgba)
        handle.sync()
        sleep(max(0.0, FRAME_SECONDS - (clock() - frame_start)))
    return step


def controller_stopped(controller) -> bool:
    """Whether ``controller`` ended the episode (a method that stops on infeasibility)."""
    stats = getattr(controller, "stats", None)
    return bool(getattr(stats, "infeasible_stop", False))


def _viewport_size(handle) -> tuple[int, int]:
    """(width, height) [px] of the viewer's 3D viewport; 4:3 before it is known."""
    vp = getattr(handle, "viewport", None)
    if vp is not None and vp.width > 0 and vp.height > 0:
        return int(vp.width), int(vp.height)
    return (1200, 900)


# -- opening the window ---------------------------------------------------------------


def check_display() -> None:
    """A one-line :class:`MjcbfError` unless a window can be opened (GLFW)."""
    display = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    if not display:
        raise MjcbfError("view: no display (DISPLAY is not set); the interactive viewer needs "
                         "one; use 'mjcbf run SCENE --video out.mp4' on headless machines")
    try:
        import glfw
    except (ImportError, RuntimeError) as exc:  # the pip package ships libglfw; a copy may not
        raise MjcbfError(f"view: GLFW cannot be loaded ({str(exc).splitlines()[0]}); "
                         f"reinstall the glfw package")
    # MuJoCo's viewer initialises GLFW on its own thread, and a failure there
    # ends the process; trying here first gives a one-line error instead.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ok = glfw.init()
        reason = glfw.get_error()[1] if not ok else None
        glfw.terminate()
    if not ok:
        text = reason.decode(errors="replace") if isinstance(reason, bytes) else str(reason)
        raise MjcbfError(f"view: cannot open a window on display {display!r} ({text}); "
                         f"use 'mjcbf run SCENE --video out.mp4' on headless machines")


def view(scene) -> int:
    """Open the interactive viewer on ``scene`` with its controller running.

    Returns 0 when the window is closed. Ctrl-C closes the window and raises
    ``KeyboardInterrupt`` (the CLI prints one line and exits 130).
    """
    check_display()
    import mujoco.viewer

    from ..controllers import make_controller

    world = World(scene)
    controller = make_controller(scene.method, world)
    pause = PauseKey()
    before = set(threading.enumerate())
    try:
        handle = mujoco.viewer.launch_passive(world.model, world.data, key_callback=pause)
    except RuntimeError as exc:  # e.g. macOS without mjpython
        raise MjcbfError(f"view: {str(exc).splitlines()[0]}")
    window_threads = set(threading.enumerate()) - before
    try:
        run_viewer(handle, world, controller, steps=scene.steps, pause=pause)
    finally:
        handle.close()
        # The window's thread (a daemon) still reads the model while it shuts
        # down; the interpreter must not exit under it.
        for thread in window_threads:
            thread.join(timeout=5.0)
    return 0


__all__ = ["view", "run_viewer", "PauseKey", "frame_camera", "show_goals", "draw_trails", "Trails",
           "agent_colours", "check_display", "controller_stopped", "TRAIL_SECONDS",
           "TRAIL_RATE", "TRAIL_WIDTH"]
