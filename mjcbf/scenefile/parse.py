"""Scene files: TOML documents parsed into frozen dataclasses.

A scene says which agents exist (explicitly under ``[[agents]]`` and/or made by
a ``[formation]`` generator), which static obstacles stand in the world, which
vehicle and controller the agents use, and how long to simulate. Parsing is
strict: an unknown key, a wrong type, a non-finite number, an impossible value
or overlapping starts raise :class:`~mjcbf.errors.SceneError` whose message is
one line naming the field.

Example::

    name = "circle12"
    dynamics = "double_integrator"
    method = "cbfvo"
    timestep = 0.05
    duration = 60.0
    seed = 0
    [formation]
    kind = "circle"
    agents = 12
    radius = 5.0
    agent_radius = 0.5
    noise_std = 0.005
"""

from __future__ import annotations

import copy
import dataclasses
import warnings
from dataclasses import replace
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ..errors import ParameterError, SceneError
from ..fields import Fields, kind_of as _kind
from ..formations import FORMATIONS, get_formation
from ..params import METHOD_SECTIONS, Params
from ..shapes import SHAPES
from ..shapes.space import read_vector
from ..spec import MAX_AGENTS, AgentSpec, ObstacleSpec, Scene
from ..tables import TABLES
from .checks import check_names, check_overlaps
from .overrides import apply_overrides, read_document

MAX_STEPS = 1.0e7
"""Most simulation steps a scene may ask for (``duration / timestep``)."""

_TOP_KEYS = {"name", "dynamics", "method", "timestep", "duration", "seed", "stop_at_goal",
             "formation", "agents", "obstacles", "params", "description"}


def load_scene(source: str | Path | Mapping[str, Any], *, overrides: Sequence[str] = (),
               seed: int | None = None, method: str | None = None) -> Scene:
    """Load and validate a scene.

    Args:
        source: A path to a ``.toml`` (or ``.json``) file, or a scene document.
        overrides: ``key=value`` assignments applied before validation.
        seed: Replaces the scene's seed.
        method: Replaces the scene's method.

    Raises:
        SceneError: On any malformed or impossible field (one-line message).
    """
    if isinstance(source, Mapping):
        doc, origin = dict(source), "<scene>"
    else:
        doc, origin = read_document(source), str(source)
        if not isinstance(doc, Mapping):
            raise SceneError("scene", f"must be a table (a JSON object), got {_kind(doc)}",
                             origin)
    if overrides:
        try:
            doc = apply_overrides(doc, overrides)
        except SceneError as exc:
            raise SceneError(exc.field, exc.problem, origin) from None
    if seed is not None:
        doc["seed"] = seed
    if method is not None:
        doc["method"] = method
    try:
        return _parse(doc, origin)
    except ParameterError as exc:
        raise SceneError(str(exc).split(":", 1)[0], str(exc).split(":", 1)[1].strip(), origin)
    except RecursionError:
        raise SceneError("scene", "is nested too deeply", origin)


def _parse(doc: Mapping[str, Any], source: str) -> Scene:
    from ..controllers import method_names
    from ..vehicles import get_vehicle as get_dynamics, vehicle_names as dynamics_names

    top = Fields(doc, "", source)
    for key in doc:
        if key not in _TOP_KEYS and key not in TABLES:
            raise top.error(key, "unknown key")
    name = top.string("name", "scene")
    description = top.string("description", "")
    dynamics = top.string("dynamics", "double_integrator", choices=dynamics_names())
    method = top.string("method", "cbfvo", choices=method_names())
    timestep = top.number("timestep", 0.05, positive=True, maximum=1.0)
    duration = top.number("duration", 60.0, positive=True, maximum=1.0e6)
    if duration < timestep:
        raise top.error("duration", f"must be at least one timestep ({timestep:g}), got "
                                    f"{duration:g}")
    if duration / timestep > MAX_STEPS:
        raise top.error("timestep", f"{timestep:g} s makes {duration / timestep:.3g} steps of the "
                                    f"{duration:g} s duration; at most {MAX_STEPS:.0e}")
    seed = top.integer("seed", 0, minimum=0, maximum=2**32 - 1)
    stop_at_goal = top.boolean("stop_at_goal", True)
    rng = np.random.default_rng(seed)

    agents: list[AgentSpec] = []
    formation = None
    if top.has("formation"):
        ff = Fields(top.raw("formation"), "formation", source)
        kind = ff.string("kind", choices=FORMATIONS.names())
        agents.extend(get_formation(kind).generate(ff, rng, dynamics))
        ff.finish()
        formation = copy.deepcopy(dict(doc["formation"]))
    for i, entry in enumerate(top.table_list("agents")):
        agents.append(_parse_agent(Fields(entry, f"agents[{i}]", source), dynamics,
                                   dynamics_names()))
    # Obstacles take the agents' dimension (a scene mixing dimensions is
    # refused by mjcbf.world.scene_dim); without agents, the default vehicle's.
    dims = {get_dynamics(a.dynamics).dim for a in agents}
    dim = dims.pop() if len(dims) == 1 else get_dynamics(dynamics).dim
    obstacles = []
    for i, entry in enumerate(top.table_list("obstacles")):
        obstacles.append(_parse_obstacle(Fields(entry, f"obstacles[{i}]", source), dim))
    if not agents:
        raise top.error("agents", "the scene has no agents (add [[agents]] or a [formation])")
    if len(agents) > MAX_AGENTS:
        raise top.error("agents", f"at most {MAX_AGENTS} agents, got {len(agents)}")

    raw_params = top.raw("params", {})
    if not isinstance(raw_params, Mapping):
        raise top.error("params", f"must be a table, got {_kind(raw_params)}")
    base = get_dynamics(dynamics).default_params()
    params = Params.from_mapping(base, raw_params)
    _warn_unread(raw_params, {get_dynamics(a.dynamics) for a in agents})

    tables = {}
    for key in doc:
        if key in TABLES:
            tables[key] = TABLES.get(key).from_fields(Fields(top.raw(key), key, source))
    top.finish()

    check_names(agents, source)
    check_overlaps(agents, obstacles, source)
    return Scene(name=name, dynamics=dynamics, method=method, timestep=timestep,
                 duration=duration, seed=seed, stop_at_goal=stop_at_goal,
                 agents=tuple(agents), obstacles=tuple(obstacles), params=params,
                 param_overrides=dict(raw_params), formation=formation, tables=tables,
                 description=description, source=source)


def _warn_unread(raw_params: Mapping[str, Any], vehicles: set) -> None:
    """Warn about ``[params]`` keys of a vehicle-owned section that no vehicle
    of the scene reads (``p_steer`` in a scene of double integrators): they
    would change nothing."""
    read = {sec for v in vehicles for sec in v.param_sections} | set(METHOD_SECTIONS)
    for key in raw_params:
        sec = Params.section_of(key)
        if sec not in read:
            names = ", ".join(sorted(v.name for v in vehicles))
            warnings.warn(f"params.{key}: read by {sec.owner} only; no vehicle of this "
                          f"scene ({names}) reads it (ignored)", UserWarning, stacklevel=3)


def _parse_agent(f: Fields, default_dynamics: str, valid_dynamics: list[str]) -> AgentSpec:
    from ..vehicles import get_vehicle

    heading = None
    if f.has("heading"):
        heading = f.number("heading")
    name = f.string("name") if f.has("name") else None
    # The vehicle's dimension sets the vectors' length; an invalid dynamics
    # is reported by f.string below (its vectors are then read as planar).
    kind = f.table.get("dynamics", default_dynamics)
    dim = get_vehicle(kind).dim if isinstance(kind, str) and kind in valid_dynamics else 2
    if dim == 2:
        position, goal = f.vec2("position"), f.vec2("goal")
        velocity = f.vec2("velocity", (0.0, 0.0))
    else:
        where = f" for dynamics {kind!r}"
        position = read_vector(f, "position", dim, where=where)
        goal = read_vector(f, "goal", dim, where=where)
        velocity = read_vector(f, "velocity", dim, (0.0,) * dim, where=where)
    spec = AgentSpec(position=position, goal=goal,
                     radius=f.number("radius", 0.5, positive=True, maximum=1.0e3),
                     velocity=velocity,
                     passive=f.boolean("passive", False),
                     dynamics=f.string("dynamics", default_dynamics, choices=valid_dynamics),
                     heading=heading, name=name)
    f.finish()
    return spec


def _parse_obstacle(f: Fields, dim: int = 2) -> ObstacleSpec:
    shape = f.string("shape", "disc", choices=SHAPES.names())
    if dim == 2:
        position = f.vec2("position")
        spec = _spec(f, shape, position, SHAPES.get(shape)().parse(f))
    else:
        cls = SHAPES.get(shape)
        if dim not in cls.dims:
            ok = ", ".join(n for n in SHAPES.names() if dim in SHAPES.get(n).dims)
            raise f.error("shape", f"{shape!r} obstacles are planar; a {dim}-D scene takes {ok}")
        position = read_vector(f, "position", dim, where=f" in a {dim}-D scene")
        spec = _spec(f, shape, position, cls().parse(f, dim=dim))
    f.finish()
    return spec


def _spec(f: Fields, shape: str, position, fields: Mapping[str, Any]) -> ObstacleSpec:
    """The obstacle of a shape's parsed ``fields`` (a plug-in shape may only
    fill :class:`ObstacleSpec`'s own fields)."""
    extra = sorted(set(fields) - {fl.name for fl in dataclasses.fields(ObstacleSpec)})
    if extra:
        raise f.error("shape", f"{shape!r}: Shape.parse returned {', '.join(extra)}, which an "
                               f"obstacle has no field for (ObstacleSpec: radius, size, length, "
                               f"yaw, quat)")
    return ObstacleSpec(position=position, shape=shape, **fields)


def with_agents(scene: Scene, agents: Sequence[AgentSpec]) -> Scene:
    """A copy of ``scene`` with other agents (validated for overlaps)."""
    check_overlaps(agents, scene.obstacles, scene.source)
    return replace(scene, agents=tuple(agents))


__all__ = ["load_scene", "with_agents"]
