"""Per-agent observations of the environments: own state, nearest neighbours,
nearest static obstacles.

One agent's observation is a float32 vector of
``2 d + (2 d + 1) k + (d + 1) k_obs`` entries (:class:`ObservationLayout`),
``d`` being the scene's dimension (2 in the plane: ``4 + 5 k + 3 k_obs``; 3
for agents in space: ``6 + 7 k + 4 k_obs``, every vector below with x, y, z):

* ``goal - p`` (d) in [m] and ``v`` (d) in [m/s] of the agent itself;
* for each of the ``k`` nearest other agents (passive and parked agents
  included, nearest centre first): relative position ``p_j - p`` (d) in [m],
  relative velocity ``v_j - v`` (d) in [m/s] and a presence flag (1); absent
  slots (fewer agents, or beyond ``sensing_radius``) are all zeros;
* for each of the ``k_obs`` nearest static obstacles (smallest
  ``|c - p| - bounding radius`` first): relative position of its centre
  ``c - p`` (d) in [m] and its bounding radius (1) in [m]; absent slots are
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
"""Entries of the own, neighbour and obstacle parts of a planar observation
(:class:`ObservationLayout` gives them for any dimension)."""


@dataclass(frozen=True)
class ObservationLayout:
    """Sizes of one agent's observation.

    Attributes:
        k: Neighbour slots.
        k_obs: Obstacle slots.
        dim: Dimension ``d`` of positions and velocities (2 or 3).
    """

    k: int = 4
    k_obs: int = 2
    dim: int = 2

    @property
    def own(self) -> int:
        """Entries of the agent's own part (``2 d``)."""
        return 2 * self.dim

    @property
    def neighbour(self) -> int:
        """Entries of one neighbour slot (``2 d + 1``)."""
        return 2 * self.dim + 1

    @property
    def obstacle(self) -> int:
        """Entries of one obstacle slot (``d + 1``)."""
        return self.dim + 1

    @property
    def size(self) -> int:
        """Entries of one agent's observation."""
        return self.own + self.neighbour * self.k + self.obstacle * self.k_obs

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(low, high)`` (size,) float32: unbounded except the presence flags
        (``[0, 1]``) and obstacle radii (``>= 0``)."""
        low = np.full(self.size, -np.inf, dtype=np.float32)
        high = np.full(self.size, np.inf, dtype=np.float32)
        flags = self.own + self.neighbour * np.arange(self.k) + 2 * self.dim
        low[flags], high[flags] = 0.0, 1.0
        radii = self.own + self.neighbour * self.k + self.obstacle * np.arange(self.k_obs) \
            + self.dim
        low[radii] = 0.0
        return low, high


@numba.njit(cache=True)
def _fill(P, V, idx, goals, obs_c, obs_r, k, k_obs, sensing_radius, out):
    """Every slot of ``out`` (n, size), zeroed by the caller, for agents
    ``idx`` (n,) of positions ``P`` (N, d) and velocities ``V`` (N, d).

    Nearest first; among equal distances the lower index first. Distances
    sum the squares in axis order from 0.0, so a planar one is bit for bit
    ``sqrt(dx * dx + dy * dy)``.
    """
    N, d = P.shape
    M = obs_r.shape[0]
    own, nb, ob = 2 * d, 2 * d + 1, d + 1
    best_d = np.empty(max(k, k_obs, 1))
    best_j = np.empty(max(k, k_obs, 1), dtype=np.int64)
    for n in range(idx.shape[0]):
        i = idx[n]
        for c in range(d):
            out[n, c] = goals[n, c] - P[i, c]
            out[n, d + c] = V[i, c]
        m = 0  # slots filled, sorted by (distance, index)
        for j in range(N):
            if j == i:
                continue
            s = 0.0
            for c in range(d):
                dc = P[j, c] - P[i, c]
                s += dc * dc
            dist = math.sqrt(s)
            if not dist <= sensing_radius:
                continue
            m = _insert(best_d, best_j, m, k, dist, j)
        for slot in range(m):
            j = best_j[slot]
            base = own + nb * slot
            for c in range(d):
                out[n, base + c] = P[j, c] - P[i, c]
                out[n, base + d + c] = V[j, c] - V[i, c]
            out[n, base + 2 * d] = 1.0
        m = 0
        for j in range(M):
            s = 0.0
            for c in range(d):
                dc = obs_c[j, c] - P[i, c]
                s += dc * dc
            m = _insert(best_d, best_j, m, k_obs, math.sqrt(s) - obs_r[j], j)
        for slot in range(m):
            j = best_j[slot]
            base = own + nb * k + ob * slot
            for c in range(d):
                out[n, base + c] = obs_c[j, c] - P[i, c]
            out[n, base + d] = obs_r[j]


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
        layout: Slot counts and the dimension ``d``.
        agents: Scene indices of the observed agents (n,).
        goals: Their goals (n, d), in [m].
        obstacle_centres: Obstacle centres (M, d), in [m].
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
        self.obs_c = np.ascontiguousarray(
            np.asarray(obstacle_centres, dtype=float).reshape(-1, layout.dim))
        self.obs_r = np.ascontiguousarray(np.asarray(obstacle_radii, dtype=float).reshape(-1))
        self.sensing_radius = float(sensing_radius)

    def __call__(self, P: np.ndarray, V: np.ndarray) -> np.ndarray:
        """Observations (n, size) float32 for all agents' positions ``P`` (N, d)
        in [m] and velocities ``V`` (N, d) in [m/s]."""
        lay = self.layout
        out = np.zeros((len(self.agents), lay.size))
        _fill(np.ascontiguousarray(P, dtype=float), np.ascontiguousarray(V, dtype=float),
              self.agents, self.goals, self.obs_c, self.obs_r, lay.k, lay.k_obs,
              self.sensing_radius, out)
        return out.astype(np.float32)


__all__ = ["ObservationLayout", "Observer", "OWN", "NEIGHBOUR", "OBSTACLE"]
