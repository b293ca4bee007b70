"""Off-screen videos of a run: MuJoCo's ``Renderer`` frames, H.264 mp4 via mediapy.

Two ways to get a video, which produce the same frames:

* during a run, :class:`VideoJob` passes a hook to :func:`mjcbf.sim.run`
  (``on_step``) that sees every physics step;
* from a saved run directory, :func:`render_run` rebuilds the world from
  ``scene.json`` and replays ``trajectory.npz`` (``t``, ``qpos``, ``pos``,
  ``vel``, ``contact``).

Both feed the same :class:`FrameSampler` with one :class:`FrameState` per
simulation state. Frame ``k`` shows the latest state at or before simulation
time ``k / fps`` (real-time playback: states are repeated when the time step
is longer than a frame, sampled when it is shorter; physics is never
skipped). An episode ending at ``T`` gives ``ceil(T * fps) + 1`` frames, the
last one showing the final state. Each frame is painted by
:class:`FramePainter` from its own ``MjData`` (``qpos`` + ``mj_forward``), so
painting never touches the simulation's data.

In the picture: agents in their colours (passive agents dark grey, obstacles
grey, both from :mod:`mjcbf.world`), goal markers (MJCF sites), a fading trail
of the positions shown in the last ``trail_seconds``, a velocity arrow, agents
in MuJoCo contact red for the frames the contact lasts, and the simulation
time in the top-left corner.
"""

from __future__ import annotations

import math
import os
import shutil
import sys
import tempfile
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable

import mujoco
import numpy as np

from .errors import RenderError
from .world import DEFAULT_OFFSCREEN, World, scene_extent
from .rundir import check_output_file, publish, read_trajectory

CONTACT_RGBA = (0.95, 0.05, 0.05, 1.0)
"""Colour of an agent while it is in MuJoCo contact (no agent colour is red)."""

KNOWN_GL_BACKENDS = ("egl", "osmesa", "glfw", "glx")
"""Values of ``MUJOCO_GL`` that MuJoCo accepts on Linux for rendering."""

MAX_SIDE = 8192
"""Largest frame side accepted, in [px] (beyond any GL renderbuffer we rely on)."""

_TIME_EPS = 1e-9  # [s]: a state at t <= k/fps + eps is "at or before" frame k
TRAIL_FLOOR = np.array([0.95, 0.95, 0.95, 1.0], dtype=np.float32)  # trails fade to this
_ZERO3 = np.zeros(3)
_EYE9 = np.eye(3).ravel()


# ---------------------------------------------------------------------------
# Options and their validation (all before any simulation starts).


@dataclass(frozen=True)
class VideoOptions:
    """How a video looks.

    Attributes:
        size: Frame (width, height), in [px]; both even (H.264 4:2:0).
        fps: Frames per second of simulation time (real-time playback).
        trail_seconds: Length of the fading trail, in [s] of simulation time.
        arrow_seconds: A velocity arrow is ``v * arrow_seconds`` long, in [m].
        show_time: Draw the simulation time in the top-left corner.
        margin: Extra room around starts, goals and obstacles (factor >= 1).
        msaa: Multi-sample anti-aliasing samples of the off-screen buffer
            (``model.vis.quality.offsamples``). 0 by default: on a CPU
            (llvmpipe) 4x MSAA makes every frame 2-3x slower.
        progress: Show a tqdm bar while rendering (only on a terminal).
    """

    size: tuple[int, int] = (640, 480)
    fps: float = 30.0
    trail_seconds: float = 3.0
    arrow_seconds: float = 1.0
    show_time: bool = True
    margin: float = 1.15
    msaa: int = 0
    progress: bool = False

    def __post_init__(self) -> None:
        w, h = self.size
        for name, v in (("width", w), ("height", h)):
            if not isinstance(v, (int, np.integer)) or v <= 0:
                raise RenderError(f"--size: {name} must be a positive integer, got {v!r}")
            if v % 2:
                raise RenderError(f"--size: {name} must be even (H.264 4:2:0), got {v}")
            if v > MAX_SIDE:
                raise RenderError(f"--size: {name} must be <= {MAX_SIDE}, got {v}")
        if not (isinstance(self.fps, (int, float)) and math.isfinite(self.fps)
                and 0 < self.fps <= 1000):
            raise RenderError(f"--fps: must be in (0, 1000], got {self.fps!r}")
        if not (self.trail_seconds >= 0 and self.arrow_seconds >= 0 and self.margin >= 1
                and self.msaa in (0, 2, 4, 8)):
            raise RenderError("video options: trail_seconds, arrow_seconds must be >= 0, "
                              "margin >= 1, msaa one of 0, 2, 4, 8")

    @property
    def width(self) -> int:
        return int(self.size[0])

    @property
    def height(self) -> int:
        return int(self.size[1])


def parse_size(text: str) -> tuple[int, int]:
    """``"640x480"`` -> ``(640, 480)``; a one-line :class:`RenderError` otherwise."""
    parts = str(text).lower().split("x")
    try:
        if len(parts) != 2:
            raise ValueError
        w, h = int(parts[0]), int(parts[1])
    except ValueError:
        raise RenderError(f"--size: expected WIDTHxHEIGHT such as 640x480, got {text!r}")
    VideoOptions(size=(w, h))  # range and parity checks
    return w, h


def check_backend() -> str:
    """The OpenGL backend from ``MUJOCO_GL``; a one-line error if unknown.

    MuJoCo reads ``MUJOCO_GL`` once, when it is imported. A value it does not
    know makes ``import mujoco`` itself fail; a value set later in the process
    (for instance by a test) is checked here so that the message is the same.
    """
    import mjcbf

    # (backend, reason) when ``import mujoco`` failed on MUJOCO_GL and mjcbf
    # imported it again with rendering off (see mjcbf/__init__.py).
    failed = getattr(mjcbf, "_mujoco_gl_error", None)
    if failed:
        bad, reason = failed
        if bad.strip().lower() in KNOWN_GL_BACKENDS:
            raise RenderError(f"MUJOCO_GL={bad}: the OpenGL backend cannot be loaded ({reason});"
                              f" install libegl1 for MUJOCO_GL=egl or libosmesa6 for "
                              f"MUJOCO_GL=osmesa")
        backend = bad.strip().lower()
    else:
        backend = os.environ.get("MUJOCO_GL", "egl").strip().lower()
    if backend in ("disable", "disabled", "off", "false", "0"):
        raise RenderError(f"MUJOCO_GL={backend} turns rendering off (unset it or use egl; "
                          f"headless: egl needs libegl1, osmesa needs libosmesa6)")
    if backend in ("", "enable", "enabled", "on", "true", "1"):
        return "glfw"  # what MuJoCo picks for these values
    if backend not in KNOWN_GL_BACKENDS:
        raise RenderError(f"MUJOCO_GL: unknown backend {backend!r} (use one of "
                          f"{', '.join(KNOWN_GL_BACKENDS)}; headless: egl needs libegl1, "
                          f"osmesa needs libosmesa6)")
    return backend


def check_video_path(path: str | Path) -> Path:
    """Fail before simulating if an mp4 cannot be written at ``path``."""
    return check_output_file(path, "--video", (".mp4",), RenderError)


def ffmpeg_path() -> str:
    """The ffmpeg that mediapy uses: one on ``PATH``, else imageio-ffmpeg's binary."""
    import mediapy

    exe = shutil.which("ffmpeg")
    if exe is None:
        try:
            import imageio_ffmpeg
            exe = imageio_ffmpeg.get_ffmpeg_exe()
        except Exception as exc:  # ImportError or its own RuntimeError
            raise RenderError(f"ffmpeg: not on PATH and imageio-ffmpeg has none ({exc})")
    mediapy.set_ffmpeg(exe)
    return exe


# ---------------------------------------------------------------------------
# Camera.


@dataclass(frozen=True)
class TopCamera:
    """A top-down perspective camera (x right, y up in the image).

    Attributes:
        center: Point looked at (x, y, z), in [m].
        distance: Height of the camera above ``center``, in [m].
        fovy: Vertical field of view, in [deg] (MuJoCo's free camera uses
            ``model.vis.global_.fovy``).
        size: Frame (width, height), in [px].
    """

    center: np.ndarray
    distance: float
    fovy: float
    size: tuple[int, int]

    @classmethod
    def framing(cls, world: World, size: tuple[int, int], margin: float = 1.15) -> "TopCamera":
        """Frame every start, goal and obstacle of ``world.scene`` for ``size``."""
        lo, hi = scene_extent(world.scene)
        w, h = size
        aspect = w / h
        fovy = float(world.model.vis.global_.fovy)
        c = 0.5 * (lo + hi)
        half = 0.5 * (hi - lo) * margin
        half_y = max(half[1], half[0] / aspect, 1.0)
        z = float(world.radius.max())  # the plane of the agents' centres
        dist = half_y / math.tan(math.radians(fovy) / 2.0)
        return cls(np.array([c[0], c[1], z]), dist, fovy, (int(w), int(h)))

    def mjv_camera(self) -> mujoco.MjvCamera:
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = self.center
        cam.distance = self.distance
        cam.azimuth = 90.0    # image up = +y
        cam.elevation = -90.0  # straight down
        return cam

    def project(self, xy: np.ndarray, z: float | None = None) -> np.ndarray:
        """Pixel coordinates (column, row) (..., 2) of world points (..., 2) at height ``z``.

        Row 0 is the top of the image; ``z`` defaults to the agents' plane.
        """
        xy = np.asarray(xy, dtype=float)
        z = self.center[2] if z is None else z
        depth = self.distance - (z - self.center[2])
        w, h = self.size
        scale = (h / 2.0) / (depth * math.tan(math.radians(self.fovy) / 2.0))  # [px/m]
        col = w / 2.0 + (xy[..., 0] - self.center[0]) * scale
        row = h / 2.0 - (xy[..., 1] - self.center[1]) * scale
        return np.stack([col, row], axis=-1)


# ---------------------------------------------------------------------------
# States and frame sampling.


@dataclass
class FrameState:
    """What one frame shows (a copy: safe to keep).

    Attributes:
        t: Simulation time, in [s].
        qpos: Joint positions (nq,).
        pos: Agent reference points (N, 2), in [m].
        vel: Agent velocities (N, 2), in [m/s].
        contact: Agents in MuJoCo contact (N,) bool.
    """

    t: float
    qpos: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    contact: np.ndarray


class FrameSampler:
    """Turns a stream of states into frames at ``fps`` of simulation time.

    Call :meth:`push` with every state in time order, then :meth:`finish`.
    ``emit(k, state, trail, repeat)`` is called once per frame ``k`` with the
    state to show, its trail and whether the previous frame showed the same
    state (then the frame is identical and may be reused).

    The trail of a state is made of the states themselves, not of frames: the
    first state of every ``1 / trail_rate`` interval of simulation time within
    the last ``trail_seconds``, oldest first, then the state's own position;
    an array (L, N, 2) in [m]. So a frame depends only on the state it shows
    and the states before it.
    """

    def __init__(self, fps: float, trail_seconds: float,
                 emit: Callable[[int, FrameState, np.ndarray, bool], None],
                 trail_rate: float = 15.0):
        self.fps = float(fps)
        self.trail_seconds = float(trail_seconds)
        self.trail_rate = float(trail_rate)  # [1/s] trail points per second
        self.emit = emit
        self.frames = 0
        self._state: FrameState | None = None
        self._trail: np.ndarray | None = None
        self._shown = False  # has self._state been emitted at least once
        self._history: deque[tuple[float, np.ndarray]] = deque()
        self._last_bin: int | None = None

    def frame_time(self, k: int) -> float:
        return k / self.fps

    def push(self, state: FrameState) -> None:
        # Frames before this state's time show the previous state.
        prev = self._state
        if prev is not None:
            while self.frame_time(self.frames) + _TIME_EPS < state.t:
                self._emit()
            self._remember(prev)
        self._state = state
        self._trail = None
        self._shown = False

    def finish(self) -> int:
        """Emit the frames up to the last state's time; returns the frame count."""
        if self._state is None:
            return self.frames
        last = expected_frames(self._state.t, self.fps)
        while self.frames < last:
            self._emit()
        return self.frames

    def _remember(self, state: FrameState) -> None:
        b = int(math.floor(state.t * self.trail_rate + _TIME_EPS))
        if self._last_bin is None or b > self._last_bin:
            self._history.append((state.t, state.pos))
            self._last_bin = b

    def _trail_of(self, state: FrameState) -> np.ndarray:
        while self._history and self._history[0][0] < state.t - self.trail_seconds - _TIME_EPS:
            self._history.popleft()
        return np.stack([p for _, p in self._history] + [state.pos])

    def _emit(self) -> None:
        state = self._state
        assert state is not None
        if self._trail is None:
            self._trail = self._trail_of(state)
        self.emit(self.frames, state, self._trail, self._shown)
        self._shown = True
        self.frames += 1


def expected_frames(t_end: float, fps: float) -> int:
    """Frames of an episode that ends at ``t_end`` [s]: ``ceil(t_end * fps) + 1``."""
    return int(math.ceil(t_end * fps - 1e-6)) + 1


# ---------------------------------------------------------------------------
# Painting one frame.


class FramePainter:
    """Renders :class:`FrameState` s of one world into RGB frames (H, W, 3) uint8.

    Owns a ``mujoco.Renderer`` and an ``MjData`` of its own; :meth:`close` it
    (or use it as a context manager).
    """

    def __init__(self, world: World, options: VideoOptions):
        check_backend()
        self.world = world
        self.options = options
        model = world.model
        w, h = options.size
        if w > model.vis.global_.offwidth or h > model.vis.global_.offheight:
            raise RenderError(
                f"--size: {w}x{h} exceeds the off-screen buffer "
                f"{model.vis.global_.offwidth}x{model.vis.global_.offheight} of the model "
                f"(build the world with World(scene, offscreen=({w}, {h})))")
        self.data = mujoco.MjData(model)
        self.camera = TopCamera.framing(world, options.size, options.margin)
        self._cam = self.camera.mjv_camera()
        # Read by MjrContext when the renderer is made; visual only, physics unaffected.
        model.vis.quality.offsamples = options.msaa
        _tone_lights(model)
        self.renderer = open_renderer(model, w, h)
        n = world.n
        self._agent_rgba = np.array([model.geom_rgba[g[0]] if len(g) else (0, 0, 0, 1)
                                     for g in world.agent_geoms], dtype=np.float32)
        # geom id -> agent index, for recolouring agents in contact
        self._geom_agent = np.full(model.ngeom, -1, dtype=np.int64)
        for i, g in enumerate(world.agent_geoms):
            self._geom_agent[g] = i
        self._z = float(world.radius.max())
        self._trail_px = max(1.0, options.height / 160.0)  # line width [px]
        self._arrow_width = 0.15 * float(np.median(world.radius))   # [m]
        self._arrow_rgba = [np.array(_darker(c), dtype=np.float32) for c in self._agent_rgba]
        self._n = n
        self._font = _font(h)

    # -- lifetime
    def close(self) -> None:
        if getattr(self, "renderer", None) is not None:
            self.renderer.close()
            self.renderer = None

    def __enter__(self) -> "FramePainter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- painting
    def paint(self, state: FrameState, trail: np.ndarray) -> np.ndarray:
        """The frame (H, W, 3) uint8 of ``state`` with ``trail`` (L, N, 2) [m]."""
        model, data = self.world.model, self.data
        data.qpos[:] = state.qpos
        mujoco.mj_forward(model, data)
        r = self.renderer
        r.update_scene(data, camera=self._cam)
        scn = r.scene
        self._recolour_contacts(scn, state.contact)
        self._add_trails(scn, trail)
        self._add_arrows(scn, state.pos, state.vel)
        frame = r.render()
        if self.options.show_time:
            self._draw_time(frame, state.t)
        return frame

    def _recolour_contacts(self, scn: mujoco.MjvScene, contact: np.ndarray) -> None:
        if not np.any(contact):
            return
        geom_type = int(mujoco.mjtObj.mjOBJ_GEOM)
        for j in range(scn.ngeom):
            g = scn.geoms[j]
            if g.objtype == geom_type and 0 <= g.objid < len(self._geom_agent):
                i = self._geom_agent[g.objid]
                if i >= 0 and contact[i]:
                    g.rgba[:] = CONTACT_RGBA

    def _add_trails(self, scn: mujoco.MjvScene, trail: np.ndarray) -> None:
        L, n = trail.shape[0], trail.shape[1]
        if L < 2 or self.options.trail_seconds <= 0:
            return
        # trail is already thinned to ~15 points per second by FrameSampler.
        z = 0.02  # just above the floor: agents and goal markers draw over it
        pts = np.empty((L, n, 3))
        pts[..., :2] = trail
        pts[..., 2] = z
        # Fade towards the floor colour instead of alpha: transparent geoms
        # make a CPU renderer ~3x slower. (L-1, N, 4) float32.
        f = (np.arange(1, L) / (L - 1))[:, None, None]
        rgba = (TRAIL_FLOOR + f * (self._agent_rgba[None, :, :] - TRAIL_FLOOR)).astype(np.float32)
        rgba[..., 3] = 1.0
        seg, agent = np.nonzero(np.any(trail[1:] != trail[:-1], axis=2))
        room = scn.maxgeom - scn.ngeom
        line = mujoco.mjtGeom.mjGEOM_LINE  # GL lines: capsules cost ~10x more on a CPU
        decor = int(mujoco.mjtCatBit.mjCAT_DECOR)
        width = self._trail_px
        start = scn.ngeom
        geoms = scn.geoms
        for j, (k, i) in enumerate(zip(seg[:room].tolist(), agent[:room].tolist())):
            g = geoms[start + j]
            mujoco.mjv_initGeom(g, line, _ZERO3, _ZERO3, _EYE9, rgba[k, i])
            mujoco.mjv_connector(g, line, width, pts[k, i], pts[k + 1, i])
            g.category = decor
        scn.ngeom = start + min(len(seg), room)

    def _add_arrows(self, scn: mujoco.MjvScene, pos: np.ndarray, vel: np.ndarray) -> None:
        if self.options.arrow_seconds <= 0:
            return
        z = self._z
        radius = self.world.radius
        arrow = mujoco.mjtGeom.mjGEOM_ARROW
        for i in range(self._n):
            v = vel[i]
            speed = float(np.hypot(v[0], v[1]))
            if not math.isfinite(speed) or speed * self.options.arrow_seconds < 1e-3:
                continue
            if scn.ngeom >= scn.maxgeom:
                return
            # From the disc's rim, |v| * arrow_seconds long, in the direction of motion.
            u = v / speed
            a = pos[i] + radius[i] * u
            b = a + v * self.options.arrow_seconds
            self._connector(scn, arrow, self._arrow_width, (a[0], a[1], z), (b[0], b[1], z),
                            self._arrow_rgba[i])

    @staticmethod
    def _connector(scn: mujoco.MjvScene, gtype, width: float, a, b, rgba) -> None:
        g = scn.geoms[scn.ngeom]
        mujoco.mjv_initGeom(g, gtype, _ZERO3, _ZERO3, _EYE9, rgba)
        mujoco.mjv_connector(g, gtype, width, np.array(a, dtype=float), np.array(b, dtype=float))
        g.category = int(mujoco.mjtCatBit.mjCAT_DECOR)
        scn.ngeom += 1

    def _draw_time(self, frame: np.ndarray, t: float) -> None:
        from PIL import Image, ImageDraw

        text = f"t = {t:6.2f} s"
        font = self._font
        x0, y0, x1, y1 = font.getbbox(text)
        pad = max(2, frame.shape[0] // 120)
        bw, bh = min(frame.shape[1], x1 + 2 * pad), min(frame.shape[0], y1 + 2 * pad)
        # Draw on the corner crop only (cheap), then paste it back.
        crop = Image.fromarray(frame[:bh, :bw])
        draw = ImageDraw.Draw(crop)
        draw.rectangle([0, 0, bw, bh], fill=(255, 255, 255))
        draw.text((pad, pad), text, fill=(0, 0, 0), font=font)
        frame[:bh, :bw] = np.asarray(crop)


def _tone_lights(model: mujoco.MjModel) -> None:
    """Light so that a surface facing the camera shows its rgba unclipped.

    The MJCF's headlight (ambient 0.6 + diffuse 0.5) plus the directional
    light sum to ~1.8 and wash agent colours out towards yellow/white; here
    ambient + diffuse of all lights sum to ~1 and highlights are faint. Only
    visual fields change (physics is unaffected).
    """
    model.vis.headlight.ambient[:] = 0.35
    model.vis.headlight.diffuse[:] = 0.35
    model.vis.headlight.specular[:] = 0.05
    if model.nlight:
        model.light_ambient[:] = 0.0
        model.light_diffuse[:] = 0.3 / model.nlight
        model.light_specular[:] = 0.05


def _darker(rgba: np.ndarray) -> tuple[float, float, float, float]:
    r, g, b = (float(x) for x in rgba[:3])
    if max(r, g, b) < 0.3:        # passive agents are nearly black: a light arrow
        return (0.6, 0.6, 0.6, 1.0)
    return (0.55 * r, 0.55 * g, 0.55 * b, 1.0)


def _font(height: int):
    from PIL import ImageFont

    size = max(8, height // 20)
    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: fixed bitmap font
        return ImageFont.load_default()


def open_renderer(model: mujoco.MjModel, width: int, height: int) -> mujoco.Renderer:
    """A ``mujoco.Renderer``, or a one-line :class:`RenderError` naming what to install."""
    backend = check_backend()
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except ValueError as exc:  # framebuffer too small: MuJoCo's own multi-line advice
        raise RenderError(f"--size: {width}x{height}: {str(exc).splitlines()[0]}")
    except Exception as exc:  # ImportError, FatalError, AttributeError (no libGL), ...
        first = (str(exc).splitlines() or [exc.__class__.__name__])[0]
        raise RenderError(
            f"MUJOCO_GL={backend}: cannot create an OpenGL context "
            f"({exc.__class__.__name__}: {first}); install libegl1 for MUJOCO_GL=egl or "
            f"libosmesa6 for MUJOCO_GL=osmesa")


# ---------------------------------------------------------------------------
# Writing an mp4 atomically.


class Mp4Sink:
    """Frames -> H.264 mp4, written to a temporary file beside ``path``.

    :meth:`commit` moves it into place; :meth:`abort` (also on any error)
    removes it, so a failure leaves nothing half-written.
    """

    def __init__(self, path: str | Path, options: VideoOptions):
        import mediapy

        self.path = check_video_path(path)
        ffmpeg_path()
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".mp4",
                                   dir=self.path.resolve().parent)
        os.close(fd)
        self.tmp = Path(tmp)
        self.frames = 0
        self.encode_seconds = 0.0
        self._writer = mediapy.VideoWriter(self.tmp, (options.height, options.width),
                                           codec="h264", fps=options.fps)
        try:
            self._writer.__enter__()
        except BaseException:
            self.tmp.unlink(missing_ok=True)
            raise
        self._open = True

    def add(self, frame: np.ndarray) -> None:
        t = time.perf_counter()
        self._writer.add_image(frame)
        self.encode_seconds += time.perf_counter() - t
        self.frames += 1

    def _close_writer(self, exc: BaseException | None = None) -> None:
        if self._open:
            self._open = False
            if exc is None:
                self._writer.__exit__(None, None, None)
            else:
                self._writer.__exit__(type(exc), exc, exc.__traceback__)

    def commit(self) -> Path:
        t = time.perf_counter()
        try:
            self._close_writer()
        except Exception as exc:
            self.abort()
            raise RenderError(f"--video: ffmpeg failed writing {self.path} "
                              f"({str(exc).splitlines()[0] if str(exc) else exc})")
        self.encode_seconds += time.perf_counter() - t
        publish(self.tmp, self.path)
        return self.path

    def abort(self) -> None:
        try:
            self._close_writer(RuntimeError("aborted"))
        except Exception:
            pass
        self.tmp.unlink(missing_ok=True)


# ---------------------------------------------------------------------------
# Driving it: during a run, or from a saved run.


@dataclass
class RenderStats:
    """What a rendering cost.

    Attributes:
        frames: Frames written.
        render_seconds: Wall time spent painting and encoding, in [s].
        encode_seconds: Part of it spent handing frames to ffmpeg and closing it.
        sim_seconds: Wall time of the simulation without rendering (run only), in [s].
    """

    frames: int = 0
    render_seconds: float = 0.0
    encode_seconds: float = 0.0
    sim_seconds: float | None = None

    def as_dict(self) -> dict[str, float | int | None]:
        return dict(frames=self.frames, render_time_s=self.render_seconds,
                    encode_time_s=self.encode_seconds, sim_time_s=self.sim_seconds)


class Video:
    """Painter + sampler + sink: push states, get an mp4.

    Args:
        world: The world whose states are pushed.
        path: Output ``.mp4``.
        options: Looks and size.
        sink: Where frames go (default an :class:`Mp4Sink` at ``path``);
            anything with ``add(frame)``, ``commit()`` and ``abort()``.
        total_frames: Frame count for the progress bar, if known.
    """

    def __init__(self, world: World, path: str | Path | None, options: VideoOptions, *,
                 sink=None, total_frames: int | None = None):
        self.options = options
        self.stats = RenderStats()
        t = time.perf_counter()
        # GL first: a missing backend fails before anything is written.
        self.painter = FramePainter(world, options)
        try:
            self.sink = sink if sink is not None else Mp4Sink(path, options)
        except BaseException:
            self.painter.close()
            raise
        self.sampler = FrameSampler(options.fps, options.trail_seconds, self._emit)
        self._last: np.ndarray | None = None
        self._bar = _progress(total_frames, options.progress)
        self.stats.render_seconds += time.perf_counter() - t

    def _emit(self, k: int, state: FrameState, trail: np.ndarray, repeat: bool) -> None:
        # A state shown again (time step longer than a frame) gives the same
        # frame: paint it once.
        if not repeat or self._last is None:
            self._last = self.painter.paint(state, trail)
        self.sink.add(self._last)
        if self._bar is not None:
            self._bar.update(1)

    def push(self, state: FrameState) -> None:
        t = time.perf_counter()
        self.sampler.push(state)
        self.stats.render_seconds += time.perf_counter() - t

    def finish(self):
        """Write the last frames, close the renderer, move the mp4 into place."""
        t = time.perf_counter()
        try:
            self.sampler.finish()
            result = self.sink.commit()
        except BaseException:
            self.abort()
            raise
        finally:
            self._close()
        self.stats.render_seconds += time.perf_counter() - t
        self.stats.frames = self.sampler.frames
        self.stats.encode_seconds = getattr(self.sink, "encode_seconds", 0.0)
        return result

    def abort(self) -> None:
        self._close()
        self.sink.abort()

    def _close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        self.painter.close()


def _progress(total: int | None, enabled: bool):
    if not enabled or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc="rendering", unit="frame", leave=False)


def world_for_video(scene, options: VideoOptions) -> World:
    """A world whose off-screen buffer holds frames of ``options.size``."""
    w, h = options.size
    return World(scene, offscreen=(max(w, DEFAULT_OFFSCREEN[0]), max(h, DEFAULT_OFFSCREEN[1])))


class VideoJob:
    """``mjcbf run --video``: simulate a scene and render it on the way.

    Construct it before simulating (it validates the backend, size, fps and
    path); :meth:`run` simulates with an ``on_step`` hook, :meth:`commit`
    moves the mp4 into place after the run directory is written, and
    :meth:`abort` removes the temporary file.
    """

    def __init__(self, path: str | Path, options: VideoOptions):
        check_backend()
        self.path = check_video_path(path)
        self.options = options
        self.video: Video | None = None

    def run(self, scene, *, sink=None, **run_kwargs):
        """Simulate ``scene`` (keyword arguments go to :func:`mjcbf.sim.run`)."""
        from .contacts import ContactMonitor
        from .sim import run

        world = world_for_video(scene, self.options)
        self.video = video = Video(world, self.path, self.options, sink=sink)
        # Our own contact monitor on the same MjData gives the same per-step
        # in-contact mask as the run's monitor (the one saved in trajectory.npz).
        monitor = ContactMonitor(world.model, world.agent_geoms, world.obstacle_geoms,
                                 clearance_every=2**62)

        def state_of(data: mujoco.MjData, contact: np.ndarray) -> FrameState:
            _, P, V = world.read(data)
            return FrameState(float(data.time), data.qpos.copy(), P, V, contact.copy())

        video.push(state_of(world.data, np.zeros(world.n, dtype=bool)))

        in_hook = [0.0]  # [s] wall time spent in the hook (rendering and its bookkeeping)

        def hook(w: World, data: mujoco.MjData, step: int) -> None:
            t0 = time.perf_counter()
            monitor.update(data)
            video.push(state_of(data, monitor.in_contact))
            in_hook[0] += time.perf_counter() - t0

        t = time.perf_counter()
        try:
            result = run(scene, world=world, on_step=hook, **run_kwargs)
        except BaseException:
            video.abort()
            raise
        total = time.perf_counter() - t
        # Wall time of the run minus the time spent in the video hook.
        video.stats.sim_seconds = total - in_hook[0]
        return result

    def commit(self) -> RenderStats:
        assert self.video is not None, "run() first"
        sim_seconds = self.video.stats.sim_seconds
        self.video.finish()
        self.video.stats.sim_seconds = sim_seconds
        return self.video.stats

    def abort(self) -> None:
        if self.video is not None:
            self.video.abort()


# -- from a saved run

TRAJECTORY_KEYS = ("t", "qpos", "pos", "vel", "contact")


def load_run_dir(run_dir: str | Path):
    """``(scene, arrays)`` of a run directory; one-line :class:`RenderError` if unusable."""
    from .errors import MjcbfError
    from .scene import load_scene

    d = Path(run_dir)
    traj, scene_file = d / "trajectory.npz", d / "scene.json"
    arrays = read_trajectory(d, TRAJECTORY_KEYS, RenderError)
    if not scene_file.is_file():
        raise RenderError(f"RUN_DIR: {d} has no scene.json (not a run directory?)")
    try:
        scene = load_scene(scene_file)
    except MjcbfError as exc:
        raise RenderError(f"RUN_DIR: {scene_file}: {exc}")
    T = len(arrays["t"])
    if T == 0 or any(len(arrays[k]) != T for k in TRAJECTORY_KEYS):
        raise RenderError(f"RUN_DIR: {traj}: arrays t, qpos, pos, vel, contact differ in length")
    if arrays["pos"].shape[1] != scene.n_agents:
        raise RenderError(f"RUN_DIR: {traj} has {arrays['pos'].shape[1]} agents, scene.json "
                          f"{scene.n_agents}")
    return scene, arrays


def replay_states(arrays: dict[str, np.ndarray]) -> Iterable[FrameState]:
    """The saved trajectory as :class:`FrameState` s (float64 copies)."""
    for i in range(len(arrays["t"])):
        yield FrameState(float(arrays["t"][i]), np.asarray(arrays["qpos"][i], dtype=float),
                         np.asarray(arrays["pos"][i], dtype=float),
                         np.asarray(arrays["vel"][i], dtype=float),
                         np.asarray(arrays["contact"][i], dtype=bool))


def render_run(run_dir: str | Path, path: str | Path | None, options: VideoOptions, *,
               sink=None) -> RenderStats:
    """Render a saved run directory to ``path`` (mp4), or into ``sink``.

    The world is rebuilt from ``scene.json`` and every recorded state
    (``trajectory.npz``) is set with ``mj_forward``. With an undecimated
    trajectory (``record_every=1``, the default) the frames equal those of
    :class:`VideoJob` during the run.
    """
    check_backend()
    if sink is None:
        check_video_path(path)
    scene, arrays = load_run_dir(run_dir)
    world = world_for_video(scene, options)
    if arrays["qpos"].shape[1] != world.model.nq:
        raise RenderError(f"RUN_DIR: trajectory.npz qpos has {arrays['qpos'].shape[1]} "
                          f"columns, the rebuilt model nq={world.model.nq}")
    total = expected_frames(float(arrays["t"][-1]), options.fps)
    video = Video(world, path, options, sink=sink, total_frames=total)
    try:
        for state in replay_states(arrays):
            video.push(state)
    except BaseException:
        video.abort()
        raise
    video.finish()
    return video.stats


class FrameList:
    """A sink that keeps frames in memory (tests, notebooks)."""

    def __init__(self) -> None:
        self.frames: list[np.ndarray] = []

    def add(self, frame: np.ndarray) -> None:
        self.frames.append(frame.copy())

    def commit(self) -> list[np.ndarray]:
        return self.frames

    def abort(self) -> None:
        pass


# ---------------------------------------------------------------------------
# CLI: ``mjcbf render`` and the options of ``mjcbf run``.


def add_video_arguments(p, *, required: bool = False) -> None:
    """``--video``, ``--size``, ``--fps`` on an argparse parser."""
    p.add_argument("--video", type=Path, default=None, required=required, metavar="PATH.mp4",
                   help="write an H.264 mp4 rendered off-screen (MUJOCO_GL, default egl)")
    p.add_argument("--size", default="640x480", metavar="WxH",
                   help="frame size in pixels, both even (default 640x480)")
    p.add_argument("--fps", type=float, default=30.0,
                   help="frames per second of simulation time (default 30)")


def video_options(args, progress: bool = False) -> VideoOptions:
    """Validated :class:`VideoOptions` from parsed CLI arguments."""
    return VideoOptions(size=parse_size(args.size), fps=args.fps, progress=progress)


def configure_render(p) -> None:
    p.description = "Render a saved run directory (scene.json + trajectory.npz) to an mp4."
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="a directory written by "
                   "mjcbf run")
    add_video_arguments(p, required=True)
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")


def handle_render(args) -> int:
    options = video_options(args, progress=not args.quiet)
    check_backend()
    check_video_path(args.video)
    load_run_dir(args.run_dir)  # cheap checks before building anything
    stats = render_run(args.run_dir, args.video, options)
    if not args.quiet:
        print(f"wrote {args.video}: {stats.frames} frames {options.width}x{options.height} "
              f"@ {options.fps:g} fps in {stats.render_seconds:.1f} s")
    return 0


def video_summary(path: Path, options: VideoOptions, stats: RenderStats) -> str:
    """One line for ``mjcbf run --video``."""
    sim = f", simulation {stats.sim_seconds:.1f} s" if stats.sim_seconds is not None else ""
    return (f"  video              {path}: {stats.frames} frames {options.width}x"
            f"{options.height} @ {options.fps:g} fps; rendering {stats.render_seconds:.1f} s"
            f" (encoding {stats.encode_seconds:.1f} s){sim}")


__all__ = ["VideoOptions", "TopCamera", "FrameState", "FrameSampler", "FramePainter", "Mp4Sink",
           "Video", "VideoJob", "RenderStats", "FrameList", "render_run", "load_run_dir",
           "replay_states", "expected_frames", "parse_size", "check_backend",
           "check_video_path", "ffmpeg_path", "open_renderer", "world_for_video",
           "CONTACT_RGBA"]
