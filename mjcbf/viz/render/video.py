"""Videos of runs: painter + sampler + sink (:class:`Video`), and
``mjcbf run --video`` (:class:`VideoJob`), which renders while simulating.

:class:`VideoJob` passes a hook to :func:`mjcbf.sim.run` (``on_step``) that
sees every physics step and feeds one :class:`~.frames.FrameState` per
simulation state to a :class:`~.frames.FrameSampler`; a saved run directory
gives the same frames through :func:`~.replay.render_run`.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from ...world import DEFAULT_OFFSCREEN, World
from .backend import check_backend
from .frames import FrameSampler, FrameState
from .options import VideoOptions
from .painter import FramePainter
from .sink import Mp4Sink, check_video_path


@dataclass
class RenderStats:
    """What a video cost, in [s] of wall time.

    During ``mjcbf run --video`` the three totals add up:
    ``wall_seconds = sim_seconds + render_seconds``.

    Attributes:
        frames: Frames written.
        render_seconds: Time spent on the video: the GL context and ffmpeg,
            painting, encoding and, during a run, the per-step bookkeeping of
            the video hook (its contact check and state copies).
        encode_seconds: Part of ``render_seconds`` spent handing frames to
            ffmpeg and closing it.
        sim_seconds: Time of the run without the video (building the world,
            setting up the controller, stepping); run only.
        wall_seconds: Time of the run and its video together; run only.
        hook_seconds: Part of ``render_seconds`` spent in the video hook of
            the simulation steps, so inside the step loop that the run's
            metric ``wall_time_s`` times; run only.
    """

    frames: int = 0
    render_seconds: float = 0.0
    encode_seconds: float = 0.0
    sim_seconds: float | None = None
    wall_seconds: float | None = None
    hook_seconds: float | None = None

    def as_dict(self) -> dict[str, float | int | None]:
        return dict(frames=self.frames, render_time_s=self.render_seconds,
                    encode_time_s=self.encode_seconds, sim_time_s=self.sim_seconds,
                    wall_time_s=self.wall_seconds, hook_time_s=self.hook_seconds)


class Video:
    """Painter + sampler + sink: push states, get an mp4.

    Args:
        world: The world whose states are pushed.
        path: Output ``.mp4``.
        options: Looks and size.
        sink: Where frames go (default an :class:`Mp4Sink` at ``path``);
            anything with ``add(frame)``, ``commit()`` and ``abort()``.
        total_frames: Frame count for the progress bar, if known.
        overwrite: Replace an existing file at ``path``.
    """

    def __init__(self, world: World, path: str | Path | None, options: VideoOptions, *,
                 sink=None, total_frames: int | None = None, overwrite: bool = False):
        self.options = options
        self.stats = RenderStats()
        t = time.perf_counter()
        # GL first: a missing backend fails before anything is written.
        self.painter = FramePainter(world, options)
        try:
            self.sink = sink if sink is not None else Mp4Sink(path, options,
                                                              overwrite=overwrite)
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
    path; an existing file at ``path`` is replaced only with ``overwrite``);
    :meth:`run` simulates with an ``on_step`` hook, :meth:`commit` moves the
    mp4 into place after the run directory is written, and :meth:`abort`
    removes the temporary file.
    """

    def __init__(self, path: str | Path, options: VideoOptions, *, overwrite: bool = False):
        check_backend()
        self.path = check_video_path(path, overwrite=overwrite)
        self.options = options
        self.overwrite = overwrite
        self.video: Video | None = None
        self._wall = 0.0    # [s] wall time of run() and commit()
        self._render = 0.0  # [s] the part of it spent on the video
        self._hook = 0.0    # [s] the part of that spent in the step hook

    def run(self, scene, *, sink=None, **run_kwargs):
        """Simulate ``scene`` (keyword arguments go to :func:`mjcbf.sim.run`)."""
        from ...sim.contacts import ContactMonitor
        from ...sim import run

        t_start = time.perf_counter()
        world = world_for_video(scene, self.options)
        t_video = time.perf_counter()
        self.video = video = Video(world, self.path, self.options, sink=sink,
                                   overwrite=self.overwrite)
        # Our own contact monitor on the same MjData gives the same per-step
        # in-contact mask as the run's monitor (the one saved in trajectory.npz).
        monitor = ContactMonitor(world.model, world.agent_geoms, world.obstacle_geoms,
                                 clearance_every=2**62)

        def state_of(data: mujoco.MjData, snap, contact: np.ndarray) -> FrameState:
            return FrameState(float(data.time), data.qpos.copy(), snap.P, snap.V, contact.copy())

        video.push(state_of(world.data, world.snapshot(world.data),
                            np.zeros(world.n, dtype=bool)))
        self._render = time.perf_counter() - t_video

        in_hook = [0.0]  # [s] wall time spent in the hook (rendering and its bookkeeping)

        def hook(w: World, data: mujoco.MjData, step: int, snap) -> None:
            t0 = time.perf_counter()
            monitor.update(data)
            video.push(state_of(data, snap, monitor.in_contact))
            in_hook[0] += time.perf_counter() - t0

        try:
            result = run(scene, world=world, on_step=hook, **run_kwargs)
        except BaseException:
            video.abort()
            raise
        self._hook = in_hook[0]
        self._render += self._hook
        self._wall = time.perf_counter() - t_start
        return result

    def commit(self) -> RenderStats:
        """Write the last frames and move the mp4 into place; the costs of the
        run and its video."""
        assert self.video is not None, "run() first"
        t = time.perf_counter()
        self.video.finish()
        finish = time.perf_counter() - t
        stats = self.video.stats
        stats.render_seconds = self._render + finish
        stats.wall_seconds = self._wall + finish
        stats.sim_seconds = stats.wall_seconds - stats.render_seconds
        stats.hook_seconds = self._hook
        return stats

    def abort(self) -> None:
        if self.video is not None:
            self.video.abort()


def video_summary(path: Path, options: VideoOptions, stats: RenderStats) -> str:
    """The lines ``mjcbf run --video`` prints: the video, then its wall time
    split into simulation and rendering (the printed numbers add up) and how
    much of the rendering the run's own wall time (``wall_time_s``) holds."""
    head = (f"  video              {path}: {stats.frames} frames {options.width}x"
            f"{options.height} @ {options.fps:g} fps")
    render = round(stats.render_seconds, 1)
    encode = f"encoding {stats.encode_seconds:.1f} s"
    if stats.sim_seconds is None:
        return head + f"; rendering {render:.1f} s ({encode})"
    sim = round(stats.sim_seconds, 1)
    line = (f"  video time         wall {sim + render:.1f} s = simulation {sim:.1f} s + "
            f"rendering {render:.1f} s ({encode})")
    if stats.hook_seconds is not None:
        line += f"; the wall time above includes {stats.hook_seconds:.1f} s of rendering"
    return head + "\n" + line


__all__ = ["RenderStats", "Video", "VideoJob", "world_for_video", "video_summary"]
