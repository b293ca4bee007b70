"""The scene data model: frozen dataclasses, no parsing.

:mod:`mjcbf.scenefile` reads scene files into these; everything else takes
them as they are. A scene is agents, static obstacles, the method and vehicle
names, timing and seed, parameters, and typed optional tables
(:mod:`mjcbf.tables`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

from .params import Params
from .shapes import SHAPES
from .tables import TABLES, Table

MAX_AGENTS = 20000
"""Upper bound on the number of agents in one scene (a guard against typos)."""


@dataclass(frozen=True)
class AgentSpec:
    """One agent of a scene.

    Attributes:
        position: Start position (x, y), or (x, y, z) for a vehicle that
            moves in space (``Vehicle.dim = 3``), in [m].
        goal: Goal position, as ``position``, in [m].
        radius: True radius of the agent's collision geometry, in [m].
        velocity: Initial velocity (vx, vy) or (vx, vy, vz), in [m/s].
        passive: A passive agent has no controller and keeps its velocity.
        dynamics: Name of the vehicle model (see :mod:`mjcbf.vehicles`).
        heading: Initial heading, in [rad], for vehicles that have one;
            ``None`` points it at the goal.
        name: Optional unique name (default ``agent_<index>``).
    """

    position: tuple[float, ...]
    goal: tuple[float, ...]
    radius: float
    velocity: tuple[float, ...] = (0.0, 0.0)
    passive: bool = False
    dynamics: str = "double_integrator"
    heading: float | None = None
    name: str | None = None


@dataclass(frozen=True)
class ObstacleSpec:
    """A static obstacle of a registered shape (:mod:`mjcbf.shapes`).

    Attributes:
        position: Centre (x, y), or (x, y, z) in a scene whose vehicles move
            in space (a disc is then a sphere), in [m].
        radius: Radius, in [m] (disc, capsule).
        shape: ``"disc"``, ``"box"`` or ``"capsule"``.
        size: Half extents (hx, hy) of a box, or (hx, hy, hz) in space, in [m].
        length: Distance between a capsule's end centres, in [m].
        yaw: Rotation about z, in [rad].
        quat: Rotation of a 3-D obstacle, a unit quaternion (w, x, y, z),
            applied before ``yaw``: the rotation is ``Rz(yaw) R(quat)``
            (:func:`mjcbf.shapes.space.rotation`); the identity in the plane.
    """

    position: tuple[float, ...]
    radius: float = 0.0
    shape: str = "disc"
    size: tuple[float, ...] = (0.0, 0.0)
    length: float = 0.0
    yaw: float = 0.0
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)

    @property
    def bounding_radius(self) -> float:
        """Radius of the smallest centred disc containing the obstacle, in [m]."""
        return SHAPES.get(self.shape)().bounding_radius(self)


@dataclass(frozen=True)
class Scene:
    """A parsed scene. Use :func:`mjcbf.scenefile.load_scene` to make one.

    Attributes:
        name: Scene name (used in output names).
        dynamics: Default vehicle model of the agents.
        method: Controller name (see :mod:`mjcbf.controllers`).
        timestep: Physics and control time step, in [s].
        duration: Episode limit, in [s].
        seed: Seed of every random choice of the scene and run.
        stop_at_goal: End the episode at the first instant every controlled
            agent is inside its goal tolerance (as the authors' model does).
        agents: All agents, the formation's first, then the explicit ones.
        obstacles: Static obstacles.
        params: Controller parameters (vehicle defaults + ``[params]``).
        param_overrides: The ``[params]`` table as written.
        formation: The ``[formation]`` table as written (``None`` if absent).
        tables: The optional top-level tables the scene file has (``record``,
            ``deadlock``, ``perturbation``, ``sampling``, ...), by name, each a
            typed :class:`~mjcbf.tables.base.Table`; :meth:`table` gives the
            defaults of one it lacks.
        description: One-line description.
        source: Where the scene came from (a path or ``"<scene>"``).
    """

    name: str
    dynamics: str
    method: str
    timestep: float
    duration: float
    seed: int
    stop_at_goal: bool
    agents: tuple[AgentSpec, ...]
    obstacles: tuple[ObstacleSpec, ...]
    params: Params
    param_overrides: Mapping[str, Any] = field(default_factory=dict)
    formation: Mapping[str, Any] | None = None
    tables: Mapping[str, Table] = field(default_factory=dict)
    description: str = ""
    source: str = "<scene>"

    @property
    def steps(self) -> int:
        """Number of physics steps of a full episode."""
        return int(round(self.duration / self.timestep))

    @property
    def n_agents(self) -> int:
        return len(self.agents)

    def table(self, name: str) -> Table:
        """The scene's ``[name]`` table, or that table's defaults if the scene
        has none.

        Raises:
            MjcbfError: If no table ``name`` is registered (:data:`mjcbf.tables.TABLES`).
        """
        if name in self.tables:
            return self.tables[name]
        return TABLES.get(name)()

    def to_document(self) -> dict[str, Any]:
        """A scene document (TOML/JSON-able dict) with the formation expanded.

        Loading it again gives the same agents (noise already applied), so a
        saved run can rebuild exactly the world it ran in.
        """
        doc: dict[str, Any] = {
            "name": self.name, "dynamics": self.dynamics, "method": self.method,
            "timestep": self.timestep, "duration": self.duration, "seed": self.seed,
            "stop_at_goal": self.stop_at_goal, "description": self.description,
            "agents": [], "obstacles": [], "params": dict(self.param_overrides),
        }
        for a in self.agents:
            entry: dict[str, Any] = {
                "position": list(a.position), "goal": list(a.goal), "radius": a.radius,
                "velocity": list(a.velocity), "passive": a.passive, "dynamics": a.dynamics,
            }
            if a.heading is not None:
                entry["heading"] = a.heading
            if a.name is not None:
                entry["name"] = a.name
            doc["agents"].append(entry)
        for o in self.obstacles:
            entry = {"position": list(o.position), "shape": o.shape}
            entry.update(SHAPES.get(o.shape)().document(o))
            doc["obstacles"].append(entry)
        for key, value in self.tables.items():
            doc[key] = value.to_document()
        return doc
