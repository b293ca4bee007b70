"""What a scene resolves to before it is composed: its dimension (checked
against its agents and obstacles) and each agent's parameters."""

from __future__ import annotations

from .errors import SceneError
from .params import Params
from .shapes import SHAPES
from .spec import AgentSpec, Scene
from .vehicles import get_vehicle


def scene_dim(scene: Scene) -> int:
    """Dimension of a scene's positions: its vehicles' :attr:`Vehicle.dim`.

    Raises:
        SceneError: Vehicles of different dimensions in one scene, an agent
            whose start, goal or velocity or an obstacle whose position has
            another number of entries, an obstacle shape that does not
            support the dimension (:attr:`mjcbf.shapes.Shape.dims`) or a
            shape's own check (:meth:`mjcbf.shapes.Shape.check`).
    """
    dims = {get_vehicle(a.dynamics).dim for a in scene.agents}
    if len(dims) > 1:
        raise SceneError("dynamics", f"one scene moves in one dimension; its vehicles have "
                                     f"{sorted(dims)}", scene.source)
    dim = dims.pop() if dims else 2
    for i, a in enumerate(scene.agents):
        for key in ("position", "goal", "velocity"):
            if len(getattr(a, key)) != dim:
                raise SceneError(f"agents[{i}].{key}", f"needs {dim} entries for "
                                 f"dynamics {a.dynamics!r}, got {len(getattr(a, key))}",
                                 scene.source)
    for k, o in enumerate(scene.obstacles):
        shape = SHAPES.get(o.shape)
        if dim not in shape.dims:
            raise SceneError(f"obstacles[{k}].shape", f"{o.shape!r} obstacles are planar; a "
                                                      f"{dim}-D scene cannot have them",
                             scene.source)
        if len(o.position) != dim:
            raise SceneError(f"obstacles[{k}].position", f"needs {dim} entries in a {dim}-D "
                                                         f"scene, got {len(o.position)}",
                             scene.source)
        problem = shape().check(o, dim)
        if problem is None and dim == 2 and tuple(o.quat) != (1.0, 0.0, 0.0, 0.0):
            problem = ("quat", "turns obstacles in space only; a planar one takes yaw")
        if problem is not None:
            raise SceneError(f"obstacles[{k}].{problem[0]}", problem[1], scene.source)
    return dim


def agent_params(scene: Scene, spec: AgentSpec) -> Params:
    """Parameters of one agent: its vehicle's defaults plus the scene's overrides."""
    if spec.dynamics == scene.dynamics:
        return scene.params
    return Params.from_mapping(get_vehicle(spec.dynamics).default_params(),
                               scene.param_overrides)


def resolve_params(scene: Scene) -> list[Params]:
    """Parameters of every agent (N), as :func:`agent_params`, resolved once
    per vehicle kind (agents of one kind share one :class:`Params`)."""
    by_kind: dict[str, Params] = {}
    out = []
    for spec in scene.agents:
        if spec.dynamics not in by_kind:
            by_kind[spec.dynamics] = agent_params(scene, spec)
        out.append(by_kind[spec.dynamics])
    return out
