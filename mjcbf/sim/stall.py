"""A progress-based stall detector: an agent is stalled when its distance to
its goal has fallen by less than ``min_progress`` over the last ``window``
seconds while it is outside its goal tolerance, whatever its instantaneous
speed. (A speed threshold misses agents whose input chatters: alternating
``u = +-u_max`` keeps ``|v|`` at ``u_max dt`` every other step while they go
nowhere.)"""

from __future__ import annotations

import numpy as np

STALL_WINDOW = 10.0
"""Window over which progress is measured, in [s]."""
STALL_PROGRESS = 0.25
"""Least decrease of the distance to the goal over the window, in [m]
(0.25 m in 10 s: an agent approaching at 0.025 m/s or faster is not stalled)."""


def stalls(t: np.ndarray, pos: np.ndarray, goal: np.ndarray, tol: np.ndarray,
           window: float = STALL_WINDOW, min_progress: float = STALL_PROGRESS
           ) -> np.ndarray:
    """Stall flags (T, n): agent a is stalled at record k.

    Args:
        t: Record times (T,), in [s], increasing.
        pos: Positions (T, n, 2), in [m].
        goal: Goals (n, 2), in [m]. tol: Goal tolerances (n,), in [m].
        window: Progress window, in [s]. min_progress: Least progress, in [m].
    """
    t = np.asarray(t, dtype=float)
    d = np.linalg.norm(np.asarray(pos, dtype=float) - np.asarray(goal)[None], axis=2)
    j = np.searchsorted(t, t - window + 1e-9, side="right") - 1   # last record <= t - window
    valid = (j >= 0) & (t - t[0] >= window - 1e-9)
    if d.shape[1] == 0 or not valid.any():
        return np.zeros(d.shape, dtype=bool)
    progress = d[np.maximum(j, 0)] - d
    return valid[:, None] & (progress < min_progress) & (d > np.asarray(tol)[None])


def stall_report(t: np.ndarray, pos: np.ndarray, goal: np.ndarray, tol: np.ndarray,
                 agents: np.ndarray, limit: int = 100) -> dict:
    """``metrics.json`` keys of the stall detector.

    Returns:
        ``stalled_agents`` (agents stalled at some time), ``stalled_at_end``
        (at the last record), ``stall_time`` (first stall, s, or ``None``) and
        ``stall_events``: per stalled agent (at most ``limit``) its scene index,
        when it was first flagged, where it was and how far from its goal.
    """
    flags = stalls(t, pos, goal, tol)
    ever = flags.any(axis=0)
    events = []
    for a in np.nonzero(ever)[0][:limit]:
        k = int(np.argmax(flags[:, a]))
        p = np.asarray(pos[k, a], dtype=float)
        events.append({"agent": int(agents[a]), "time": float(t[k]),
                       "position": [float(p[0]), float(p[1])],
                       "distance_to_goal": float(np.linalg.norm(p - goal[a]))})
    return {"stalled_agents": int(ever.sum()),
            "stalled_at_end": int(flags[-1].sum()) if len(flags) else 0,
            "stall_time": min((e["time"] for e in events), default=None),
            "stall_events": events}
