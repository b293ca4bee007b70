"""The ``layers`` formation: two layers of agents crossing in space.

Two square-ish grids of agents (``agents`` in all, split in half) at heights
``z_low`` and ``z_high``; the low layer starts at ``x = -length / 2`` and
flies to ``x = +length / 2`` at the high layer's height, the high layer the
other way down, so both layers pass through each other in the middle. Grid
spacing ``spacing`` in x and y; each start gets Gaussian noise ``noise_std``
per coordinate (the goal is the noiseless target, shifted by the same noise
in y so that grids stay aligned).

Keys (defaults in brackets): ``agents`` (required, even), ``length``
[16 m], ``spacing`` [2.5 m], ``z_low`` [2 m], ``z_high`` [6 m],
``agent_radius`` [0.5 m], ``noise_std`` [0 m]. The agents' vehicle must move
in space (``dynamics = "double_integrator_3d"``, the built-in scene's).
Deterministic given the scene's ``seed``.
"""

from __future__ import annotations

import math

import numpy as np

from ..fields import Fields
from ..spec import MAX_AGENTS, AgentSpec
from .base import Formation


def layers_formation(f: Fields, rng: np.random.Generator, dynamics: str) -> list[AgentSpec]:
    """Two grids crossing through each other while swapping heights."""
    n = f.integer("agents", minimum=2, maximum=MAX_AGENTS)
    if n % 2:
        raise f.error("agents", f"must be even (two layers of equal size), got {n}")
    length = f.number("length", 16.0, positive=True)
    spacing = f.number("spacing", 2.5, positive=True)
    z_low = f.number("z_low", 2.0)
    z_high = f.number("z_high", 6.0)
    agent_r = f.number("agent_radius", 0.5, positive=True)
    noise = f.number("noise_std", 0.0, minimum=0.0)
    if spacing <= 2.0 * agent_r:
        raise f.error("spacing", f"must exceed the agents' diameter {2 * agent_r:g} m, "
                                 f"got {spacing:g}")
    if z_high - z_low <= 2.0 * agent_r:
        raise f.error("z_high", f"must exceed z_low by more than the agents' diameter, got "
                                f"z_low {z_low:g}, z_high {z_high:g}")
    if z_low <= agent_r:
        raise f.error("z_low", f"must exceed the agent radius {agent_r:g} m (the floor), got "
                               f"{z_low:g}")
    half = n // 2
    cols = math.ceil(math.sqrt(half))
    rows = math.ceil(half / cols)
    agents = []
    for layer, (z0, z1, sign) in enumerate(((z_low, z_high, 1.0), (z_high, z_low, -1.0))):
        for k in range(half):
            r, c = divmod(k, cols)
            x = (r - 0.5 * (rows - 1)) * spacing
            y = (c - 0.5 * (cols - 1)) * spacing
            start = np.array([-sign * 0.5 * length + x, y, z0])
            goal = np.array([sign * 0.5 * length + x, y, z1])
            if noise > 0:
                start = start + rng.normal(0.0, noise, size=3)
            agents.append(AgentSpec(position=tuple(float(v) for v in start),
                                    goal=tuple(float(v) for v in goal), radius=agent_r,
                                    velocity=(0.0, 0.0, 0.0), dynamics=dynamics))
    return agents


FORMATION = Formation(
    generate=layers_formation,
    description="two layers of agents cross through each other while swapping heights "
                "(3-D double integrators, 16 m apart, 2 m and 6 m up)",
    scene={"timestep": 0.05, "duration": 60.0, "seed": 0,
           "dynamics": "double_integrator_3d"},
    table={"length": 16.0, "spacing": 2.5, "z_low": 2.0, "z_high": 6.0,
           "agent_radius": 0.5, "noise_std": 0.005},
    agents=16,
)
