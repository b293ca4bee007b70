"""Per-agent observations of the environments: own state, nearest neighbours,
nearest static obstacles.

One agent's observation is a float32 vector of
``4 + 5 * k + 3 * k_obs`` entries (:class:`ObservationLayout`):

* ``goal - p`` (2) in [m] and ``v`` (2) in [m/s] of the agent itself;
* for each of the ``k`` nearest other agents (passive and parked agents
  included, nearest centre first): relative position ``p_j - p`` (2) in [m],
  relative velocity ``v_j - v`` (2) in [m/s] and a presence flag (1); absent
  slots (fewer agents, or beyond ``sensing_radius``) are all zeros;
* for each of the ``k_obs`` nearest static obstacles (smallest
  ``|c - p| - bounding radius`` first): relative position of its centre
  ``c - p`` (2) in [m] and its bounding radius (1) in [m]; absent slots are
  zeros (a real obstacle's bounding radius is > 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

OWN = 4
NEIGHBOUR = 5
OBSTACLE = 3


@dataclass(frozen=True)
class ObservationLayout:
    """Sizes of one agent's observation.

    Attributes:
        k: Neighbour slots.
        k_obs: Obstacle slots.
    """

    k: int = 4
    k_obs: int = 2

    @property
    def size(self) -> int:
        """Entries of one agent's observation."""
        return OWN + NEIGHBOUR * self.k + OBSTACLE * self.k_obs

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(low, high)`` (size,) float32: unbounded except the presence flags
        (``[0, 1]``) and obstacle radii (``>= 0``)."""
        low = np.full(self.size, -np.inf, dtype=np.float32)
        high = np.full(self.size, np.inf, dtype=np.float32)
        flags = OWN + NEIGHBOUR * np.arange(self.k) + 4
        low[flags], high[flags] = 0.0, 1.0
        radii = OWN + NEIGHBOUR * self.k + OBSTACLE * np.arange(self.k_obs) + 2
        low[radii] = 0.0
        return low, high


@numba.njit(cache=True)
def _fill(P, V, idx, goals, obs_c, obs_r, k, k_obs, sensing_radius, out):
    """Every slot of ``out`` (n, size), zeroed by the caller, for agents
    ``idx`` (n,) of positions ``P`` (N, 2) and velocities ``V`` (N, 2).

    Nearest first; among equal distances the lower index first.
    """
    N = P.shape[0]
    M = obs_r.shape[0]
    best_d = np.empty(max(k, k_obs, 1))
    best_j = np.empty(max(k, k_obs, 1), dtype=np.int64)
    for n in range(idx.shape[0]):
        i = idx[n]
        px, py, vx, vy = P[i, 0], P[i, 1], V[i, 0], V[i, 1]
        out[n, 0] = goals[n, 0] - px
        out[n, 1] = goals[n, 1] - py
        out[n, 2] = vx
        out[n, 3] = vy
        m = 0  # slots filled, sorted by (distance, index)
        for j in range(N):
            if j == i:
                continue
            dx = P[j, 0] - px
            dy = P[j, 1] - py
            d = math.sqrt(dx * dx + dy * dy)
            if not d <= sensing_radius:
                continue
            m = _insert(best_d, best_j, m, k, d, j)
        for s in range(m):
            j = best_j[s]
            base = OWN + NEIGHBOUR * s
            out[n, base] = P[j, 0] - px
            out[n, base + 1] = P[j, 1] - py
            out[n, base + 2] = V[j, 0] - vx
            out[n, base + 3] = V[j, 1] - vy
            out[n, base + 4] = 1.0
        m = 0
        for j in range(M):
            dx = obs_c[j, 0] - px
            dy = obs_c[j, 1] - py
            m = _insert(best_d, best_j, m, k_obs, math.sqrt(dx * dx + dy * dy) - obs_r[j], j)
        for s in range(m):
            j = best_j[s]
            base = OWN + NEIGHBOUR * k + OBSTACLE * s
            out[n, base] = obs_c[j, 0] - px
            out[n, base + 1] = obs_c[j, 1] - py
            out[n, base + 2] = obs_r[j]


@numba.njit(cache=True, inline="always")
def _insert(best_d, best_j, m, k, d, j):
    """Insert ``(d, j)`` into the sorted first ``m`` of ``k`` slots; the new ``m``."""
    if k == 0 or (m == k and not d < best_d[m - 1]):
        return m
    s = m if m < k else k - 1
    while s > 0 and d < best_d[s - 1]:
        best_d[s] = best_d[s - 1]
        best_j[s] = best_j[s - 1]
        s -= 1
    best_d[s] = d
    best_j[s] = j
    return m + 1 if m < k else m


class Observer:
    """Builds the observations of the controlled agents of one world.

    Args:
        layout: Slot counts.
        agents: Scene indices of the observed agents (n,).
        goals: Their goals (n, 2), in [m].
        obstacle_centres: Obstacle centres (M, 2), in [m].
        obstacle_radii: Obstacle bounding radii (M,), in [m].
        sensing_radius: Neighbours farther than this (centre distance, in
            [m]) are not observed.
    """

    def __init__(self, layout: ObservationLayout, agents: np.ndarray, goals: np.ndarray,
                 obstacle_centres: np.ndarray, obstacle_radii: np.ndarray,
                 sensing_radius: float = np.inf):
        self.layout = layout
        self.agents = np.ascontiguousarray(agents, dtype=np.int64)
        self.goals = np.ascontiguousarray(goals, dtype=float)
        self.obs_c = np.ascontiguousarray(np.asarray(obstacle_centres, dtype=float).reshape(-1, 2))
        self.obs_r = np.ascontiguousarray(np.asarray(obstacle_radii, dtype=float).reshape(-1))
        self.sensing_radius = float(sensing_radius)

    def __call__(self, P: np.ndarray, V: np.ndarray) -> np.ndarray:
        """Observations (n, size) float32 for all agents' positions ``P`` (N, 2)
        in [m] and velocities ``V`` (N, 2) in [m/s]."""
        lay = self.layout
        out = np.zeros((len(self.agents), lay.size))
        _fill(np.ascontiguousarray(P, dtype=float), np.ascontiguousarray(V, dtype=float),
              self.agents, self.goals, self.obs_c, self.obs_r, lay.k, lay.k_obs,
              self.sensing_radius, out)
        return out.astype(np.float32)


__all__ = ["ObservationLayout", "Observer", "OWN", "NEIGHBOUR", "OBSTACLE"]
