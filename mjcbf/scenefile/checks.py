"""Checks of a whole scene that no single field can make: unique agent
names and non-overlapping starts."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..errors import SceneError
from ..shapes import SHAPES
from ..spec import AgentSpec, ObstacleSpec


def check_names(agents: Sequence[AgentSpec], source: str) -> None:
    """Reject two agents with the same ``name``."""
    seen: dict[str, int] = {}
    for i, a in enumerate(agents):
        if a.name is None:
            continue
        if a.name in seen:
            raise SceneError(f"agents[{i}].name",
                             f"duplicate name {a.name!r} (also agent {seen[a.name]})", source)
        seen[a.name] = i


MAX_COORDINATE = 1.0e6
"""Largest |coordinate| of a start, goal or obstacle centre [m] (beyond it
MuJoCo's single-step arithmetic loses the agents' size)."""


def check_extent(agents: Sequence[AgentSpec], obstacles: Sequence[ObstacleSpec],
                 source: str) -> None:
    """Reject coordinates beyond :data:`MAX_COORDINATE` and a scene whose
    agents mix planar and 3-D positions (before the overlap grid sees them)."""
    for kind, items, keys in (("agents", agents, ("position", "goal")),
                              ("obstacles", obstacles, ("position",))):
        for i, item in enumerate(items):
            for key in keys:
                v = getattr(item, key)
                if max(abs(float(c)) for c in v) > MAX_COORDINATE:
                    raise SceneError(f"{kind}[{i}].{key}",
                                     f"must be within +-{MAX_COORDINATE:g} m, got {list(v)}",
                                     source)
    dims = {len(a.position) for a in agents}
    if len(dims) > 1:
        first = {d: next(i for i, a in enumerate(agents) if len(a.position) == d) for d in dims}
        raise SceneError("agents", "one scene moves in one dimension; agents "
                         + " and ".join(f"{i} has {d} coordinates"
                                        for d, i in sorted(first.items())), source)


def check_overlaps(agents: Sequence[AgentSpec], obstacles: Sequence[ObstacleSpec],
                   source: str) -> None:
    """Reject starts where true geometries overlap (agent-agent, agent-disc)."""
    check_extent(agents, obstacles, source)
    if len(agents) >= 2:
        pos = np.array([a.position for a in agents])
        rad = np.array([a.radius for a in agents])
        # A uniform grid keeps this near-linear for thousands of agents.
        cell = max(2.0 * float(rad.max()), 1e-6)
        keys = np.floor(pos / cell).astype(np.int64)
        buckets: dict[tuple[int, int], list[int]] = {}
        # Buckets by (x, y) only: a pair overlapping in space is near in the plane too.
        for idx, (kx, ky) in enumerate(keys[:, :2]):
            buckets.setdefault((int(kx), int(ky)), []).append(idx)
        for (kx, ky), members in buckets.items():
            cand = [j for dx in (-1, 0, 1) for dy in (-1, 0, 1)
                    for j in buckets.get((kx + dx, ky + dy), ())]
            cand_arr = np.array(cand)
            for i in members:
                others = cand_arr[cand_arr > i]
                if others.size == 0:
                    continue
                d = np.linalg.norm(pos[others] - pos[i], axis=1)
                bad = np.nonzero(d < rad[others] + rad[i])[0]
                if bad.size:
                    j = int(others[bad[0]])
                    raise SceneError(
                        f"agents[{max(i, j)}].position",
                        f"start overlaps agent {min(i, j)} (centre distance "
                        f"{float(d[bad[0]]):.3f} m < sum of radii "
                        f"{float(rad[i] + rad[j]):.3f} m)", source)
    for k, o in enumerate(obstacles):
        for i, a in enumerate(agents):
            gap = obstacle_distance(o, np.array(a.position)) - a.radius
            if gap < 0:
                raise SceneError(f"agents[{i}].position",
                                 f"start overlaps obstacles[{k}] (penetration {-gap:.3f} m)",
                                 source)


def obstacle_distance(o: ObstacleSpec, point: np.ndarray) -> float:
    """Distance from a point to the obstacle's surface (negative inside), in [m]."""
    return SHAPES.get(o.shape)().signed_distance(o, point)


__all__ = ["check_names", "check_overlaps", "obstacle_distance"]
