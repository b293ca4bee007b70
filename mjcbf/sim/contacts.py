"""Collision verification from MuJoCo's own contacts, on the true geometry.

This module is the independent judge of the zero-collision claim: it reads only
``MjData.contact`` and the compiled model's geoms (true radii, never the
controller's inflated ones) and never calls the controller's geometry.

* A *collision* is the onset of contact for a pair: a pair in contact over
  consecutive steps counts once; it counts again after it separated.
* Agent-agent pairs (passive agents included) and agent-obstacle pairs are
  counted separately.
* ``min_clearance`` is the smallest centre distance minus the sum of true
  radii over pairs and time (spheres), or MuJoCo's signed geom distance for
  other shapes.
* In a 3-D scene (``dim = 3``), ``floor_contacts`` counts the onsets of an
  agent's true collision geometry touching the floor plane (geom ``floor``,
  signed distance <= 0: a sphere's centre height above the plane minus its
  radius, MuJoCo's ``mj_geomDistance`` for other geoms). It is geometric, not
  read from ``MjData.contact``: sphere agents do not collide with the floor
  in MuJoCo (contact bits), so one flying into it would otherwise pass
  unseen. An agent touching the floor in the initial state (a quadrotor
  resting before take-off) is not an onset; it counts once it has left the
  floor and touches it again. These onsets are neither collisions nor
  ``in_contact`` (nor ``events``). Planar scenes have ``None``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from . import clearance


_BOUND_MARGIN = 1.0e-4
"""[m]: how far above the run's minimum clearance a bound must be before
the monitor does not ask MuJoCo for that pair's distance (far more than the
bound's rounding and MuJoCo's convex-distance tolerance)."""


@dataclass
class ContactEvent:
    """One contact onset: simulation time in [s] and the pair (agent, other).

    ``other`` is an agent index, or ``-1 - k`` for obstacle ``k``.
    """

    time: float
    a: int
    b: int


@dataclass
class ContactReport:
    collisions: int = 0
    obstacle_collisions: int = 0
    min_clearance: float = float("inf")
    min_obstacle_clearance: float = float("inf")
    events: list[ContactEvent] = field(default_factory=list)
    floor_contacts: int | None = None
    """Onsets of agent-floor contact (3-D scenes; ``None`` in the plane)."""


class ContactMonitor:
    """Counts contact onsets and the minimum clearance of a run.

    Args:
        model: Compiled model.
        agent_geoms: Collision geom ids of each agent (list of N arrays).
        obstacle_geoms: Geom id of each static obstacle (M,).
        clearance_every: Compute the clearance every this many updates
            (contacts are always counted every update).
    """

    def __init__(self, model: mujoco.MjModel, agent_geoms: list[np.ndarray],
                 obstacle_geoms: np.ndarray, clearance_every: int = 1, dim: int = 2):
        self.model = model
        # Clearances between spheres use their centres' first ``dim`` coordinates
        # (2: planar agents share one height; 3: agents in space).
        self.dim = int(dim)
        self.n = len(agent_geoms)
        # owner[g] = agent index, -1-k for obstacle k, or a sentinel for the rest.
        self._none = -(10**9)
        self.owner = np.full(model.ngeom, self._none, dtype=np.int64)
        for i, geoms in enumerate(agent_geoms):
            self.owner[geoms] = i
        for k, g in enumerate(obstacle_geoms):
            self.owner[g] = -1 - k
        self.obstacle_geoms = np.asarray(obstacle_geoms, dtype=np.int64)
        self.agent_geoms = agent_geoms
        sphere = mujoco.mjtGeom.mjGEOM_SPHERE
        self._all_spheres = all(len(g) == 1 and model.geom_type[g[0]] == sphere
                                for g in agent_geoms)
        if self._all_spheres:
            self._sphere_geom = np.array([g[0] for g in agent_geoms], dtype=np.int64)
            self._sphere_r = model.geom_size[self._sphere_geom, 0].copy()
            # (the searches compiled or loaded now, not in a step)
            if self.n > 200:
                clearance.min_gap_within(np.zeros((2, self.dim)), np.ones(2), 1.0)
            else:
                clearance.min_gap_dense(np.zeros((2, 3)), np.ones(2), self.dim)
        ball = np.array([model.geom_type[g] == sphere for g in self.obstacle_geoms], dtype=bool)
        self._obs_ball = self.obstacle_geoms[ball]
        self._ball_r = model.geom_size[self._obs_ball, 0].copy()
        self._obs_other = self.obstacle_geoms[~ball]
        self._other_aabb = model.geom_aabb[self._obs_other].copy()
        if self._all_spheres:
            if len(self._obs_ball):
                clearance.min_gap_to_spheres(np.zeros((1, 3)), np.ones(1), np.zeros((1, 3)),
                                             np.ones(1), self.dim)
            if len(self._obs_other):
                clearance.gap_candidates(np.zeros((1, 3)), np.ones(1), np.zeros((1, 3)),
                                         np.eye(3).reshape(1, 9), np.ones((1, 6)), 0.0)
        self.clearance_every = max(1, int(clearance_every))
        self._count = 0
        self._active: set[tuple[int, int]] = set()
        self.in_contact = np.zeros(self.n, dtype=bool)
        self.report = ContactReport()
        self._fromto = np.zeros(6)
        floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        # The floor matters only for agents that move in space.
        self.floor = int(floor) if self.dim == 3 and floor >= 0 else -1
        self.on_floor = np.zeros(self.n, dtype=bool)
        self._floor_seen = False
        if self.floor >= 0:
            self.report.floor_contacts = 0

    def update(self, data: mujoco.MjData, force_clearance: bool = False) -> None:
        """Read the contacts MuJoCo found in ``data`` (call after every
        ``mj_step``, whose contacts are those of the state it started from, and
        once after ``mj_forward`` on the final state)."""
        ncon = data.ncon
        pairs: set[tuple[int, int]] = set()
        self.in_contact[:] = False
        if ncon:
            dist = data.contact.dist[:ncon]
            # Only penetrating contacts count (d < 0; MuJoCo also reports pairs
            # within their margin): selected in numpy, the loop sees only those.
            hit = np.nonzero(~(dist >= 0.0))[0]
            geoms = data.contact.geom[:ncon][hit]
            dist = dist[hit]
            o1 = self.owner[geoms[:, 0]]
            o2 = self.owner[geoms[:, 1]]
            for a, b, d in zip(o1.tolist(), o2.tolist(), dist.tolist()):
                if a == self._none or b == self._none:
                    continue
                if a < 0 and b < 0:
                    continue  # obstacle-obstacle: both static
                if a < 0 or (b >= 0 and b < a):
                    a, b = b, a
                if a == b:
                    continue
                pairs.add((a, b))
                self.in_contact[a] = True
                if b >= 0:
                    self.in_contact[b] = True
        for a, b in pairs - self._active:
            self.report.events.append(ContactEvent(float(data.time), a, b))
            if b >= 0:
                self.report.collisions += 1
            else:
                self.report.obstacle_collisions += 1
        self._active = pairs
        if self.floor >= 0:
            self._floor_update(data)
        if self._count % self.clearance_every == 0 or force_clearance:
            self._clearance(data)
        self._count += 1

    def floor_distance(self, data: mujoco.MjData) -> np.ndarray:
        """Signed distance (N,) of each agent's collision geometry from the
        floor plane, in [m] (3-D scenes; negative = below it). A non-sphere
        geom farther than 1 km reads 1 km."""
        f = self.floor
        normal = data.geom_xmat[f].reshape(3, 3)[:, 2]
        if self._all_spheres:
            c = data.geom_xpos[self._sphere_geom] - data.geom_xpos[f]
            return c @ normal - self._sphere_r
        return np.array([self._geom_distance(data, g, f) if len(g) else np.inf
                         for g in self.agent_geoms])

    def _floor_update(self, data: mujoco.MjData) -> None:
        touching = self.floor_distance(data) <= 0.0
        if self._floor_seen:
            self.report.floor_contacts += int(np.count_nonzero(touching & ~self.on_floor))
        self._floor_seen = True  # the initial state's touching agents are at rest there
        self.on_floor = touching

    def _clearance(self, data: mujoco.MjData) -> None:
        rep = self.report
        if self._all_spheres:
            xpos = data.geom_xpos
            P3 = xpos[self._sphere_geom]
            if self.n >= 2:
                if self.n <= 200:
                    rep.min_clearance = min(rep.min_clearance, clearance.min_gap_dense(
                        P3, self._sphere_r, self.dim))
                else:
                    rep.min_clearance = min(rep.min_clearance, self._grid_clearance(
                        P3[:, :self.dim], rep.min_clearance))
            if len(self._obs_ball):
                gap = clearance.min_gap_to_spheres(P3, self._sphere_r, xpos[self._obs_ball],
                                                   self._ball_r, self.dim)
                rep.min_obstacle_clearance = min(rep.min_obstacle_clearance, gap)
            if len(self._obs_other):
                self._other_clearance(data, P3)
        else:
            for i in range(self.n):
                for j in range(i + 1, self.n):
                    for gi in self.agent_geoms[i]:
                        rep.min_clearance = min(
                            rep.min_clearance, self._geom_distance(data, self.agent_geoms[j], gi))
                for g in self.obstacle_geoms:
                    rep.min_obstacle_clearance = min(
                        rep.min_obstacle_clearance,
                        self._geom_distance(data, self.agent_geoms[i], g))

    def _other_clearance(self, data: mujoco.MjData, P3: np.ndarray) -> None:
        """The sphere agents' (centres ``P3`` (n, 3)) smallest gap to the
        obstacles that are not spheres, MuJoCo's ``mj_geomDistance``, for
        the pairs that could beat the run's minimum: a pair whose lower bound
        (the distance to the geom's bounding box,
        :func:`.clearance.gap_candidates`) is ``_BOUND_MARGIN`` or more
        above it cannot, so MuJoCo is not asked (the minimum is the same
        float as when every pair is asked)."""
        rep = self.report
        box = self._obs_other
        best = rep.min_obstacle_clearance
        pairs = clearance.gap_candidates(P3, self._sphere_r, data.geom_xpos[box],
                                         data.geom_xmat[box], self._other_aabb,
                                         best + _BOUND_MARGIN)
        for i, k in pairs.tolist():
            best = min(best, mujoco.mj_geomDistance(self.model, data, int(self._sphere_geom[i]),
                                                    int(box[k]), 1.0e3, self._fromto))
        rep.min_obstacle_clearance = best

    def _geom_distance(self, data: mujoco.MjData, geoms: np.ndarray, other: int,
                       distmax: float = 1.0e3) -> float:
        best = float("inf")
        for g in np.atleast_1d(geoms):
            best = min(best, mujoco.mj_geomDistance(self.model, data, int(g), int(other),
                                                    distmax, self._fromto))
        return best

    def _grid_clearance(self, pos: np.ndarray, below: float = float("inf")) -> float:
        """Pairwise min gap for large N on a grid (:mod:`mjcbf.sim.clearance`),
        as far as it is below ``below`` (the run's minimum so far):
        ``min(below, result)`` is ``min(below, the exact minimum gap)``.

        With ``below`` finite only the pairs that could beat it are checked
        (centres closer than ``2 r_max + below``): a crowd's minimum changes
        little from step to step, so these are few, and the one that wins is
        the same pair with the same value; ``inf`` when no pair beats it.
        With ``below`` infinite (the first call), the pairs closer than
        ``2 r_max + 1`` m, then, if none has a gap below 1 m, grids of
        growing cut-off until no pair beyond it can do better (exact too).
        Where the grid declines (a dense cluster beside a wide extent), a
        k-d tree: its pairs within the cut-off up to a 1 m limit, above that
        the nearest-centre pairs (exact for equal radii).
        """
        r = self._sphere_r
        reach = 2.0 * float(r.max())
        finite = math.isfinite(below)
        limit = below if finite else 1.0
        pos_c = np.ascontiguousarray(pos, dtype=float)
        tree = None
        if reach + limit > 0.0:   # (else no pair can have a gap below ``limit``)
            # (+1e-9: a pair on the boundary is kept whatever the rounding.)
            cut = reach + limit + 1e-9
            best = clearance.min_gap_within(pos_c, r, cut)
            if math.isnan(best) and limit <= 1.0:
                tree = _tree(pos)
                pairs = tree.query_pairs(cut, output_type="ndarray")
                best = math.inf
                if len(pairs):
                    d = np.linalg.norm(pos[pairs[:, 0]] - pos[pairs[:, 1]], axis=1)
                    best = float(np.min(d - r[pairs[:, 0]] - r[pairs[:, 1]]))
            if best < limit:
                return float(best)
            if finite and not math.isnan(best):
                return float("inf")   # no pair beats ``below``
        elif finite:
            return float("inf")
        if tree is None and not finite:
            # Every gap is at least 1 m: widen the grid's cut-off until the best
            # gap it finds is below any gap of a pair beyond the cut-off
            # (centres at least c apart: gap >= c - 2 r_max), which makes it
            # the smallest of all. (A k-d tree here cost 2-3x more in a
            # controller's step than alone: its code and data are cold.)
            c = 2.0 * (reach + limit + 1e-9)
            while True:
                best = clearance.min_gap_within(pos_c, r, c)
                if math.isnan(best):
                    break
                if best <= c * (1.0 - 1e-9) - reach:
                    return float(best)
                c *= 2.0
        tree = _tree(pos) if tree is None else tree
        d, j = tree.query(pos, k=2)
        return float(np.min(d[:, 1] - r - r[j[:, 1]]))


def _tree(pos: np.ndarray):
    """A k-d tree of the centres ``pos`` (n, d) for the clearance search (the
    layout changes how fast it is built, not what it finds)."""
    from scipy.spatial import cKDTree

    return cKDTree(pos, balanced_tree=False, compact_nodes=False)
