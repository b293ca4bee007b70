"""Bring your own MuJoCo model: a :class:`~mjcbf.world.World` read from a
compiled model that mjcbf did not build.

:func:`attach` finds the agents (bodies on x/y slide joints or with a free
joint), their radii and actuators, and the static obstacles (the model's
other geoms that can touch an agent), and returns an :class:`AttachedWorld`
that :class:`mjcbf.filter.SafetyFilter` and
:class:`mjcbf.sim.contacts.ContactMonitor` take as they take a scene's world::

    world = attach("my_model.xml", agents="agent_*", goals=goals)
    f = SafetyFilter(world)
    monitor = ContactMonitor(world.model, world.agent_geoms, world.obstacle_geoms)

Every agent is a planar double integrator of its body origin ``p`` (2,) in
[m]: the command ``u`` (2,) is the desired acceleration in [m/s^2]. A slide
body's motors get ``ctrl = u * m / (gain * gear)`` (``m`` its x/y diagonal of
MuJoCo's mass matrix, armature included; 1:1 when gear = mass); a free body
without actuators gets the force ``m * u`` through ``data.xfrc_applied``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import mujoco
import numpy as np

from ..errors import MjcbfError
from ..params import Params
from ..spec import AgentSpec, Scene
from .bodies import bind, select_bodies
from .geometry import obstacles_of, radii
from .world import AttachedWorld, Binding, PlanarBodies


def attach(model: mujoco.MjModel | str | Path, agents: str | Sequence[str] = "agent_*", *,
           radius: float | Sequence[float] | None = None,
           actuators: Sequence[tuple[str, str] | None] | None = None,
           goals: np.ndarray | None = None, passive: str | Sequence[str] = (),
           obstacles: Sequence[str] | None = None, params: Params | dict | None = None,
           dt: float | None = None, data: mujoco.MjData | None = None,
           keyframe: int | str | None = None, name: str = "attached",
           duration: float = 60.0) -> AttachedWorld:
    """A world over a user's MuJoCo model.

    Args:
        model: A compiled ``MjModel`` or the path of an MJCF file.
        agents: Glob on body names (agents in body order), or a list of names.
        radius: Agent radius in [m], one for all or one per agent (default:
            the planar bounding circle of the body's collision geoms about
            the body origin: sphere radius, cylinder/capsule radius plus the
            horizontal part of the half length, box corners, ...).
        actuators: Per agent ``(ax, ay)`` actuator names, or ``None`` for that
            agent (default: the motors on its x/y slide joints; a free body
            without actuators is driven through ``xfrc_applied``).
        goals: (N, 2) in [m] (default: the start positions).
        passive: Agents (glob or names) that are observed, never commanded.
        obstacles: Geom names of the static obstacles (default: every geom of
            a static body, not a plane or height field, whose contact bits
            can touch an agent geom and whose height range meets the agents').
        params: :class:`Params`, or a mapping of overrides of the defaults.
        dt: Control period in [s] (default: ``model.opt.timestep``).
        data: The ``MjData`` to use (default: a new one, reset to ``keyframe``).
        keyframe: Keyframe id or name of the initial state.
        name: Name of the world's scene.
        duration: Episode length of the world's scene, in [s] (for callers
            that run episodes; the filter does not read it).

    Raises:
        MjcbfError: One line naming the argument, the body and the problem.
    """
    if not isinstance(model, mujoco.MjModel):
        path = Path(model)
        if not path.is_file():
            raise MjcbfError(f"model: no such file {str(path)!r}")
        try:
            model = mujoco.MjModel.from_xml_path(str(path))
        except ValueError as exc:
            raise MjcbfError(f"model: {path}: {str(exc).splitlines()[0]}") from None
    key = None
    if keyframe is not None:
        key = keyframe if isinstance(keyframe, int) else \
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, keyframe)
        if not 0 <= key < model.nkey:
            raise MjcbfError(f"keyframe: model has no keyframe {keyframe!r}")
    if data is None:
        data = mujoco.MjData(model)
        if key is not None:
            mujoco.mj_resetDataKeyframe(model, data, key)
    mujoco.mj_forward(model, data)
    bodies = select_bodies(model, agents, "agents")
    if not bodies:
        raise MjcbfError(f"agents: no body matches {agents!r}")
    n = len(bodies)
    passive_ids = set(select_bodies(model, passive, "passive")) if passive else set()
    if not passive_ids <= set(bodies):
        raise MjcbfError("passive: every passive body must be one of the agents")
    if actuators is not None and len(actuators) != n:
        raise MjcbfError(f"actuators: expected {n} entries (one per agent), got {len(actuators)}")
    prm = params if isinstance(params, Params) else \
        Params.from_mapping(Params(), dict(params or {}))
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    bindings = []
    for i, b in enumerate(bodies):
        acts = None if actuators is None else actuators[i]
        bindings.append(bind(model, data, b, acts, M, prm.u_max))
    r_agents = radii(model, data, bindings, radius)
    P = np.array([data.xpos[b.body, :2] for b in bindings])
    V = np.array([data.qvel[b.qvel] for b in bindings])
    G = P.copy() if goals is None else np.asarray(goals, dtype=float)
    if G.shape != (n, 2):
        raise MjcbfError(f"goals: expected shape ({n}, 2), got {G.shape}")
    specs = tuple(AgentSpec(position=(float(p[0]), float(p[1])), goal=(float(g[0]), float(g[1])),
                            radius=float(r), velocity=(float(v[0]), float(v[1])),
                            passive=b.body in passive_ids, name=b.name)
                  for p, g, r, v, b in zip(P, G, r_agents, V, bindings))
    agent_geoms = np.concatenate([b.geoms for b in bindings])
    obs_geoms, obs_specs = obstacles_of(model, data, agent_geoms, obstacles)
    timestep = float(model.opt.timestep if dt is None else dt)
    if not timestep > 0:
        raise MjcbfError(f"dt: must be > 0, got {dt!r}")
    scene = Scene(name=name, dynamics="double_integrator", method="cbfvo", timestep=timestep,
                  duration=float(duration), seed=0, stop_at_goal=False, agents=specs,
                  obstacles=tuple(obs_specs), params=prm, source="<attached model>")
    return AttachedWorld(model, data, scene, bindings, obs_geoms, key)


__all__ = ["AttachedWorld", "Binding", "PlanarBodies", "attach"]
