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
import math
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from .errors import MjcbfError, ParameterError, SceneError
from .fields import Fields, kind_of as _kind
from .params import Params
from .shapes import SHAPES
from .spec import MAX_AGENTS, AgentSpec, ObstacleSpec, Scene

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

# ---------------------------------------------------------------------------
# Formation generators, registered by kind.

FormationFn = Callable[[Fields, np.random.Generator, str], list[AgentSpec]]
_FORMATIONS: dict[str, FormationFn] = {}


def register_formation(kind: str) -> Callable[[FormationFn], FormationFn]:
    """Register a ``[formation]`` generator under ``kind``.

    The function receives the formation table as :class:`Fields`, the scene's
    random generator and the scene's default vehicle name, and returns the
    agents it makes. It must read every key it accepts (others are errors).
    """

    def deco(fn: FormationFn) -> FormationFn:
        if kind in _FORMATIONS:
            raise ValueError(f"formation kind {kind!r} is registered already")
        _FORMATIONS[kind] = fn
        return fn

    return deco


def formation_kinds() -> list[str]:
    return sorted(_FORMATIONS)


@register_formation("circle")
def circle_formation(f: Fields, rng: np.random.Generator, dynamics: str) -> list[AgentSpec]:
    """Agents equally spaced on a circle (agent k at angle 2*pi*k/N), each
    heading for the antipode of its noisy start (``goal = 2*centre - p0``)."""
    n = f.integer("agents", minimum=1, maximum=MAX_AGENTS)
    radius = f.number("radius", positive=True)
    agent_radius = f.number("agent_radius", 0.5, positive=True)
    noise = f.number("noise_std", 0.0, minimum=0.0)
    center = np.array(f.vec2("center", (0.0, 0.0)))
    angle0 = f.number("angle", 0.0)
    agents = []
    for k in range(n):
        ang = angle0 + 2.0 * math.pi * k / n
        p0 = center + radius * np.array([math.cos(ang), math.sin(ang)])
        p0 = p0 + rng.normal(0.0, noise, size=2) if noise > 0 else p0
        goal = 2.0 * center - p0
        agents.append(AgentSpec(position=(float(p0[0]), float(p0[1])),
                                goal=(float(goal[0]), float(goal[1])),
                                radius=agent_radius, dynamics=dynamics))
    return agents


# ---------------------------------------------------------------------------
# Extra top-level tables, validated by the modules that own them.

ExtraFn = Callable[[Fields], Any]
_EXTRA_TABLES: dict[str, ExtraFn] = {}


def register_table(key: str) -> Callable[[ExtraFn], ExtraFn]:
    """Register a validator for an optional top-level table (e.g. ``perturbation``).

    The validator gets the table as :class:`Fields`, must read all keys it
    accepts and returns the normalised value stored in ``Scene.extra[key]``.
    """

    def deco(fn: ExtraFn) -> ExtraFn:
        _EXTRA_TABLES[key] = fn
        return fn

    return deco


_TOP_KEYS = {"name", "dynamics", "method", "timestep", "duration", "seed", "stop_at_goal",
             "formation", "agents", "obstacles", "params", "description"}


# ---------------------------------------------------------------------------
# Loading.


def read_document(path: str | Path) -> dict[str, Any]:
    """Read a TOML scene file into a dict; errors name the file."""
    p = Path(path)
    if not p.exists():
        raise SceneError("scene", f"file not found: {p}", str(p))
    if p.is_dir():
        raise SceneError("scene", f"is a directory, not a scene file: {p}", str(p))
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError("scene", f"cannot be read ({exc.__class__.__name__}: {exc})", str(p))
    try:
        if p.suffix == ".json":
            import json
            return json.loads(text)
        return tomllib.loads(text)
    except Exception as exc:  # tomllib.TOMLDecodeError, json.JSONDecodeError
        msg = str(exc).splitlines()[0] if str(exc) else exc.__class__.__name__
        raise SceneError("scene", f"is not valid TOML: {msg}", str(p))


def apply_overrides(doc: Mapping[str, Any], assignments: Sequence[str]) -> dict[str, Any]:
    """Apply ``key=value`` assignments (``--set``) to a scene document.

    ``key`` is dotted (``params.alpha_vo``, ``formation.agents``); ``value`` is
    read as a TOML value (``3``, ``0.5``, ``true``, ``[1, 2]``), else kept as a
    string. Returns a new document.
    """
    out = copy.deepcopy(dict(doc))
    for item in assignments:
        if "=" not in item:
            raise SceneError("--set", f"expected key=value, got {item!r}")
        key, text = item.split("=", 1)
        key = key.strip()
        if not key or any(not part for part in key.split(".")):
            raise SceneError("--set", f"bad key in {item!r}")
        try:
            value = tomllib.loads(f"v = {text.strip()}")["v"]
        except Exception:
            value = text.strip()
        node: Any = out
        parts = key.split(".")
        for part in parts[:-1]:
            if not isinstance(node, dict):
                raise SceneError(key, "cannot set a key inside a non-table")
            node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise SceneError(key, "cannot set a key inside a non-table")
        node[parts[-1]] = value
    return out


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
    if overrides:
        doc = apply_overrides(doc, overrides)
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
    from .controllers import method_names
    from .vehicles import get_vehicle as get_dynamics, vehicle_names as dynamics_names

    top = Fields(doc, "", source)
    for key in doc:
        if key not in _TOP_KEYS and key not in _EXTRA_TABLES:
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
    seed = top.integer("seed", 0, minimum=0, maximum=2**32 - 1)
    stop_at_goal = top.boolean("stop_at_goal", True)
    rng = np.random.default_rng(seed)

    agents: list[AgentSpec] = []
    formation = None
    if top.has("formation"):
        ff = Fields(top.raw("formation"), "formation", source)
        kind = ff.string("kind", choices=formation_kinds())
        agents.extend(_FORMATIONS[kind](ff, rng, dynamics))
        ff.finish()
        formation = copy.deepcopy(dict(doc["formation"]))
    for i, entry in enumerate(top.table_list("agents")):
        agents.append(_parse_agent(Fields(entry, f"agents[{i}]", source), dynamics,
                                   dynamics_names()))
    obstacles = []
    for i, entry in enumerate(top.table_list("obstacles")):
        obstacles.append(_parse_obstacle(Fields(entry, f"obstacles[{i}]", source)))
    if not agents:
        raise top.error("agents", "the scene has no agents (add [[agents]] or a [formation])")
    if len(agents) > MAX_AGENTS:
        raise top.error("agents", f"at most {MAX_AGENTS} agents, got {len(agents)}")

    raw_params = top.raw("params", {})
    if not isinstance(raw_params, Mapping):
        raise top.error("params", f"must be a table, got {_kind(raw_params)}")
    base = get_dynamics(dynamics).default_params()
    params = Params.from_mapping(base, raw_params)

    extra = {}
    for key, fn in _EXTRA_TABLES.items():
        if key in doc:
            extra[key] = fn(Fields(top.raw(key), key, source))
    top.finish()

    _check_names(agents, source)
    _check_overlaps(agents, obstacles, source)
    return Scene(name=name, dynamics=dynamics, method=method, timestep=timestep,
                 duration=duration, seed=seed, stop_at_goal=stop_at_goal,
                 agents=tuple(agents), obstacles=tuple(obstacles), params=params,
                 param_overrides=dict(raw_params), formation=formation, extra=extra,
                 description=description, source=source)


def _parse_agent(f: Fields, default_dynamics: str, valid_dynamics: list[str]) -> AgentSpec:
    heading = None
    if f.has("heading"):
        heading = f.number("heading")
    name = f.string("name") if f.has("name") else None
    spec = AgentSpec(position=f.vec2("position"), goal=f.vec2("goal"),
                     radius=f.number("radius", 0.5, positive=True, maximum=1.0e3),
                     velocity=f.vec2("velocity", (0.0, 0.0)),
                     passive=f.boolean("passive", False),
                     dynamics=f.string("dynamics", default_dynamics, choices=valid_dynamics),
                     heading=heading, name=name)
    f.finish()
    return spec


def _parse_obstacle(f: Fields) -> ObstacleSpec:
    shape = f.string("shape", "disc", choices=SHAPES.names())
    position = f.vec2("position")
    spec = ObstacleSpec(position=position, shape=shape, **SHAPES.get(shape)().parse(f))
    f.finish()
    return spec


def _check_names(agents: Sequence[AgentSpec], source: str) -> None:
    seen: dict[str, int] = {}
    for i, a in enumerate(agents):
        if a.name is None:
            continue
        if a.name in seen:
            raise SceneError(f"agents[{i}].name",
                             f"duplicate name {a.name!r} (also agent {seen[a.name]})", source)
        seen[a.name] = i


def _check_overlaps(agents: Sequence[AgentSpec], obstacles: Sequence[ObstacleSpec],
                    source: str) -> None:
    """Reject starts where true geometries overlap (agent-agent, agent-disc)."""
    if len(agents) >= 2:
        pos = np.array([a.position for a in agents])
        rad = np.array([a.radius for a in agents])
        # A uniform grid keeps this near-linear for thousands of agents.
        cell = max(2.0 * float(rad.max()), 1e-6)
        keys = np.floor(pos / cell).astype(np.int64)
        buckets: dict[tuple[int, int], list[int]] = {}
        for idx, (kx, ky) in enumerate(keys):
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
            gap = _obstacle_distance(o, np.array(a.position)) - a.radius
            if gap < 0:
                raise SceneError(f"agents[{i}].position",
                                 f"start overlaps obstacles[{k}] (penetration {-gap:.3f} m)",
                                 source)


def _obstacle_distance(o: ObstacleSpec, point: np.ndarray) -> float:
    """Distance from a point to the obstacle's surface (negative inside), in [m]."""
    return SHAPES.get(o.shape)().signed_distance(o, point)


def builtin_scene(kind: str, agents: int | None = None) -> dict[str, Any]:
    """The document of a built-in formation scene (``mjcbf run circle --agents N``)."""
    if kind not in _FORMATIONS:
        raise SceneError("scene", f"no such file or built-in formation {kind!r} "
                                  f"(built-ins: {', '.join(formation_kinds())})")
    n = 12 if agents is None else agents
    if kind == "circle":
        return {"name": f"circle{n}", "timestep": 0.05, "duration": 60.0, "seed": 0,
                "formation": {"kind": "circle", "agents": n, "radius": 5.0,
                              "agent_radius": 0.5, "noise_std": 0.005}}
    doc = {"name": f"{kind}{n}", "formation": {"kind": kind, "agents": n}}
    doc.update(copy.deepcopy(_BUILTIN_DEFAULTS.get(kind, {})))
    return doc


_BUILTIN_DEFAULTS: dict[str, dict[str, Any]] = {}


def register_builtin_defaults(kind: str, doc: Mapping[str, Any]) -> None:
    """Top-level keys (e.g. ``duration``, ``params``) of the built-in scene
    ``mjcbf run <kind>`` of a registered formation other than ``circle``."""
    _BUILTIN_DEFAULTS[kind] = dict(doc)


def with_agents(scene: Scene, agents: Sequence[AgentSpec]) -> Scene:
    """A copy of ``scene`` with other agents (validated for overlaps)."""
    _check_overlaps(agents, scene.obstacles, scene.source)
    return replace(scene, agents=tuple(agents))


__all__ = ["AgentSpec", "ObstacleSpec", "Scene", "Fields", "load_scene", "read_document",
           "apply_overrides", "register_formation", "register_table", "formation_kinds",
           "builtin_scene", "register_builtin_defaults", "with_agents", "MjcbfError"]
