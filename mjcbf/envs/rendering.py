"""RGB frames of an environment through the video renderer
(:class:`mjcbf.viz.render.FramePainter`): same camera, colours, trails,
velocity arrows and red agents in contact as ``mjcbf run --video``."""

from __future__ import annotations

from collections import deque

import numpy as np

from .core import EnvCore

TRAIL_RATE = 15.0  # trail points per second of simulation time, as the videos


class EnvRenderer:
    """Paints the current state of an :class:`EnvCore`'s world.

    Args:
        core: The environment core.
        size: Frame (width, height), in [px] (even, at most the world's
            off-screen buffer, 1920x1080 by default).
        trail_seconds: Length of the fading trail, in [s] of simulation time.
    """

    def __init__(self, core: EnvCore, size: tuple[int, int] = (640, 480),
                 trail_seconds: float = 3.0):
        from ..viz.render import VideoOptions

        self.core = core
        self.options = VideoOptions(size=tuple(size), trail_seconds=trail_seconds)
        self._painter = None
        self._generation = -1
        self._trail: deque[tuple[float, np.ndarray]] = deque()
        self._bucket = -1

    def restart(self) -> None:
        """Forget the trail (a new episode)."""
        self._trail.clear()
        self._bucket = -1
        self.record()

    def record(self) -> None:
        """Note the current positions for the trail (call after every step)."""
        core = self.core
        t = float(core.world.data.time)
        bucket = int(np.floor(t * TRAIL_RATE + 1e-9))
        if bucket != self._bucket:
            self._bucket = bucket
            self._trail.append((t, core.P.copy()))
        while self._trail and self._trail[0][0] < t - self.options.trail_seconds - 1e-9:
            self._trail.popleft()

    def frame(self) -> np.ndarray:
        """The frame (H, W, 3) uint8 of the current state."""
        from ..viz.render import FramePainter, FrameState

        core = self.core
        if self._painter is None or self._generation != core.generation:
            self.close()
            self._painter = FramePainter(core.world, self.options)
            self._generation = core.generation
        data = core.world.data
        state = FrameState(float(data.time), data.qpos.copy(), core.P.copy(), core.V.copy(),
                           core.contact_all.copy())
        points = [p for _, p in self._trail] + [core.P]
        return self._painter.paint(state, np.stack(points))

    def close(self) -> None:
        if self._painter is not None:
            self._painter.close()
            self._painter = None


__all__ = ["EnvRenderer"]
