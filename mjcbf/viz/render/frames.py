"""From simulation states to frames at a fixed rate of simulation time.

Frame ``k`` shows the latest state at or before simulation time ``k / fps``
(real-time playback: states are repeated when the time step is longer than a
frame, sampled when it is shorter; physics is never skipped). An episode
ending at ``T`` gives ``ceil(T * fps) + 1`` frames, the last one showing the
final state.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Callable

import numpy as np

_TIME_EPS = 1e-9  # [s]: a state at t <= k/fps + eps is "at or before" frame k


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


__all__ = ["FrameState", "FrameSampler", "expected_frames"]
