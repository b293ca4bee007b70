"""The ``random3d`` formation: seeded random starts and goals in a box.

``agents`` agents with radii uniform in ``radius_range``, starts and goals
drawn uniformly in the box ``region`` (width, depth, height) above the floor
(its lower face at ``floor_gap``), by rejection sampling: every two starts,
and every two goals, are at least ``r_i + r_j + min_gap`` apart (so every
braking barrier starts positive for agents at rest, the guarantee's entry
condition, as in the planar ``random`` formation), and every start is at
least ``min_travel`` from its goal.

Keys (defaults in brackets): ``agents`` (required), ``region`` [[10, 10, 6]
m], ``radius_range`` [[0.3, 0.6] m], ``min_gap`` [0.5 m], ``min_travel``
[3 m], ``floor_gap`` [0.5 m]. The agents' vehicle must move in space
(``dynamics = "double_integrator_3d"``). Deterministic given the scene's
``seed``.
"""

from __future__ import annotations

import math

import numpy as np

from ..fields import Fields, kind_of
from ..spec import MAX_AGENTS, AgentSpec
from .base import Formation

MAX_ATTEMPTS = 400
"""Rejection-sampling tries per placed start or goal before giving up."""
MAX_FILL = 0.3
"""Largest fraction of the box the separation balls of one layer may fill."""


def _triple(f: Fields, key: str, default, count: int) -> tuple[float, ...]:
    value = f.raw(key, default)
    if not isinstance(value, (list, tuple)) or len(value) != count or not all(
            isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c)
            and c >= 0 for c in value):
        raise f.error(key, f"must be a list of {count} finite numbers >= 0, got "
                           f"{kind_of(value)}")
    return tuple(float(c) for c in value)


def random3d_formation(f: Fields, rng: np.random.Generator, dynamics: str) -> list[AgentSpec]:
    """Random starts and goals in a box, separated as the planar ``random``."""
    n = f.integer("agents", minimum=1, maximum=MAX_AGENTS)
    w, d, h = _triple(f, "region", [10.0, 10.0, 6.0], 3)
    lo, hi = _triple(f, "radius_range", [0.3, 0.6], 2)
    gap = f.number("min_gap", 0.5, minimum=0.0)
    travel = f.number("min_travel", 3.0, minimum=0.0)
    floor = f.number("floor_gap", 0.5, minimum=0.0)
    if not 0 < lo <= hi:
        raise f.error("radius_range", f"must be [lo, hi] with 0 < lo <= hi, got {[lo, hi]}")
    if min(w, d, h) <= 2 * hi + gap:
        raise f.error("region", f"{[w, d, h]} m is too small for agents of radius {hi:g} m")
    if travel > math.sqrt(w * w + d * d + h * h):
        raise f.error("min_travel", f"{travel:g} m exceeds the region's diagonal")
    zone = 4.0 / 3.0 * math.pi * (0.5 * (lo + hi) + 0.5 * gap) ** 3
    if n * zone > MAX_FILL * w * d * h:
        raise f.error("agents", f"{n} agents fill more than {MAX_FILL:.0%} of the "
                                f"{w:g} x {d:g} x {h:g} m region; enlarge region")
    radii = rng.uniform(lo, hi, size=n)
    box_lo = np.array([-0.5 * w, -0.5 * d, floor])
    box_hi = np.array([0.5 * w, 0.5 * d, floor + h])
    starts = _place(rng, radii, box_lo, box_hi, gap, None, 0.0, f)
    goals = _place(rng, radii, box_lo, box_hi, gap, starts, travel, f)
    return [AgentSpec(position=tuple(float(v) for v in s), goal=tuple(float(v) for v in g),
                      radius=float(r), velocity=(0.0, 0.0, 0.0), dynamics=dynamics)
            for s, g, r in zip(starts, goals, radii)]


def _place(rng, radii, box_lo, box_hi, gap, other, travel, f) -> np.ndarray:
    """Centres (n, 3) of balls of ``radii`` inside the box, ``gap`` apart
    (surface to surface), each at least ``travel`` from ``other[k]``."""
    out = np.zeros((len(radii), 3))
    for k, r in enumerate(radii):
        for _ in range(MAX_ATTEMPTS):
            p = rng.uniform(box_lo + r, box_hi - r)
            if k and np.any(np.linalg.norm(out[:k] - p, axis=1) < radii[:k] + r + gap):
                continue
            if other is not None and np.linalg.norm(p - other[k]) < travel:
                continue
            out[k] = p
            break
        else:
            raise f.error("agents", f"could not place agent {k} after {MAX_ATTEMPTS} tries; "
                                    f"enlarge region or lower min_gap / min_travel")
    return out


FORMATION = Formation(
    generate=random3d_formation,
    description="random starts and goals in a 10 x 10 x 6 m box, mixed radii 0.3-0.6 m "
                "(3-D double integrators)",
    scene={"timestep": 0.05, "duration": 90.0, "seed": 0,
           "dynamics": "double_integrator_3d"},
    table={"region": [10.0, 10.0, 6.0], "radius_range": [0.3, 0.6]},
    agents=20,
)
