"""What a video looks like (:class:`VideoOptions`) and the checks of its size
and frame rate, all made before any simulation starts."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...errors import RenderError

MAX_SIDE = 8192
"""Largest frame side accepted, in [px] (beyond any GL renderbuffer we rely on)."""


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
                and 0.1 <= self.fps <= 1000):   # (ffmpeg refuses far slower rates)
            raise RenderError(f"--fps: must be in [0.1, 1000], got {self.fps!r}")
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


__all__ = ["VideoOptions", "parse_size", "MAX_SIDE"]
