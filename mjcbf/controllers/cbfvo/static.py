"""Static obstacles in the controller: which enter as discs, which as
closest points.

Disc obstacles are handled exactly like agents with zero velocity (they join
the pairwise barrier arrays of :class:`~mjcbf.controllers.cbfvo.CbfVoController`).
Boxes and capsules enter through their *closest points*: :meth:`StaticRows.closest`
gives, for all agents of a vehicle group in one compiled call
(:func:`mjcbf.shapes.closest.closest_points`, analytic, checked against
``mujoco.mj_geomDistance``), the vector ``p`` from each agent's centre to the
closest point ``c`` of each nearby box or capsule and the curvature term
``kappa`` below. The controller hands every closest point to the compiled
pair kernel (:func:`mjcbf.qp.pair_kernel.group_rows`) as one more object of
radius 0 at rest (``kappa >= 0`` marks it), so its rows join the agent's
pairwise rows in one owner-sorted block; :mod:`.static_spec` builds the same
rows with :mod:`mjcbf.barriers`, the specification the kernel is tested against.

* The centre distance is ``D = |c - p_i|``, the direction
  ``p_hat = (c - p_i) / D`` (the paper's ``d_ij`` and ``p_hat_ij``).
* The braking CBF is the paper's ``h_c = D - delta - nu^2 / (2 u_max)`` with
  ``nu = min(0, v_ij . p_hat)``, ``v_ij = -v_i`` (static obstacle) and
  ``delta = r_i (1 + inflation)``.

**Gradient (derivation).** ``D(p_i)`` is the distance from the agent's centre
to a convex set; outside the set it is C1 with ``grad_{p_i} D = -p_hat``, and
its Hessian is ``kappa (I - p_hat p_hat^T)`` where ``kappa = 1 / (D + rho)`` and
``rho`` is the radius of curvature of the obstacle's boundary at ``c``:
``rho = 0`` at a box corner (``kappa = 1 / D``, exactly a point obstacle at
``c``), ``rho = r_cap`` on a capsule's end cap (a disc of radius ``r_cap``
centred at the end point), ``rho = inf`` on a flat face or a capsule's straight
side (``kappa = 0``: ``p_hat`` does not rotate). With the relative position
``p = c - p_i`` (``dp/dt = v``), this gives

    dh/dp = p_hat - (nu / u_max) kappa (v - (v . p_hat) p_hat),
    dh/dv = -(nu / u_max) p_hat,

which is :func:`mjcbf.barriers.h_brake` with ``1/|p|`` replaced by ``kappa``
(for ``kappa = 1 / D`` the two agree). Treating the
closest point as a point obstacle of radius 0 (``kappa = 1 / D`` everywhere)
is exact at corners but **not** conservative on faces or capsule caps: while
approaching (``nu < 0``) the rotation term ``-(nu/u_max) kappa |v_perp|^2`` is
non-negative, so overestimating ``kappa`` over-predicts ``dh/dt`` and admits
inputs that the true barrier would not (``tests/test_static.py`` checks
both claims against finite differences of the true ``h_c``). The region is
classified analytically from the agent centre in the obstacle's frame (box:
face region if ``|x| <= h_x`` or ``|y| <= h_y``, else corner; capsule: side if
the centre projects inside the segment, else cap).

**Sampled-data row.** With ``params.barrier = "sampled"`` (the double
integrator's default) each nearby obstacle gets exactly the row a disc gets,
:func:`mjcbf.barriers.sampled_brake_row` with ``p`` the vector to the closest
point and share 1: the distance to a convex set is convex in position, which
is all the row's bound needs (``docs/safety.md``). With ``"continuous"`` the
braking row above is added while approaching (it does not depend on ``u``
otherwise, so one step of full acceleration at a wall an agent rests against
was unconstrained: in the doorway scene agents crept 1 mm into the wall), and
the same sampled row with capacity ``u_max`` guards the step (honouring
``params.discrete_guard``); ``"stopping"`` takes the stopping-distance row
while the agent moves, with the same guard.

**VO guidance (soft rows).** The VO term for a
box or capsule uses the *closest point* ``c`` as a disc of radius 0, with the
agent's inflated radius ``r_i (1 + inflation)``: the rows come from the same
query as the braking row, are exact for corner-like features, and never close
a gap. The obstacle's bounding disc, the other obvious choice, would cover a
doorway between two wall segments (a 4 m wall has a 2 m bounding radius) and
make the doorway scene unsolvable. The cost is weak guidance for an oblique
approach to a long face (the ray from the agent misses the disc around the
foot point); there the braking row still keeps the agent safe.

**Cut-off.** Only obstacles within ``distmax`` of the agent get a query and a
row, with ``distmax`` the distance beyond which the row cannot bind:
``h_c >= d - r_i infl - |v|^2/(2 u_max)`` and ``|dh/dt| <= |v| (2 +
|v|^2 kappa_max / u_max)``, so a row with ``alpha_c h_c`` above that bound is
slack for every input. A centre-distance pre-filter with the obstacle's
bounding radius skips far obstacles (the surface distance is never smaller).

**In space** (``world.dim == 3``) the same holds with 3-vectors: ``p`` and
``p_hat`` are (3,), and disc obstacles are spheres in the pairwise arrays. Only ``kappa``
changes character: a box edge or a capsule's cylinder curves about one axis,
which a scalar ``kappa`` cannot express; the shapes return 0 there, the
conservative choice (``mjcbf/shapes/box.py`` derives it); the default
sampled row does not use ``kappa`` at all.

Agents whose collision geometry is not one sphere are represented by the
ball of their radius when their vehicle declares ``within_radius`` (the
quadrotor: its frame lies inside it), which only lowers the distances;
otherwise, if any controlled agent is such, every obstacle falls back to its
bounding disc (conservative) and :attr:`StaticRows.exact` is ``False``. A non-disc shape the compiled kernel
does not know (a plug-in) is queried through ``mujoco.mj_geomDistance``, one
call per pair.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numba
import numpy as np

from ...barriers import bicycle
from ...shapes import SHAPES
from ...shapes.closest import closest_points, pack

_EPS = 1e-12


def _norm(x: np.ndarray) -> float:
    """Euclidean norm of a 2- or 3-vector (``np.hypot`` in the plane, as always)."""
    if len(x) == 2:
        return float(np.hypot(x[0], x[1]))
    return float(np.linalg.norm(x))


class Points(NamedTuple):
    """Closest points of a vehicle group's agents to their nearby obstacles.

    Attributes:
        n: Local agent of each point (Q,), sorted (then by obstacle).
        k: Obstacle index (Q,) in the scene's obstacle list.
        p: Agent centre to closest obstacle point (Q, d), in [m].
        kappa: Boundary curvature term ``1 / (D + rho)`` (Q,), in [1/m].
    """

    n: np.ndarray
    k: np.ndarray
    p: np.ndarray
    kappa: np.ndarray


@dataclass
class Nearby:
    """Closest-point query results of one agent against its nearby obstacles.

    Attributes:
        k: Obstacle indices (m,) in the scene's obstacle list.
        p: Agent centre to closest obstacle point (m, d), in [m] (d = world.dim).
        kappa: Boundary curvature term ``1 / (D + rho)`` (m,), in [1/m].
    """

    k: np.ndarray
    p: np.ndarray
    kappa: np.ndarray


class StaticRows:
    """Hard (and optional soft) rows for non-disc static obstacles.

    Args:
        world: The compiled world.

    Attributes:
        as_disc: Mask (M,) of obstacles the controller treats as discs of
            radius ``disc_radius`` in the pairwise arrays.
        disc_radius: (M,) radius used for those, in [m].
        exact: ``False`` when the bounding-disc fallback is in use.
        queries: Number of (agent, obstacle) closest points computed (past
            the bounding-sphere pre-filter).
    """

    def __init__(self, world):
        obstacles = world.scene.obstacles
        self.world = world
        model = world.model
        shapes = [SHAPES.get(o.shape)() for o in obstacles]
        sphere = mujoco.mjtGeom.mjGEOM_SPHERE
        one_sphere = [len(world.agent_geoms[i]) == 1
                      and model.geom_type[world.agent_geoms[i][0]] == sphere
                      for i in range(world.n)]
        bounded = np.zeros(world.n, dtype=bool)
        for g in world.groups:
            bounded[g.index] = g.vehicle.within_radius
        # Agents bounded by their radius use the analytic closest points of
        # that ball (conservative); the MuJoCo query of a plug-in shape needs
        # one sphere geom.
        non_disc = [k for k, s in enumerate(shapes) if not s.is_disc]
        compiled = not non_disc or pack([obstacles[k] for k in non_disc],
                                        [shapes[k] for k in non_disc], world.dim) is not None
        self.exact = all(one_sphere[i] or (bounded[i] and compiled) for i in world.controlled)
        self.as_disc = np.array([s.is_disc or not self.exact for s in shapes], dtype=bool)
        self.disc_radius = np.array([o.radius if s.is_disc else o.bounding_radius
                                     for o, s in zip(obstacles, shapes)], dtype=float)
        self.dim = int(world.dim)
        self.queries = 0
        self._cap = np.full(world.n, np.inf)
        self._sampled = np.zeros(world.n, dtype=bool)
        self._stopping = np.zeros(world.n, dtype=bool)
        self._bicycle = np.zeros(world.n, dtype=bool)
        self._k = np.nonzero(~self.as_disc)[0]
        if len(self._k) == 0:
            return
        obs = [obstacles[k] for k in self._k]
        self._geom = world.obstacle_geoms[self._k].astype(int)
        self._centre = np.array([o.position for o in obs], dtype=float)
        self._bound = np.array([o.bounding_radius for o in obs], dtype=float)
        self._obs = obs
        self._shapes = [shapes[k] for k in self._k]
        self._packed = pack(obs, self._shapes, self.dim)
        warm_up()
        self._agent_geom = np.array([int(g[0]) if len(g) else -1 for g in world.agent_geoms])
        self._r = world.radius.astype(float)
        self._infl = world.param_array("inflation").copy() * self._r
        self._u_max = world.param_array("u_max").copy()
        self._alpha_c = world.param_array("alpha_c").copy()
        self._sensing = world.param_array("sensing_radius").copy()
        self._k_vo = world.param_array("k_vo").copy()
        self._horizon = world.param_array("tcol_horizon").copy()
        self._alpha_vo = world.param_array("alpha_vo").copy()
        self._guard = world.param_array("discrete_guard").copy()
        # A private MjData for the MuJoCo queries of _mj_nearby: they must see
        # each agent at the controller's snapshot position (between mj_step
        # calls the live data's geom_xpos still holds the previous step's
        # kinematics), and the controller must never write into the
        # simulation's data.
        self.dt = float(world.scene.timestep)
        self._scratch = mujoco.MjData(model)
        mujoco.mj_kinematics(model, self._scratch)
        self._z = world.data.geom_xpos[np.maximum(self._agent_geom, 0), 2].copy()
        self._fromto = np.zeros(6)

    def set_capacity(self, cap: np.ndarray, sampled: np.ndarray,
                     stopping: np.ndarray | None = None,
                     bicycle: np.ndarray | None = None) -> None:
        """Use the sampled-data braking row (:func:`mjcbf.barriers.sampled_brake_row`,
        capacity ``cap`` (N,) in [m/s^2]) for the agents with ``sampled`` (N,)
        true, instead of the continuous row and the step guard, and the
        stopping-distance row (:func:`mjcbf.barriers.stopping_row`) in place
        of the continuous row for those with ``stopping`` (N,) true. Agents
        with ``bicycle`` (N,) true get the bicycle's sampled-data row (built
        by the controller, :mod:`mjcbf.barriers.bicycle`); their cut-off is
        also at least that row's (:meth:`_distmax`)."""
        self._cap = np.asarray(cap, dtype=float)
        self._sampled = np.asarray(sampled, dtype=bool)
        if stopping is not None:
            self._stopping = np.asarray(stopping, dtype=bool)
        if bicycle is not None:
            self._bicycle = np.asarray(bicycle, dtype=bool)

    @property
    def active(self) -> bool:
        """Some obstacle is not treated as a disc (its rows come from here)."""
        return len(self._k) > 0

    # ------------------------------------------------------------------------------

    def _distmax(self, idx: np.ndarray, v_i: np.ndarray) -> np.ndarray:
        """Surface distance (k,) beyond which the rows of agents ``idx`` (k,)
        with velocities ``v_i`` (k, d) [m/s] cannot bind, in [m]. For a
        bicycle agent at least ``infl + sigma(x) + W / gamma + 0.1`` (``x =
        |v_i|``, ``W`` of :func:`mjcbf.barriers.bicycle.bicycle_brake_radius`
        for an object at rest), never capped by the sensing radius."""
        out = cutoff(idx, v_i, self._sampled, self._cap, self._u_max, self._r,
                       self._infl, self._alpha_c, self._sensing, self.dt)
        bike = self._bicycle[idx]
        if bike.any():
            dt, u, cap = self.dt, self._u_max[idx], self._cap[idx]
            x = np.sqrt(np.einsum("ki,ki->k", v_i, v_i))
            sg = bicycle.sigma(x, cap, dt)
            W = x * dt + 0.5 * u * dt * dt + bicycle.sigma(x + u * dt, cap, dt) - sg
            gamma = np.minimum(1.0, self._alpha_c[idx] * dt)
            out = np.where(bike, np.maximum(out, self._infl[idx] + sg + W / gamma + 0.1), out)
        return out

    def compiled_query(self, idx: np.ndarray) -> tuple | None:
        """What a compiled caller needs to run :meth:`closest` itself for the
        agents ``idx`` (k,) (:mod:`.fused`): ``(cut, obstacles)``, with
        ``cutoff(idx, v_i, *cut)`` the cut-off (:meth:`_distmax` without the
        bicycle's term) and ``obstacles`` the agents' radii (k,) followed by
        the packed shapes, as :func:`mjcbf.shapes.closest.closest_points`
        takes them; ``None`` without such obstacles or for a plug-in shape
        (MuJoCo's query)."""
        if not self.active or self._packed is None:
            return None
        cut = (self._sampled, self._cap, self._u_max, self._r, self._infl, self._alpha_c,
               self._sensing, self.dt)
        return cut, (np.ascontiguousarray(self._r[idx], dtype=float), *self._packed)

    def closest(self, idx: np.ndarray, p_i: np.ndarray, v_i: np.ndarray) -> Points:
        """Closest points of the nearby non-disc obstacles of a group's agents
        ``idx`` (k,) at centres ``p_i`` (k, d) [m] and velocities ``v_i`` (k, d)
        [m/s], within the cut-off :meth:`_distmax`, in one compiled call."""
        distmax = self._distmax(idx, v_i)
        if self._packed is None:  # a plug-in shape: one MuJoCo query per pair
            near = [self._mj_nearby(int(i), p_i[n], float(distmax[n]))
                    for n, i in enumerate(idx.tolist())]
            return Points(np.repeat(np.arange(len(idx)), [len(c.k) for c in near]),
                          np.concatenate([c.k for c in near]),
                          np.concatenate([c.p for c in near]),
                          np.concatenate([c.kappa for c in near]))
        n, m, rel, _, kappa, evaluated = closest_points(
            p_i, self._r[idx], distmax, *self._packed)
        self.queries += evaluated
        return Points(n, self._k[m], rel, kappa)

    def nearby(self, i: int, p: np.ndarray, speed: float, distmax: float | None = None
               ) -> Nearby:
        """Closest points of the non-disc obstacles near agent ``i``.

        Args:
            i: Scene index of the agent.
            p: Its centre (d,), in [m].
            speed: Its speed, in [m/s] (sets the cut-off).
            distmax: Surface-distance cut-off, in [m] (default: the distance
                beyond which the braking row cannot bind).
        """
        if len(self._k) == 0:
            return Nearby(np.zeros(0, dtype=np.int64), np.zeros((0, self.dim)), np.zeros(0))
        idx = np.array([i], dtype=np.int64)
        d = self._distmax(idx, np.array([[float(speed)]]))[0] if distmax is None \
            else float(distmax)
        p = np.asarray(p, dtype=float)
        if self._packed is None:
            return self._mj_nearby(i, p, d)
        _, m, rel, _, kappa, evaluated = closest_points(
            p[None], self._r[idx], np.array([d]), *self._packed)
        self.queries += evaluated
        return Nearby(self._k[m], rel, kappa)

    def _mj_nearby(self, i: int, p: np.ndarray, distmax: float) -> Nearby:
        """:meth:`nearby` through ``mujoco.mj_geomDistance`` (shapes the
        compiled kernel does not know)."""
        dim = self.dim
        r = self._r[i]
        gap = np.linalg.norm(self._centre - p, axis=1) - self._bound - r
        cand = np.nonzero(gap <= distmax)[0]
        ks, ps, kappas = [], [], []
        if len(cand):
            g = int(self._agent_geom[i])
            # Planar agents share one height; one in space sits at its centre.
            self._scratch.geom_xpos[g] = (p[0], p[1], self._z[i]) if dim == 2 else p
        for c in cand:
            d = mujoco.mj_geomDistance(self.world.model, self._scratch, g, int(self._geom[c]),
                                       distmax, self._fromto)
            self.queries += 1
            if d >= distmax:
                continue
            D = d + r
            rel = self._fromto[3:3 + dim] - p
            norm = _norm(rel)
            if norm > 1e-9 and D > 1e-9:
                p_hat = rel / norm
            else:  # centre on (or inside) the boundary: toward the obstacle's centre
                away = self._centre[c] - p
                p_hat = away / max(_norm(away), _EPS)
            ks.append(self._k[c])
            ps.append(p_hat * max(D, 1e-9))
            kappas.append(self._shapes[c].kappa(self._obs[c], p, D))
        return Nearby(np.asarray(ks, dtype=np.int64),
                      np.asarray(ps, dtype=float).reshape(-1, dim),
                      np.asarray(kappas, dtype=float))

    def barrier_min(self, pts: Points, idx: np.ndarray, v_i: np.ndarray) -> np.ndarray:
        """Smallest braking barrier ``h_c`` (k,) of each agent against its
        closest points ``pts`` (``inf`` if none), in [m], with the capacity
        of its row (sampled) or ``u_max``."""
        out = np.full(len(idx), np.inf)
        if len(pts.n):
            i = idx[pts.n]
            d = np.sqrt(np.einsum("qi,qi->q", pts.p, pts.p))
            nu = np.minimum(np.einsum("qi,qi->q", -v_i[pts.n], pts.p) / np.maximum(d, _EPS),
                            0.0)
            u = np.where(self._sampled[i], self._cap[i], self._u_max[i])
            np.minimum.at(out, pts.n, d - self._r[i] - self._infl[i] - nu * nu / (2.0 * u))
        return out


@numba.njit(cache=True)
def cutoff(idx, v, sampled, cap, u_max, r, infl, alpha_c, sensing, dt):
    """:meth:`StaticRows._distmax` (k,), in [m]: ``alpha_c h_c`` exceeds every
    possible ``|dh/dt|`` beyond it (the sampled row:
    :func:`mjcbf.barriers.sampled_brake_radius` with share 1 and
    ``|a + B u| <= u_max``); plus 0.1 m, and never beyond the sensing radius."""
    out = np.empty(idx.shape[0])
    for n in range(idx.shape[0]):
        i = idx[n]
        x = 0.0
        for e in range(v.shape[1]):
            x += v[n, e] * v[n, e]
        x, u = math.sqrt(x), u_max[i]
        if sampled[i]:
            gamma = min(1.0, alpha_c[i] * dt)
            e = 1.0 * dt * u
            gap = 0.0 + ((x + e) ** 2 - (1.0 - gamma) * x * x) / (2.0 * gamma * cap[i]) \
                + dt * (x + e) / gamma
            out[n] = min(infl[i] + gap + 0.1, sensing[i])
        else:
            kappa_max = 1.0 / (r[i] + infl[i])  # the closest point is never nearer while safe
            rate = x * (2.0 + x * x * kappa_max / u)
            out[n] = min(infl[i] + x * x / (2.0 * u) + rate / alpha_c[i] + 0.1, sensing[i])
    return out


def warm_up() -> None:
    """Compile (or load from numba's cache) the cut-off kernel."""
    one, i = np.ones(1), np.zeros(1, dtype=np.int64)
    for dim in (1, 2, 3):
        cutoff(i, np.ones((1, dim)), np.ones(1, dtype=np.bool_), one, one, one, one, one,
                 one, 0.05)
