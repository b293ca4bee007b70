"""The ``random`` formation: seeded random scenes with agents of mixed radii,
passive crossers and static discs.

Two ways to get one:

* ``[formation] kind = "random"`` in a scene file: agents only (a formation
  generator returns agents). Static discs of such a scene go in
  ``[[obstacles]]`` as usual; the generator then knows nothing of them, so
  keep them outside ``region`` or use the function below.
* :func:`random_scene_document` (scripts and tests): a complete scene
  document with the agents written out and, optionally, static discs placed
  so that no start or goal touches them.

Placement is rejection sampling on a uniform grid (near-linear in N). Every
pair of starts, and every pair of goals of controlled agents, is separated by
at least ``r_i + r_j + min_gap``; with the default ``min_gap`` of 0.5 m the
controller's 10 % radius inflation (at most 0.2 m for radii up to 1 m) leaves
every braking barrier ``h_c`` positive at the start, which is the entry
condition of the guarantee (see docs/safety.md).

Passive agents start anywhere in the region (clear of the others) and move at
a constant speed drawn from ``passive_speed`` towards a random point of the
region, so they cross the controlled agents' paths. Their goal is their start
(unused: a passive agent has no controller).

Example::

    [formation]
    kind = "random"
    agents = 12              # controlled agents
    passive = 2              # passive agents, in addition
    region = [10.0, 10.0]    # full width and height, in [m], centred on `center`
    radius_range = [0.3, 0.7]
    passive_speed = [0.3, 0.8]
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import SceneError
from ..fields import Fields
from ..spec import MAX_AGENTS, AgentSpec
from .base import Formation

MAX_ATTEMPTS_PER_DISC = 400
"""Rejection-sampling tries per placed disc before giving up with an error."""

MAX_FILL = 0.35
"""Largest fraction of the region that the separation discs of one layer
(starts or goals) may cover; denser requests fail at once instead of after
a long search (random packing jams near 0.5)."""


@dataclass(frozen=True)
class RandomSceneConfig:
    """What :func:`generate` places.

    Attributes:
        agents: Number of controlled agents.
        passive: Number of passive (constant-velocity) agents, in addition.
        obstacles: Number of static discs (only :func:`random_scene_document`).
        region: Full width and height (w, h) of the placement region, in [m].
        center: Centre (x, y) of the region, in [m].
        radius_range: Agent radii are uniform in [lo, hi], in [m].
        obstacle_radius_range: Static disc radii are uniform in [lo, hi], in [m].
        min_gap: Smallest surface gap between two starts, two goals, or a
            start/goal and a static disc, in [m].
        min_travel: Smallest start-goal distance of a controlled agent, in [m].
        passive_speed: Passive agents' speed is uniform in [lo, hi], in [m/s].
    """

    agents: int
    passive: int = 0
    obstacles: int = 0
    region: tuple[float, float] = (10.0, 10.0)
    center: tuple[float, float] = (0.0, 0.0)
    radius_range: tuple[float, float] = (0.3, 0.7)
    obstacle_radius_range: tuple[float, float] = (0.3, 1.0)
    min_gap: float = 0.5
    min_travel: float = 2.0
    passive_speed: tuple[float, float] = (0.3, 0.8)

    def check(self, where: str = "formation") -> None:
        """Raise :class:`SceneError` if the request is impossible or too dense."""
        def err(key: str, problem: str) -> SceneError:
            return SceneError(f"{where}.{key}", problem)

        total = self.agents + self.passive
        if total < 1:
            raise err("agents", "a random scene needs at least one agent")
        if total > MAX_AGENTS:
            raise err("agents", f"at most {MAX_AGENTS} agents in all, got {total}")
        for key in ("radius_range", "obstacle_radius_range", "passive_speed"):
            lo, hi = getattr(self, key)
            if not (0 <= lo <= hi):
                raise err(key, f"must be [lo, hi] with 0 <= lo <= hi, got {[lo, hi]}")
        if self.radius_range[0] <= 0:
            raise err("radius_range", f"radii must be > 0, got {list(self.radius_range)}")
        if self.obstacles and self.obstacle_radius_range[0] <= 0:
            raise err("obstacle_radius_range",
                      f"radii must be > 0, got {list(self.obstacle_radius_range)}")
        w, h = self.region
        if not (w > 0 and h > 0):
            raise err("region", f"width and height must be > 0, got {[w, h]}")
        r_hi = self.radius_range[1]
        if 2 * r_hi + self.min_gap > min(w, h):
            raise err("region", f"{[w, h]} m is too small for agents of radius {r_hi:g} m")
        if self.min_travel > math.hypot(w, h):
            raise err("min_travel", f"{self.min_travel:g} m exceeds the region's diagonal")
        # Area of each disc's exclusion zone (radius r + gap/2) in one layer.
        r_mean = 0.5 * sum(self.radius_range)
        zone = math.pi * (r_mean + 0.5 * self.min_gap) ** 2
        o_mean = 0.5 * sum(self.obstacle_radius_range)
        obs = self.obstacles * math.pi * (o_mean + 0.5 * self.min_gap) ** 2
        fill = (total * zone + obs) / (w * h)
        if fill > MAX_FILL:
            raise err("agents", f"{total} agents (and {self.obstacles} discs) cover "
                                f"{100 * fill:.0f} % of the {w:g} x {h:g} m region; at most "
                                f"{100 * MAX_FILL:.0f} % can be placed (enlarge region)")


class _Layer:
    """Discs placed so far in one layer, bucketed on a grid for fast checks."""

    def __init__(self, cell: float):
        self.cell = cell
        self.buckets: dict[tuple[int, int], list[tuple[float, float, float]]] = {}

    def _key(self, x: float, y: float) -> tuple[int, int]:
        return (int(math.floor(x / self.cell)), int(math.floor(y / self.cell)))

    def free(self, x: float, y: float, r: float, gap: float) -> bool:
        kx, ky = self._key(x, y)
        reach = int(math.ceil((r + gap) / self.cell)) + 1
        for dx in range(-reach, reach + 1):
            for dy in range(-reach, reach + 1):
                for (ox, oy, orad) in self.buckets.get((kx + dx, ky + dy), ()):
                    if math.hypot(x - ox, y - oy) < r + orad + gap:
                        return False
        return True

    def add(self, x: float, y: float, r: float) -> None:
        self.buckets.setdefault(self._key(x, y), []).append((x, y, r))


def generate(cfg: RandomSceneConfig, rng: np.random.Generator, dynamics: str,
             where: str = "formation"
             ) -> tuple[list[AgentSpec], list[tuple[tuple[float, float], float]]]:
    """Place the agents and static discs of ``cfg``.

    Args:
        cfg: What to place.
        rng: The scene's random generator (all randomness comes from it).
        dynamics: Vehicle name of the agents.
        where: Field path used in error messages.

    Returns:
        ``(agents, discs)``: controlled agents first, then passive ones; discs
        as ``((x, y), radius)``.

    Raises:
        SceneError: If the request is too dense or placement fails.
    """
    cfg.check(where)
    cx, cy = cfg.center
    w, h = cfg.region
    r_max = max(cfg.radius_range[1], cfg.obstacle_radius_range[1] if cfg.obstacles else 0.0)
    cell = max(2.0 * r_max + cfg.min_gap, 1e-3)
    starts, goals = _Layer(cell), _Layer(cell)

    def sample(layer: _Layer, r: float, also: _Layer | None = None,
               avoid: tuple[float, float, float] | None = None) -> tuple[float, float]:
        for _ in range(MAX_ATTEMPTS_PER_DISC):
            x = cx + rng.uniform(-0.5 * w + r, 0.5 * w - r)
            y = cy + rng.uniform(-0.5 * h + r, 0.5 * h - r)
            if avoid is not None and math.hypot(x - avoid[0], y - avoid[1]) < avoid[2]:
                continue
            if layer.free(x, y, r, cfg.min_gap) and (also is None
                                                     or also.free(x, y, r, cfg.min_gap)):
                return x, y
        raise SceneError(f"{where}.agents",
                         f"could not place disc {count[0]} without overlap after "
                         f"{MAX_ATTEMPTS_PER_DISC} tries (enlarge region or lower min_gap)")

    count = [0]
    # Static discs block both layers: no start and no goal may touch them.
    obstacles = _Layer(cell)
    discs = []
    for _ in range(cfg.obstacles):
        r = float(rng.uniform(*cfg.obstacle_radius_range))
        x, y = sample(obstacles, r)
        obstacles.add(x, y, r)
        starts.add(x, y, r)
        goals.add(x, y, r)
        discs.append(((x, y), r))
        count[0] += 1

    agents = []
    for i in range(cfg.agents):
        r = float(rng.uniform(*cfg.radius_range))
        x, y = sample(starts, r)
        starts.add(x, y, r)
        gx, gy = sample(goals, r, avoid=(x, y, cfg.min_travel))
        goals.add(gx, gy, r)
        agents.append(AgentSpec(position=(x, y), goal=(gx, gy), radius=r, dynamics=dynamics))
        count[0] += 1
    for i in range(cfg.passive):
        r = float(rng.uniform(*cfg.radius_range))
        x, y = sample(starts, r)
        starts.add(x, y, r)
        # Aim at a random point of the central half of the region: it crosses paths.
        tx = cx + rng.uniform(-0.25 * w, 0.25 * w)
        ty = cy + rng.uniform(-0.25 * h, 0.25 * h)
        d = np.array([tx - x, ty - y])
        norm = float(np.linalg.norm(d))
        direction = d / norm if norm > 1e-9 else np.array([1.0, 0.0])
        speed = float(rng.uniform(*cfg.passive_speed))
        agents.append(AgentSpec(position=(x, y), goal=(x, y), radius=r,
                                velocity=(float(speed * direction[0]),
                                          float(speed * direction[1])),
                                passive=True, dynamics=dynamics))
        count[0] += 1
    return agents, discs


def _range(f: Fields, key: str, default: tuple[float, float]) -> tuple[float, float]:
    lo, hi = f.vec2(key, default)
    if lo < 0 or hi < lo:
        raise f.error(key, f"must be [lo, hi] with 0 <= lo <= hi, got {[lo, hi]}")
    return lo, hi


def config_from_fields(f: Fields) -> RandomSceneConfig:
    """Read a ``[formation] kind = "random"`` table (every key but ``kind``)."""
    d = RandomSceneConfig(agents=1)
    n = f.integer("agents", minimum=0, maximum=MAX_AGENTS)
    passive = f.integer("passive", 0, minimum=0, maximum=MAX_AGENTS)
    region = f.vec2("region", d.region)
    if min(region) <= 0:
        raise f.error("region", f"width and height must be > 0, got {list(region)}")
    radius_range = _range(f, "radius_range", d.radius_range)
    if radius_range[0] <= 0:
        raise f.error("radius_range", f"radii must be > 0, got {list(radius_range)}")
    return RandomSceneConfig(
        agents=n, passive=passive, region=region, center=f.vec2("center", d.center),
        radius_range=radius_range,
        min_gap=f.number("min_gap", d.min_gap, minimum=0.0, maximum=1.0e3),
        min_travel=f.number("min_travel", d.min_travel, minimum=0.0),
        passive_speed=_range(f, "passive_speed", d.passive_speed))


def random_formation(f: Fields, rng: np.random.Generator, dynamics: str) -> list[AgentSpec]:
    """``[formation] kind = "random"``: seeded random starts and goals (module doc)."""
    cfg = config_from_fields(f)
    agents, _ = generate(cfg, rng, dynamics, where=f.path)
    return agents


def random_scene_document(seed: int, n: int, *, passive: int = 0, obstacles: int = 0,
                          region: tuple[float, float] | None = None,
                          radius_range: tuple[float, float] = (0.3, 0.7),
                          obstacle_radius_range: tuple[float, float] = (0.3, 1.0),
                          passive_speed: tuple[float, float] = (0.3, 0.8),
                          min_gap: float = 0.5, min_travel: float = 2.0,
                          duration: float = 60.0, timestep: float = 0.05,
                          method: str = "cbfvo", dynamics: str = "double_integrator",
                          name: str | None = None, params: dict[str, Any] | None = None,
                          **extra_tables: Any) -> dict[str, Any]:
    """A complete random scene document (agents and static discs written out).

    Args:
        seed: Seed of the placement and of the scene.
        n: Number of controlled agents.
        passive: Number of passive agents.
        obstacles: Number of static discs.
        region: (w, h) in [m]; default: a square whose area gives about
            20 m^2 per object (at least 8 x 8 m).
        radius_range, obstacle_radius_range, passive_speed, min_gap, min_travel:
            See :class:`RandomSceneConfig`.
        duration, timestep, method, dynamics, name, params: Scene fields.
        extra_tables: Further top-level tables (e.g. ``perturbation={...}``).

    Returns:
        A dict that :func:`mjcbf.scenefile.load_scene` accepts.
    """
    if region is None:
        side = max(8.0, math.sqrt(20.0 * (n + passive + obstacles)))
        region = (side, side)
    cfg = RandomSceneConfig(agents=n, passive=passive, obstacles=obstacles,
                            region=(float(region[0]), float(region[1])),
                            radius_range=radius_range,
                            obstacle_radius_range=obstacle_radius_range, min_gap=min_gap,
                            min_travel=min_travel, passive_speed=passive_speed)
    rng = np.random.default_rng(seed)
    agents, discs = generate(cfg, rng, dynamics, where="random_scene")
    doc: dict[str, Any] = {
        "name": name or f"random{n}p{passive}o{obstacles}-s{seed}",
        "description": f"random scene: {n} agents, {passive} passive, {obstacles} discs",
        "dynamics": dynamics, "method": method, "timestep": timestep, "duration": duration,
        "seed": seed,
        "agents": [{"position": list(a.position), "goal": list(a.goal), "radius": a.radius,
                    "velocity": list(a.velocity), "passive": a.passive} for a in agents],
        "obstacles": [{"position": list(p), "radius": r} for p, r in discs],
    }
    if params:
        doc["params"] = dict(params)
    doc.update(extra_tables)
    return doc


FORMATION = Formation(
    generate=random_formation,
    description="seeded random starts and goals of agents with mixed radii, optionally with "
                "passive crossers",
)


__all__ = ["RandomSceneConfig", "generate", "random_formation", "random_scene_document",
           "config_from_fields", "FORMATION"]
