"""Scene generation with dm_control's PyMJCF, and the compiled world.

:func:`build_mjcf` composes the MJCF of a scene: a floor that collides with
nothing, one attached vehicle model per agent (namescope ``agent<i>/``), goal
markers that collide with nothing, static obstacles, and a top-down camera.
:func:`build_world` compiles it and returns a :class:`World`, which knows how
to set the initial state and read every agent's reference point from
``MjData``, holds each agent's resolved parameters, and is the only place
that edits the compiled model (mass scaling, lighting for rendering).
"""

from __future__ import annotations

import colorsys
import functools
import math
from dataclasses import dataclass
from typing import Any, Sequence

import mujoco
import numpy as np
from dm_control import mjcf

from . import numerics
from .errors import MjcbfError, ParameterError
from .mjcf_append import append_only
from .resolve import agent_params, resolve_params, scene_dim  # noqa: F401 (also mjcbf.world's)
from .scene_xml import scene_xml
from .shapes import SHAPES
from .vehicles import Vehicle, get_vehicle, params_array
from .params import Params
from .spec import ObstacleSpec, Scene
from .state import Snapshot, index_span

OBSTACLE_RGBA = (0.45, 0.45, 0.45, 1.0)
PASSIVE_RGBA = (0.15, 0.15, 0.15, 1.0)
CAMERA_FOVY = 45.0
DEFAULT_OFFSCREEN = (1920, 1080)


def agent_color(i: int, n: int) -> tuple[float, float, float, float]:
    """Distinct colour of agent ``i`` of ``n`` (hues around the wheel, never red,
    which the renderer reserves for contacts)."""
    hue = 0.08 + 0.8 * (i / max(n, 1))
    r, g, b = colorsys.hsv_to_rgb(hue, 0.75, 0.9)
    return (r, g, b, 1.0)


def require_scene(scene) -> None:
    """Raise unless ``scene`` is a :class:`~mjcbf.spec.Scene` (not yet a path or name)."""
    if not isinstance(scene, Scene):
        hint = " (load it with mjcbf.load_scene first)" \
            if isinstance(scene, (str, bytes, dict)) or hasattr(scene, "__fspath__") else ""
        raise MjcbfError(f"scene: expected an mjcbf.Scene, got {type(scene).__name__}{hint}")


def scene_extent(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """Bounding box (lo, hi) (2,) of starts, goals and obstacles, in [m]."""
    pts = [np.array(a.position) for a in scene.agents] + [np.array(a.goal) for a in scene.agents]
    lo = np.min(pts, axis=0) - max(a.radius for a in scene.agents)
    hi = np.max(pts, axis=0) + max(a.radius for a in scene.agents)
    for o in scene.obstacles:
        c, r = np.array(o.position), o.bounding_radius
        lo, hi = np.minimum(lo, c - r), np.maximum(hi, c + r)
    return lo, hi


def camera_pose(lo: np.ndarray, hi: np.ndarray, aspect: float = 4.0 / 3.0,
                fovy: float = CAMERA_FOVY, margin: float = 1.1) -> tuple[np.ndarray, float]:
    """Centre (x, y) and height, in [m], of a top-down camera framing [lo, hi]."""
    center = 0.5 * (lo + hi)
    half = 0.5 * (hi - lo) * margin
    half_y = max(half[1], half[0] / aspect, 1.0)
    return center, half_y / math.tan(math.radians(fovy) / 2.0)


def build_mjcf(scene: Scene, *, offscreen: tuple[int, int] = DEFAULT_OFFSCREEN,
               params: Sequence[Params] | None = None) -> mjcf.RootElement:
    """Compose the scene's MJCF model (not compiled).

    Args:
        scene: The scene.
        offscreen: Off-screen buffer (width, height), in pixels.
        params: Each agent's resolved parameters (N) (default:
            :func:`resolve_params`).
    """
    if params is None:
        params = resolve_params(scene)
    root = mjcf.RootElement(model=scene.name)
    root.option.timestep = scene.timestep
    # Planar vehicles (slide joints in x, y) do not feel gravity; wheeled ones
    # need it for tyre friction, so it is on when any vehicle asks for it.
    gravity = any(get_vehicle(a.dynamics).needs_gravity for a in scene.agents)
    root.option.gravity = [0.0, 0.0, -9.81 if gravity else 0.0]
    root.option.integrator = "Euler"
    root.visual.__getattr__("global").offwidth = int(offscreen[0])
    root.visual.__getattr__("global").offheight = int(offscreen[1])
    root.visual.quality.shadowsize = 0
    root.visual.headlight.ambient = [0.6, 0.6, 0.6]
    root.visual.headlight.diffuse = [0.5, 0.5, 0.5]
    root.asset.add("texture", name="grid", type="2d", builtin="checker", width=256,
                   height=256, rgb1=[0.96, 0.96, 0.96], rgb2=[0.9, 0.9, 0.9])
    root.asset.add("material", name="grid", texture="grid", texrepeat=[1, 1],
                   texuniform=True)

    z = max(a.radius for a in scene.agents)
    lo, hi = scene_extent(scene)
    size = float(max(hi - lo)) + 10.0
    center = 0.5 * (lo + hi)
    # The floor touches only contact bit 2 (wheels of wheeled vehicles); agent
    # and obstacle collision geoms use bit 1, so they never touch the floor.
    root.worldbody.add("geom", name="floor", type="plane", size=[size, size, 0.1],
                       pos=[center[0], center[1], 0.0], material="grid", contype=2,
                       conaffinity=2)
    cam_c, cam_h = camera_pose(lo, hi)
    root.worldbody.add("camera", name="top", mode="fixed", fovy=CAMERA_FOVY,
                       pos=[cam_c[0], cam_c[1], z + cam_h], quat=[1, 0, 0, 0])
    root.worldbody.add("light", name="sun", pos=[center[0], center[1], 50.0],
                       dir=[0, 0, -1], directional=True, castshadow=False)

    n = scene.n_agents
    with append_only(root):   # (PyMJCF's revision counter: O(N) instead of O(N^2))
        for i, spec in enumerate(scene.agents):
            rgba = PASSIVE_RGBA if spec.passive else agent_color(i, n)
            cls = get_vehicle(spec.dynamics)
            child = cls.build_mjcf(spec, params[i], rgba=rgba, z=z)
            child.model = f"agent{i}"
            root.worldbody.attach(child)
            if not spec.passive:
                if len(spec.goal) == 2:
                    # Goal marker: a flat site (sites never collide).
                    root.worldbody.add("site", name=f"goal{i}", type="cylinder",
                                       size=[0.25 * spec.radius, 0.005],
                                       pos=[spec.goal[0], spec.goal[1], 0.01],
                                       rgba=[rgba[0], rgba[1], rgba[2], 0.6])
                else:  # a goal in space: a small sphere at it
                    root.worldbody.add("site", name=f"goal{i}", type="sphere",
                                       size=[0.25 * spec.radius], pos=list(spec.goal),
                                       rgba=[rgba[0], rgba[1], rgba[2], 0.6])
    for k, o in enumerate(scene.obstacles):
        add_obstacle(root, k, o, z)
    return root


def add_obstacle(root: mjcf.RootElement, k: int, o: ObstacleSpec, z: float) -> None:
    """Add static obstacle ``k`` as a world geom (collides with agents): a
    planar obstacle at height ``z`` [m], one in space at its (x, y, z)."""
    pos = [o.position[0], o.position[1], z] if len(o.position) == 2 else list(o.position)
    SHAPES.get(o.shape)().add_geom(
        root.worldbody, o, z, name=f"obstacle{k}", pos=pos,
        rgba=OBSTACLE_RGBA, contype=1, conaffinity=1, condim=1, margin=0, gap=0)


def _finite_or_str(value: Any) -> Any:
    """``value``, or ``str(value)`` for a non-finite float (JSON has no inf)."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


@dataclass
class Group:
    """Agents of one vehicle kind. ``index`` (k,) are scene agent indices."""

    vehicle: Vehicle
    index: np.ndarray

    @functools.cached_property
    def span(self) -> slice | np.ndarray:
        """``index`` as a slice where it is a run (half the cost of fancy indexing)."""
        return index_span(self.index)


class World:
    """A compiled scene: model, data, vehicles and the bookkeeping around them.

    Attributes:
        scene: The scene.
        mjcf_root: The PyMJCF model it was compiled from (composed when first
            read: the compiled text of an equal scene is reused, :mod:`mjcbf.scene_xml`).
        model, data: MuJoCo model and data.
        groups: One :class:`Group` per vehicle kind present.
        dim: Dimension ``d`` of positions and velocities: 2, or 3 for a scene
            of vehicles that move in space (:func:`scene_dim`).
        radius: True radii (N,), in [m].
        goal: Goals (N, d), in [m].
        passive: Passive mask (N,).
        controlled: Indices of controlled agents (n_c,).
        agent_geoms: Collision geom ids of each agent (list of N arrays).
        obstacle_geoms: Geom id of each obstacle (M,).
        params: Per-agent parameters (N), resolved once; :meth:`param_array`
            gives one of them for every agent as an array.
    """

    dim: int = 2  # a subclass that builds its own state (mjcbf.byom) stays planar

    def __init__(self, scene: Scene, *, offscreen: tuple[int, int] = DEFAULT_OFFSCREEN):
        require_scene(scene)
        numerics.require()   # (MJCBF_NUMERICS=portable: refuse a world it would not cover)
        self.scene = scene
        self.params = resolve_params(scene)
        self._param_arrays: dict[str, np.ndarray] = {}
        self._agent_bodies: list[np.ndarray] | None = None
        self._mass_scaled = False
        self.dim = scene_dim(scene)
        self._offscreen = offscreen
        xml, assets = scene_xml(scene, offscreen, self.params, lambda: self.mjcf_root)
        self.model = mujoco.MjModel.from_xml_string(xml, assets)
        self.data = mujoco.MjData(self.model)
        agents = scene.agents
        self.n = len(agents)
        self.radius = np.array([a.radius for a in agents])
        self.goal = np.array([a.goal for a in agents], dtype=float)
        self.passive = np.array([a.passive for a in agents], dtype=bool)
        self.controlled = np.nonzero(~self.passive)[0]
        by_kind: dict[str, list[int]] = {}
        for i, a in enumerate(agents):
            by_kind.setdefault(a.dynamics, []).append(i)
        self.groups: list[Group] = []
        self.agent_geoms: list[np.ndarray] = [np.zeros(0, dtype=np.int64)] * self.n
        for kind, idx in by_kind.items():
            cls = get_vehicle(kind)
            vehicle = cls(self.model, [f"agent{i}/" for i in idx], [self.params[i] for i in idx])
            self.groups.append(Group(vehicle, np.array(idx)))
            for i, g in zip(idx, vehicle.geom_ids()):
                self.agent_geoms[i] = g
        self.obstacle_geoms = np.array(
            [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, f"obstacle{k}")
             for k in range(len(scene.obstacles))], dtype=np.int64)
        self.reset()

    @functools.cached_property
    def mjcf_root(self) -> mjcf.RootElement:
        """The scene's PyMJCF model (:func:`build_mjcf`), composed when first read."""
        return build_mjcf(self.scene, offscreen=self._offscreen, params=self.params)

    def reset(self) -> None:
        """Initial state: starts, headings and velocities from the scene; time 0."""
        mujoco.mj_resetData(self.model, self.data)
        for g in self.groups:
            g.vehicle.set_initial_state(self.data, [self.scene.agents[i] for i in g.index])
        mujoco.mj_forward(self.model, self.data)

    def snapshot(self, data: mujoco.MjData | None = None) -> Snapshot:
        """Every agent's state in ``data`` (default: :attr:`data`), read once
        (:class:`mjcbf.state.Snapshot`: per-group states, positions and
        velocities (N, d) of the reference points, in [m] and [m/s])."""
        data = self.data if data is None else data
        states = []
        P = np.empty((self.n, self.dim))
        V = np.empty((self.n, self.dim))
        for g in self.groups:
            X = g.vehicle.read_state(data)
            p, v, _, _ = g.vehicle.point_dynamics(X)
            P[g.span] = p
            V[g.span] = v
            states.append(X)
        return Snapshot(float(data.time), tuple(states), P, V)

    def read(self, data: mujoco.MjData | None = None
             ) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
        """``(states, P, V)`` of :meth:`snapshot`."""
        return self.snapshot(data).unpack()

    def at_goal(self, P: np.ndarray) -> np.ndarray:
        """Mask (N,) of agents whose positions ``P`` (N, d), in [m], are within
        their goal tolerance."""
        return np.linalg.norm(P - self.goal, axis=1) <= self.param_array("goal_tolerance")

    # -- per-agent parameters -------------------------------------------------------

    def param_array(self, name: str) -> np.ndarray:
        """Parameter ``name`` of every agent, shape (N,), in scene agent order.

        Built once per name and cached; read-only (copy before writing). The
        dtype is numpy's for the values: float64 for float fields, int64 for
        ``input_sides``, bool for ``discrete_guard``.
        """
        arr = self._param_arrays.get(name)
        if arr is None:
            if name not in Params.names():
                raise ParameterError(f"params.{name}: unknown parameter "
                                     f"(valid: {', '.join(Params.names())})")
            arr = params_array(self.params, name)
            arr.flags.writeable = False
            self._param_arrays[name] = arr
        return arr

    def agent_params_doc(self) -> list[dict[str, Any]]:
        """Each agent's resolved parameters, JSON-able (one dict per agent).

        Returns:
            ``[{"agent": i, "name": ..., "dynamics": ..., "params": {...}}]``
            with ``name`` ``None`` for an unnamed agent and non-finite values
            written as strings (``"inf"``), as ``metrics.json`` does.
        """
        return [{"agent": i, "name": spec.name, "dynamics": spec.dynamics,
                 "params": {k: _finite_or_str(v) for k, v in vars(p).items()}}
                for i, (spec, p) in enumerate(zip(self.scene.agents, self.params))]

    # -- edits of the compiled model ------------------------------------------------

    def agent_bodies(self) -> list[np.ndarray]:
        """Body ids of each agent (namescope ``agent<i>/``), list of N int64 arrays."""
        if self._agent_bodies is None:
            out: list[list[int]] = [[] for _ in range(self.n)]
            for b in range(self.model.nbody):
                name = self.model.body(b).name
                if name.startswith("agent") and "/" in name:
                    head = name.split("/", 1)[0][5:]
                    if head.isdigit() and int(head) < self.n:
                        out[int(head)].append(b)
            self._agent_bodies = [np.array(ids, dtype=np.int64) for ids in out]
        return self._agent_bodies

    def scale_agent_masses(self, scale: float) -> None:
        """Multiply every agent body's mass and inertia by ``scale`` (once per world).

        The actuators keep their gear, so a commanded force gives ``1 / scale``
        of the nominal acceleration. A second call on the same world does
        nothing (a world reused for a second run must not scale twice).
        """
        if scale == 1.0 or self._mass_scaled:
            return
        model = self.model
        for ids in self.agent_bodies():
            model.body_mass[ids] *= scale
            model.body_inertia[ids] *= scale
        self._mass_scaled = True
        # Derived constants (subtree masses, inverse weights) follow the new masses;
        # a scratch MjData keeps the world's state untouched.
        mujoco.mj_setConst(model, mujoco.MjData(model))

    def tone_lights(self) -> None:
        """Light so that a surface facing the camera shows its rgba unclipped.

        The MJCF's headlight (ambient 0.6 + diffuse 0.5) plus the directional
        light sum to ~1.8 and wash agent colours out towards yellow/white; here
        ambient + diffuse of all lights sum to ~1 and highlights are faint. Only
        visual fields change (physics is unaffected).
        """
        model = self.model
        model.vis.headlight.ambient[:] = 0.35
        model.vis.headlight.diffuse[:] = 0.35
        model.vis.headlight.specular[:] = 0.05
        if model.nlight:
            model.light_ambient[:] = 0.0
            model.light_diffuse[:] = 0.3 / model.nlight
            model.light_specular[:] = 0.05

    def set_offscreen_samples(self, samples: int) -> None:
        """Multisampling of off-screen rendering (``vis.quality.offsamples``);
        read when a renderer is made; visual only, physics unaffected."""
        self.model.vis.quality.offsamples = samples


def build_world(scene: Scene, **kwargs) -> World:
    """``World(scene, **kwargs)``: compile ``scene``."""
    return World(scene, **kwargs)
