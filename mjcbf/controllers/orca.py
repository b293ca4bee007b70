"""ORCA (van den Berg et al. 2011) as a peer method (``method = "orca"``).

The velocities come from RVO2's C++ core through PyPI ``pyrvo`` (optional
extra ``peers``), but the agents are MuJoCo's: at every step

1. every agent's position and velocity are copied from the ``MjData``
   snapshot into the ``RVOSimulator`` (so ORCA plans from the true state, not
   from its own integration);
2. each controlled agent's preferred velocity points at its goal with speed
   ``min(v_pref, |goal - p| / 1 s)`` (RVO2's Circle example: full preferred
   speed, slowing down only within ``v_pref * 1 s`` of the goal);
3. ``doStep`` computes every new velocity ``v_new`` from that one snapshot;
4. the command is the acceleration ``(v_new - v) / dt`` clipped to the disc
   ``|u| <= u_max`` and written through the vehicle's ``write_ctrl`` — the
   same input bound and the same physics as every other method. ORCA's
   collision-free guarantee assumes it can change velocity instantly, so the
   clipping can lead to true contacts (counted by MuJoCo, not by ORCA).

Parameters (reference notes, section 6; :class:`OrcaConfig`): ORCA radius =
true radius x (1 + ``inflation``) (0.55 m for the paper's agents), maximum
speed ``v_max``, neighbour distance 15 m, 10 neighbours, time horizon 3 s for
agents and obstacles. Passive agents are in the simulator with their true
velocity and zero preferred velocity (ORCA assumes they reciprocate; they do
not). Static obstacles enter as RVO2 polygons: boxes exactly, discs and
capsules as a 16-gon circumscribing their bounding disc.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from ..errors import MjcbfError
from ..world import World
from .base import Controller, require_point_mass


@dataclass(frozen=True)
class OrcaConfig:
    """RVO2 agent parameters.

    Attributes:
        neighbor_dist: Neighbours within this centre distance are considered, in [m].
        max_neighbors: At most this many neighbours per agent.
        time_horizon: ORCA time horizon for agents, in [s].
        time_horizon_obst: ORCA time horizon for static obstacles, in [s].
        goal_slowdown: Within ``v_pref * goal_slowdown`` of its goal an agent's
            preferred speed falls linearly to zero, in [s].
        obstacle_sides: Sides of the polygon circumscribing a round obstacle.
    """

    neighbor_dist: float = 15.0
    max_neighbors: int = 10
    time_horizon: float = 3.0
    time_horizon_obst: float = 3.0
    goal_slowdown: float = 1.0
    obstacle_sides: int = 16


def import_pyrvo():
    """Import ``pyrvo``, with a clear error when it is missing.

    RVO2 runs ``doStep`` in OpenMP threads, which by default spin for a while
    after each step: on a machine with few cores they take the core from
    whatever runs next in the process (a CBF-VO run timed after an ORCA run
    was measured 1.7x slower; ``scripts/bench.py``). So unless the user set
    it, ``OMP_WAIT_POLICY`` is ``PASSIVE`` before the OpenMP runtime loads
    with pyrvo (it has no effect once an OpenMP runtime is loaded).
    """
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    try:
        import pyrvo
    except ImportError:
        raise MjcbfError("method: 'orca' needs pyrvo; install the extra: "
                         "pip install 'mjcbf[peers]'") from None
    return pyrvo


def obstacle_polygon(o, sides: int = 16) -> list[tuple[float, float]]:
    """Counter-clockwise polygon of a static obstacle, in [m] (RVO2 order)."""
    cx, cy = o.position
    if o.shape == "box":
        hx, hy = o.size
        c, s = math.cos(o.yaw), math.sin(o.yaw)
        corners = [(hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)]
        return [(cx + c * x - s * y, cy + s * x + c * y) for x, y in corners]
    rad = o.bounding_radius / math.cos(math.pi / sides)  # circumscribed: contains the disc
    return [(cx + rad * math.cos(2 * math.pi * k / sides),
             cy + rad * math.sin(2 * math.pi * k / sides)) for k in range(sides)]


class OrcaController(Controller):
    """ORCA velocities turned into bounded accelerations (see the module docstring)."""

    name = "orca"

    def __init__(self, world: World, config: OrcaConfig = OrcaConfig()):
        super().__init__(world)
        pyrvo = import_pyrvo()
        self.config = config
        self.dt = world.scene.timestep
        sim = pyrvo.RVOSimulator()
        sim.set_time_step(self.dt)
        self.sim = sim
        # RVO2 refuses agents before defaults exist; every field is set per agent below.
        sim.set_agent_defaults(config.neighbor_dist, config.max_neighbors, config.time_horizon,
                               config.time_horizon_obst, 0.5, 1.0)
        for i in range(world.n):
            q = world.params[i]
            if sim.add_agent((0.0, 0.0)) != i:
                raise MjcbfError(f"method: pyrvo did not accept agent {i}")
            sim.set_agent_neighbor_dist(i, config.neighbor_dist)
            sim.set_agent_max_neighbors(i, config.max_neighbors)
            sim.set_agent_time_horizon(i, config.time_horizon)
            sim.set_agent_time_horizon_obst(i, config.time_horizon_obst)
            sim.set_agent_radius(i, float(world.radius[i] * (1.0 + q.inflation)))
            sim.set_agent_max_speed(i, float(q.v_max))
        for o in world.scene.obstacles:
            sim.add_obstacle(obstacle_polygon(o, config.obstacle_sides))
        if world.scene.obstacles:
            sim.process_obstacles()
        self.v_pref = world.param_array("v_pref").copy()
        self.u_max = world.param_array("u_max").copy()
        require_point_mass(world, "orca")

    def preferred(self, P: np.ndarray) -> np.ndarray:
        """Preferred velocities (N, 2) toward the goals, in [m/s]; zero for passive agents."""
        err = self.world.goal - P
        dist = np.linalg.norm(err, axis=1, keepdims=True)
        speed = np.minimum(self.v_pref[:, None], dist / self.config.goal_slowdown)
        pref = np.divide(err, dist, out=np.zeros_like(err), where=dist > 1e-12) * speed
        pref[self.world.passive] = 0.0
        return pref

    def compute(self, data) -> list[np.ndarray]:
        world = self.world
        _, P, V = self.observe(data)
        pref = self.preferred(P)
        sim = self.sim
        for i in range(world.n):
            sim.set_agent_position(i, (float(P[i, 0]), float(P[i, 1])))
            sim.set_agent_velocity(i, (float(V[i, 0]), float(V[i, 1])))
            sim.set_agent_pref_velocity(i, (float(pref[i, 0]), float(pref[i, 1])))
        sim.do_step()
        v_new = np.array([sim.get_agent_velocity(i).to_tuple() for i in range(world.n)])
        U = (v_new - V) / self.dt
        norm = np.linalg.norm(U, axis=1, keepdims=True)
        U *= np.minimum(1.0, self.u_max[:, None] / np.maximum(norm, 1e-12))
        return [U[g.index[rows]] for g, rows in zip(world.groups, self._ctrl_rows)]


def orca(world) -> OrcaController:
    """ORCA through pyrvo (RVO2)."""
    return OrcaController(world)
