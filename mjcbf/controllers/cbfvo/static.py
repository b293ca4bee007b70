"""Static obstacles in the controller: which enter as discs, which as MuJoCo
distance queries.

Disc obstacles are handled exactly like agents with zero velocity (they join
the pairwise barrier arrays of :class:`~mjcbf.controllers.cbfvo.CbfVoController`).
Boxes and capsules are handled by :class:`StaticRows`, which gives each agent one
braking-CBF row per nearby non-disc obstacle, from MuJoCo's own geometry:

* ``mujoco.mj_geomDistance(model, data, agent_geom, obstacle_geom, distmax,
  fromto)`` gives the surface distance ``d`` between the agent's true sphere
  and the obstacle geom, and the closest point ``c`` on the obstacle
  (``fromto[3:6]``; its first two entries in the plane). The centre distance is ``D = d + r_i``; the direction is
  ``p_hat = (c - p_i) / |c - p_i|`` (the paper's ``d_ij`` and ``p_hat_ij``).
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
the same sampled row with capacity ``u_max`` guards the step
(:meth:`StaticRows._step_guard`, honouring ``params.discrete_guard``).

**VO guidance (soft rows, :meth:`StaticRows.soft_rows`).** The VO term for a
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
bounding radius skips far obstacles without calling MuJoCo.

**In space** (``world.dim == 3``) the same holds with 3-vectors: the agent's
sphere is placed at its 3-D centre for the query, ``p`` and ``p_hat`` are
(3,), and disc obstacles are spheres in the pairwise arrays. Only ``kappa``
changes character: a box edge or a capsule's cylinder curves about one axis,
which a scalar ``kappa`` cannot express; the shapes return 0 there, the
conservative choice (``mjcbf/shapes/box.py`` derives it); the default
sampled row does not use ``kappa`` at all.

Agents whose collision geometry is not one sphere (a vehicle other than the
disc) cannot be represented by the query above; if any controlled agent is
such, every obstacle falls back to its bounding disc (conservative) and
:attr:`StaticRows.exact` is ``False``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from ... import barriers
from ...shapes import SHAPES

_EPS = 1e-12


def _norm(x: np.ndarray) -> float:
    """Euclidean norm of a 2- or 3-vector (``np.hypot`` in the plane, as always)."""
    if len(x) == 2:
        return float(np.hypot(x[0], x[1]))
    return float(np.linalg.norm(x))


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
        min_h: Smallest braking barrier value seen against a non-disc
            obstacle, in [m] (``inf`` if none).
        queries: Number of ``mj_geomDistance`` calls made.
    """

    def __init__(self, world):
        obstacles = world.scene.obstacles
        self.world = world
        model = world.model
        shapes = [SHAPES.get(o.shape)() for o in obstacles]
        sphere = mujoco.mjtGeom.mjGEOM_SPHERE
        self.exact = all(len(world.agent_geoms[i]) == 1
                         and model.geom_type[world.agent_geoms[i][0]] == sphere
                         for i in world.controlled)
        self.as_disc = np.array([s.is_disc or not self.exact for s in shapes], dtype=bool)
        self.disc_radius = np.array([o.radius if s.is_disc else o.bounding_radius
                                     for o, s in zip(obstacles, shapes)], dtype=float)
        self.dim = int(world.dim)
        self.min_h = math.inf
        self.last_min_h = np.zeros(0)
        self.queries = 0
        self._cap = np.full(world.n, np.inf)
        self._sampled = np.zeros(world.n, dtype=bool)
        self._stopping = np.zeros(world.n, dtype=bool)
        self._k = np.nonzero(~self.as_disc)[0]
        self._cache_key = None
        self._cache: list[Nearby] = []
        if len(self._k) == 0:
            return
        obs = [obstacles[k] for k in self._k]
        self._geom = world.obstacle_geoms[self._k].astype(int)
        self._centre = np.array([o.position for o in obs], dtype=float)
        self._bound = np.array([o.bounding_radius for o in obs], dtype=float)
        self._yaw = np.array([o.yaw for o in obs], dtype=float)
        self._obs = obs
        self._shapes = [shapes[k] for k in self._k]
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
        # A private MjData: the query must see each agent at the controller's
        # snapshot position (between mj_step calls the live data's geom_xpos
        # still holds the previous step's kinematics), and the controller must
        # never write into the simulation's data.
        self.dt = float(world.scene.timestep)
        self._scratch = mujoco.MjData(model)
        mujoco.mj_kinematics(model, self._scratch)
        self._z = world.data.geom_xpos[np.maximum(self._agent_geom, 0), 2].copy()
        self._fromto = np.zeros(6)

    def set_capacity(self, cap: np.ndarray, sampled: np.ndarray,
                     stopping: np.ndarray | None = None) -> None:
        """Use the sampled-data braking row (:func:`mjcbf.barriers.sampled_brake_row`,
        capacity ``cap`` (N,) in [m/s^2]) for the agents with ``sampled`` (N,)
        true, instead of the continuous row and the step guard, and the
        stopping-distance row (:func:`mjcbf.barriers.stopping_row`) in place
        of the continuous row for those with ``stopping`` (N,) true."""
        self._cap = np.asarray(cap, dtype=float)
        self._sampled = np.asarray(sampled, dtype=bool)
        if stopping is not None:
            self._stopping = np.asarray(stopping, dtype=bool)

    @property
    def active(self) -> bool:
        """Some obstacle is not treated as a disc (its rows come from here)."""
        return len(self._k) > 0

    # ------------------------------------------------------------------------------

    def _query(self, data, idx: np.ndarray, p_i: np.ndarray, v_i: np.ndarray) -> list[Nearby]:
        """Nearby non-disc obstacles of each agent (cached per snapshot and group)."""
        key = (id(data), float(data.time), tuple(int(i) for i in idx),
               p_i.tobytes(), v_i.tobytes())
        if key == self._cache_key:
            return self._cache
        out = []
        speed = np.linalg.norm(v_i, axis=1)
        for n, i in enumerate(idx):
            out.append(self.nearby(int(i), p_i[n], float(speed[n])))
        self._cache_key, self._cache = key, out
        return out

    def _distmax(self, i: int, speed: float) -> float:
        """Surface distance beyond which agent i's row cannot bind, in [m]."""
        u = self._u_max[i]
        delta = self._r[i] + self._infl[i]
        if self._sampled[i]:
            gamma = min(1.0, self._alpha_c[i] * self.dt)
            gap = barriers.sampled_brake_radius(0.0, speed, u, self._cap[i], gamma, self.dt,
                                                1.0)
            return float(min(self._infl[i] + gap + 0.1, self._sensing[i]))
        kappa_max = 1.0 / delta  # the closest point is never nearer than delta while safe
        rate = speed * (2.0 + speed * speed * kappa_max / u)
        reach = self._infl[i] + speed * speed / (2.0 * u) \
            + rate / self._alpha_c[i] + 0.1
        return float(min(reach, self._sensing[i]))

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
        dim = self.dim
        if len(self._k) == 0:
            return Nearby(np.zeros(0, dtype=np.int64), np.zeros((0, dim)), np.zeros(0))
        r = self._r[i]
        distmax = self._distmax(i, speed) if distmax is None else float(distmax)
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
            closest = self._fromto[3:3 + dim]
            rel = closest - p
            norm = _norm(rel)
            if norm > 1e-9 and D > 1e-9:
                p_hat = rel / norm
            else:  # centre on (or inside) the boundary: point away from the obstacle centre
                away = self._centre[c] - p
                p_hat = away / max(_norm(away), _EPS)
            ks.append(self._k[c])
            ps.append(p_hat * max(D, 1e-9))
            kappas.append(self._shapes[c].kappa(self._obs[c], p, D))
        return Nearby(np.asarray(ks, dtype=np.int64),
                      np.asarray(ps, dtype=float).reshape(-1, dim),
                      np.asarray(kappas, dtype=float))

    # ------------------------------------------------------------------------------

    def rows(self, data, idx: np.ndarray, p_i: np.ndarray, v_i: np.ndarray, a: np.ndarray,
             B: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]] | None:
        """Braking-CBF rows (hard) per controlled agent of a group (``None``: none).

        Args:
            data: MjData of the snapshot.
            idx: Scene indices of the agents (k,).
            p_i, v_i: Reference-point positions and velocities (k, d), in [m]
                and [m/s].
            a, B: Reference-point acceleration map (k, d), (k, d, nu).

        Returns:
            One ``(G (r, nu), h (r,))`` per agent (braking rows only while approaching),
            or ``None`` when the scene has no non-disc obstacle.
        """
        if len(self._k) == 0:
            return None
        nu = B.shape[-1]
        out = []
        self.last_min_h = np.full(len(idx), np.inf)
        for n, con in enumerate(self._query(data, idx, p_i, v_i)):
            if len(con.k) == 0:
                out.append((np.zeros((0, nu)), np.zeros(0)))
                continue
            i = int(idx[n])
            v = np.broadcast_to(-v_i[n], con.p.shape)
            delta = self._r[i] + self._infl[i]
            if self._sampled[i]:
                # The obstacle's supporting half-plane at the closest point
                # contains it (convex), so the point-obstacle bound of the row
                # holds for the obstacle too (docs/safety.md).
                h, G, b = barriers.sampled_brake_row(
                    con.p, v, a[n][None, :], np.broadcast_to(B[n], (len(con.k),) + B[n].shape),
                    delta, self._cap[i], self._alpha_c[i], self.dt)
                self.min_h = min(self.min_h, float(h.min()))
                self.last_min_h[n] = float(h.min())
                out.append((G, b))
                continue
            h, dh_dp, dh_dv, approaching = barriers.h_brake(con.p, v, delta, self._u_max[i],
                                                            con.kappa)
            Bs = np.broadcast_to(B[n], (len(h),) + B[n].shape)
            if self._stopping[i]:
                # The obstacle does not move: the stopping row, kept where it
                # depends on u (the agent moves), with the step guard below.
                h, G, b = barriers.stopping_row(con.p, np.broadcast_to(v_i[n], con.p.shape),
                                                np.zeros_like(con.p), a[n][None, :], Bs,
                                                delta, self._cap[i], 1.0, self._alpha_c[i],
                                                False)
                approaching = np.full(len(h), bool(np.any(v_i[n] != 0.0)))
            else:
                G, b = barriers.cbf_row(h, dh_dp, dh_dv, v, a[n][None, :], Bs,
                                        self._alpha_c[i])
            self.min_h = min(self.min_h, float(h.min()))
            self.last_min_h[n] = float(h.min())
            if self._guard[i]:
                Gs, bs = self._step_guard(i, con.p, h, v_i[n], a[n], B[n], delta)
                out.append((np.concatenate([G[approaching], Gs]),
                            np.concatenate([b[approaching], bs])))
            else:
                out.append((G[approaching], b[approaching]))
        return out

    def _step_guard(self, i: int, p: np.ndarray, h: np.ndarray, v: np.ndarray, a: np.ndarray,
                    B: np.ndarray, delta: float) -> tuple[np.ndarray, np.ndarray]:
        """Sampled-data guard rows ``h(t + dt) >= (1 - gamma) h(t)`` of the
        continuous barrier: :func:`mjcbf.barriers.sampled_brake_row` with the
        capacity ``u_max`` (see module doc); ``h`` is recomputed there."""
        Bs = np.broadcast_to(B, (len(p),) + B.shape)
        _, G, b = barriers.sampled_brake_row(p, np.broadcast_to(-v, p.shape), a[None, :], Bs,
                                             delta, self._u_max[i], self._alpha_c[i], self.dt)
        return G, b

    def soft_rows(self, data, idx: np.ndarray, p_i: np.ndarray, v_i: np.ndarray,
                  a: np.ndarray, B: np.ndarray
                  ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]] | None:
        """VO guidance rows (soft) and their slack weights per agent.

        The closest point of each nearby box/capsule acts as a disc of radius 0
        (see the module docstring); a row is given where a collision with the
        inflated agent disc is predicted within ``tcol_horizon``, with weight
        ``k_vo / T_col`` as for the pairwise VO rows.

        Returns:
            One ``(G (m, nu), h (m,), weights (m,))`` per agent, or ``None`` when the scene
            has no non-disc obstacle.
        """
        if len(self._k) == 0:
            return None
        nu = B.shape[-1]
        out = []
        for n, con in enumerate(self._query(data, idx, p_i, v_i)):
            i = int(idx[n])
            if len(con.k) == 0 or self._k_vo[i] <= 0:
                out.append((np.zeros((0, nu)), np.zeros(0), np.zeros(0)))
                continue
            v = np.broadcast_to(-v_i[n], con.p.shape)
            r = self._r[i] + self._infl[i]
            tcol = barriers.time_to_collision(con.p, v, r, 0.0)
            hv, dhv_dp, dhv_dv, valid = barriers.h_vo(con.p, v, r)
            G, b = barriers.cbf_row(hv, dhv_dp, dhv_dv, v, a[n][None, :],
                                    np.broadcast_to(B[n], (len(hv),) + B[n].shape),
                                    self._alpha_vo[i])
            m = valid & np.isfinite(tcol) & (tcol > 0) & (tcol <= self._horizon[i])
            out.append((G[m], b[m], self._k_vo[i] / tcol[m]))
        return out
