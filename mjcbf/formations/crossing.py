"""The ``crossing`` formation (scale scenes).

``[formation] kind = "crossing"``: two or four groups cross a
square of side ``side`` centred at ``center``. Group 0 starts left of the
square and heads right, group 1 the reverse; with four groups, group 2 starts
below and heads up, group 3 the reverse. Each group's start region is a
``side`` x ``depth`` band outside one edge of the square, holding a lattice of
``2 n_g`` points at ``spacing``; a group's starts are a random half of its
band's lattice and the opposite group's goals are the other half, so starts
never overlap, goals never overlap, and no goal lies on a start. Each point is
jittered uniformly by at most ``jitter`` per axis, so centres stay at least
``spacing - 2 jitter`` apart (checked: at least the agents' diameter).

Keys (defaults in brackets): ``agents`` (required), ``groups`` [4],
``spacing`` [2.5 m], ``agent_radius`` [0.5 m], ``jitter`` [0.25 m],
``side`` [the lattice band's width, ``spacing * ceil(sqrt(2 n_g))``],
``center`` [[0, 0]]. Deterministic given the scene's ``seed``.

The built-in scene (``mjcbf run crossing --agents N``) runs for
:data:`CROSSING_DURATION`, senses within the suggested radius of
:func:`mjcbf.controllers.cbfvo.default_sensing_radius` and records every 10th
step as float32 (``[record]``, :mod:`mjcbf.tables.record`).
"""

from __future__ import annotations

import math

import numpy as np

from ..fields import Fields
from ..spec import MAX_AGENTS, AgentSpec
from .base import Formation

CROSSING_DURATION = 300.0
"""Episode limit of the built-in ``mjcbf run crossing`` scene, in [s]: a
1000-agent crossing travels about 115 m at ``v_pref = 1 m/s``."""

CROSSING_TIMESTEP = 0.05
"""Time step of the built-in ``mjcbf run crossing`` scene, in [s]."""

CROSSING_AGENT_RADIUS = 0.5
"""Default agent radius of the formation (``agent_radius``), in [m]."""


def _band_lattice(n_points: int, side: float, spacing: float) -> np.ndarray:
    """``n_points`` lattice points (P, 2) in a band of width ``side`` along x,
    starting at y = 0 and growing in +y (away from the square), in [m]."""
    ncol = max(1, int(math.floor(side / spacing + 1e-9)))
    nrow = int(math.ceil(n_points / ncol))
    x0 = -0.5 * (ncol - 1) * spacing
    cols, rows = np.meshgrid(np.arange(ncol), np.arange(nrow))
    pts = np.stack([x0 + cols.ravel() * spacing, (rows.ravel() + 0.5) * spacing], axis=1)
    return pts[:n_points]


def crossing_formation(f: Fields, rng: np.random.Generator, dynamics: str) -> list[AgentSpec]:
    """Two or four groups crossing a square (see the module docstring)."""
    n = f.integer("agents", minimum=2, maximum=MAX_AGENTS)
    groups = f.integer("groups", 4)
    if groups not in (2, 4):
        raise f.error("groups", f"must be 2 or 4, got {groups}")
    radius = f.number("agent_radius", CROSSING_AGENT_RADIUS, positive=True)
    spacing = f.number("spacing", 2.5, positive=True)
    jitter = f.number("jitter", 0.25, minimum=0.0)
    if spacing - 2.0 * jitter < 2.0 * radius:
        raise f.error("spacing", f"spacing - 2 jitter = {spacing - 2 * jitter:g} m is less "
                                 f"than the agents' diameter {2 * radius:g} m (starts overlap)")
    sizes = [n // groups + (1 if g < n % groups else 0) for g in range(groups)]
    ng = max(sizes)
    side_default = spacing * math.ceil(math.sqrt(2 * ng))
    side = f.number("side", side_default, positive=True)
    if side < spacing:
        raise f.error("side", f"must be >= spacing ({spacing:g} m), got {side:g}")
    center = np.array(f.vec2("center", (0.0, 0.0)))
    half = 0.5 * side
    # Unit direction of travel of each group and its band's outward normal.
    heading = [np.array(d, dtype=float) for d in ((1, 0), (-1, 0), (0, 1), (0, -1))][:groups]
    bands = []
    for d in heading:
        # The band behind the start edge: local y runs away from the square.
        out = -d
        tangent = np.array([-out[1], out[0]])
        lattice = _band_lattice(2 * ng, side, spacing)
        pts = center + out * half + lattice[:, :1] * tangent + lattice[:, 1:] * out
        bands.append(pts[rng.permutation(len(pts))])
    agents = []
    for g, d in enumerate(heading):
        opposite = g ^ 1  # 0<->1, 2<->3
        starts = bands[g][:sizes[g]]
        goals = bands[opposite][ng:ng + sizes[g]]
        starts = starts + rng.uniform(-jitter, jitter, size=starts.shape)
        goals = goals + rng.uniform(-jitter, jitter, size=goals.shape)
        for p0, q in zip(starts, goals):
            agents.append(AgentSpec(position=(float(p0[0]), float(p0[1])),
                                    goal=(float(q[0]), float(q[1])),
                                    radius=radius, dynamics=dynamics))
    return agents


def builtin_params() -> dict[str, float]:
    """``[params]`` of the built-in crossing: the sensing radius suggested by
    :func:`mjcbf.controllers.cbfvo.default_sensing_radius` for the default
    parameters (v_max 2 m/s, u_max 1 m/s^2, alpha_c 10/s), the built-in time
    step and radius 0.5 m agents: 10.1 m."""
    from ..controllers.cbfvo import default_sensing_radius
    from ..params import Params

    radius = default_sensing_radius(Params(), CROSSING_TIMESTEP, CROSSING_AGENT_RADIUS,
                                    CROSSING_AGENT_RADIUS)
    return {"sensing_radius": radius}


FORMATION = Formation(
    generate=crossing_formation,
    description="two or four groups cross a square from opposite sides (scale scenes)",
    scene={"timestep": CROSSING_TIMESTEP, "duration": CROSSING_DURATION, "seed": 0,
           "record": {"every": 10, "dtype": "float32"}},
    params=builtin_params,
)


__all__ = ["crossing_formation", "builtin_params", "FORMATION", "CROSSING_DURATION",
           "CROSSING_TIMESTEP", "CROSSING_AGENT_RADIUS"]
