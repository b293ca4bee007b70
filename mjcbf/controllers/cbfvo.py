"""The CBF-VO controller (the paper's method) and its QP variants.

For each controlled agent ``i`` and every other object ``j`` (agents, passive
agents, static obstacles) from one snapshot of ``MjData``:

* **VO guidance row** (soft): ``dh_vo/dt + alpha_vo h_vo >= -lambda_j`` with
  slack weight ``k_vo / T_col``; only where a collision is predicted (finite
  time to collision within ``tcol_horizon``) and the inflated discs do not
  overlap. The paper prints ``>= lambda``; ``>= -lambda`` with
  ``lambda >= 0`` is what makes the row soft (reference notes, 7.2).
* **Braking CBF row** (hard): ``dh_c/dt + alpha_c h_c >= 0``, while
  approaching, with ``delta`` = the sum of inflated radii.
* **Input set** (hard): the regular polygon inscribed in ``|u| <= u_max``
  (vehicle-defined), and the speed limit on the next-step velocity.

Rows that no admissible input can violate are dropped (exact: a hard row that
holds on the whole input polygon never binds; a soft row that holds there
never gets a non-zero slack).

**Neighbour culling** (see ``docs/scale.md``). Candidate pairs come from a
k-d tree (:class:`scipy.spatial.cKDTree`) over all objects, or from a dense
distance matrix for small scenes, within a per-step query radius:

* Braking rows are never culled where they could matter. A pair can have a
  violable braking row only if
  ``d < delta + V^2 / (2 u_max) + V (1 + A / u_max) / alpha_c``
  (:func:`brake_radius`), with ``V`` the largest relative speed of the step
  and ``A`` the largest ``|a + B u|`` over the input set, so pairs beyond that
  are provably row-free and culling them changes nothing.
* VO rows are kept only for objects within ``params.sensing_radius``
  (centre distance). ``inf`` (the default) keeps every object, as the paper
  (``tcol_horizon = inf`` keeps every predicted conflict), so the VO term
  alone makes the pair count grow with N^2. Large scenes set a finite radius,
  e.g. :func:`default_sensing_radius` (10.1 m with the authors' parameters);
  this *truncates* the VO term: a VO row then needs both
  ``d <= sensing_radius`` and ``T_col <= tcol_horizon``. Unlike the core
  version, a finite sensing radius never culls a braking row that could be
  violated (safety first).

Barrier rows of all candidate pairs of a group are computed in one compiled
pass (:mod:`mjcbf.controllers.pair_rows`, the :mod:`mjcbf.barriers`
expressions in numba). An agent whose reference input ``u_ref`` satisfies all of its
rows gets ``u = u_ref`` without a solver call: with zero slacks the objective
is 0, its global minimum, so this is the QP's unique solution. Likewise, where
the minimiser of the objective with the slacks eliminated
(:func:`_soft_minimiser`) satisfies every hard row, it is the solution. The
others get one small QP each, solved with PIQP (solvers reused per problem
size).

**Discrete-time guard row** (hard, ``params.discrete_guard``, an addition to
the paper). The braking CBF is a continuous-time condition; with a
zero-order hold over ``dt`` a pair can end a step with ``h_c`` slightly below
zero. There the row's input coefficient ``(nu / u_max) p_hat`` vanishes with
the approach speed ``nu`` while ``alpha_c h_c < 0`` asks for a positive
``dh_c/dt``, so the QP becomes infeasible, and repeated relaxed fallbacks
let agents creep into each other (the ``cbf`` ablation touched at N = 2 and
4 without it). The guard keeps the next-step centre distance along ``p_hat``,
``p_hat . (p + dt v_next)`` with ``v_next = v - dt (a_i + B_i u_i)``
(semi-implicit Euler, as MuJoCo integrates), at least at
``delta_g = true sum of radii + guard_fraction * inflation margin``:

    c dt^2 p_hat' B_i u_i <= |p| + dt p_hat . v - delta_g - c dt^2 p_hat . a_i

``c = 2`` for a controlled neighbour (each of the two takes half; summing
both rows bounds the joint motion), ``c = 1`` for passive agents and
obstacles. Being linear in ``u`` it keeps the QP a QP; at ``delta_g`` below
the inflated ``delta`` it never binds while the braking row holds.

**Fallback** when PIQP does not report solved: the same QP with every
non-input row relaxed by a slack of weight ``hard_slack_weight`` (always
feasible: ``u = 0`` is admissible); if that fails too, maximum braking
(:meth:`~mjcbf.dynamics.base.Vehicle.brake`). Both are counted.
"""

from __future__ import annotations

import math

import numpy as np

from ..obstacles import StaticRows
from ..params import Params
from .. import qp
from ..qp import Rows, SolverPool, assemble
from ..world import World
from . import pair_rows
from .base import Controller

_ROW_TOL = 1e-6
_EMPTY = np.empty(0)
_DENSE_PAIRS = 40000
"""Use a dense (k, M) distance matrix up to this many agent-object pairs, a
k-d tree above (the tree's fixed cost is larger than the matrix's for small
scenes)."""


def brake_radius(delta: float, speed: float, accel: float, u_max: float,
                 alpha_c: float) -> float:
    """Centre distance beyond which no braking-CBF row can be violated, in [m].

    For an approaching pair (approach speed ``s <= speed``) the braking
    barrier ``h = d - delta - s^2 / (2 u_max)`` has
    ``dh/dt >= -s (1 + accel / u_max)`` for every admissible input, where
    ``accel`` bounds ``|a + B u|`` (the other object moves at constant
    velocity; the rotation of ``p_hat`` only helps). The row
    ``dh/dt + alpha_c h >= 0`` can therefore fail only if
    ``alpha_c h < s (1 + accel / u_max)``, i.e. below the returned distance.

    Args:
        delta: Largest sum of inflated radii, in [m].
        speed: Bound on the relative speed, in [m/s].
        accel: Bound on ``|a + B u|`` over the input set, in [m/s^2].
        u_max: Smallest braking deceleration of the agents, in [m/s^2].
        alpha_c: Smallest braking class-K gain, in [1/s].
    """
    return (delta + speed * speed / (2.0 * u_max)
            + speed * (1.0 + accel / u_max) / alpha_c)


def default_sensing_radius(params: Params, dt: float, radius_i: float,
                           radius_max: float) -> float:
    """Suggested sensing radius for large scenes, in [m].

    ``r_sense = r_i' + r_max' + (2 v_max)^2 / (2 u_max) + 2 v_max (2 / alpha_c + dt)``
    (primes: inflated radii): the distance within which two agents both at
    the speed limit, approaching head-on, can need a braking row now or after
    one more control step (:func:`brake_radius` with ``V = 2 v_max`` and
    ``|a + B u| <= u_max``, plus ``V dt``). With the authors' parameters
    (v_max 2 m/s, u_max 1 m/s^2, alpha_c 10/s, dt 0.05 s, r = 0.5 m) it is
    10.1 m.
    """
    infl = 1.0 + params.inflation
    speed = 2.0 * params.v_max
    return (brake_radius((radius_i + radius_max) * infl, speed, params.u_max, params.u_max,
                         params.alpha_c) + speed * dt)


def _support(G: np.ndarray, n: np.ndarray, verts: np.ndarray, uniform: bool) -> np.ndarray:
    """``max_v G_q . verts[n_q, v]`` (Q,): the largest value of each row over
    its agent's input polygon (vertices (k, nv, nu))."""
    if uniform:
        return np.max(G @ verts[0].T, axis=1)
    return np.max(np.matmul(verts[n], G[:, :, None])[:, :, 0], axis=1)


def _soft_minimiser(U_ref: np.ndarray, k_u: np.ndarray, G: np.ndarray, h: np.ndarray,
                    w: np.ndarray, owner: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unconstrained minimiser of each agent's QP objective with slacks eliminated.

    With ``lambda_j = max(0, G_j u - h_j)`` the objective is
    ``f(u) = k_u |u - u_ref|^2 + sum_j w_j max(0, G_j u - h_j)^2``, convex and
    C1. For an active set ``S`` its stationary point solves
    ``(k_u I + sum_S w_j G_j G_j^T) u = k_u u_ref + sum_S w_j h_j G_j``; the set
    is updated from the residuals until it is consistent (``G_j u >= h_j`` on
    ``S``, ``<=`` off it), where ``grad f(u) = 0``: ``u`` is the global
    minimiser of ``f``. If it also satisfies every hard row it is the QP's
    unique solution (exact up to round-off).

    Args:
        U_ref: (k, nu). k_u: (k,). G: soft rows (Q, nu). h, w: (Q,).
        owner: Agent of each row (Q,), sorted.

    Returns:
        ``(U, ok)``: (k, nu) and a mask (k,) of agents whose active set is
        consistent (after at most 4 updates).
    """
    k, nu = U_ref.shape
    if nu == 2:
        return pair_rows.soft_minimiser_2d(U_ref, k_u, G, h, w, owner, 4)
    res = np.einsum("qj,qj->q", G, U_ref[owner]) - h
    active = res > 0.0
    outer = G[:, :, None] * G[:, None, :]
    H0 = k_u[:, None, None] * np.eye(nu)
    b0 = k_u[:, None] * U_ref
    U = U_ref
    for _ in range(4):
        ws = np.where(active, w, 0.0)
        H = H0.copy()
        np.add.at(H, owner, ws[:, None, None] * outer)
        b = b0.copy()
        np.add.at(b, owner, (ws * h)[:, None] * G)
        U = np.linalg.solve(H, b[:, :, None])[:, :, 0]
        res = np.einsum("qj,qj->q", G, U[owner]) - h
        # Consistency is judged against the set U was computed with (not the
        # updated one, which would pass trivially after the last iteration).
        ok = np.ones(k, dtype=bool)
        ok[owner[(active & (res < 0.0)) | (~active & (res > 0.0))]] = False
        new = res > 0.0
        if np.array_equal(new, active):
            break
        active = new
    return U, ok


class CbfVoController(Controller):
    """CBF-VO and its ablations.

    Args:
        world: The compiled scene.
        use_vo: Include the VO guidance rows.
        vo_hard: Make the VO rows hard (hVO): no slack.
        use_brake: Include the braking CBF rows.
        stop_on_infeasible: End the run (``stats.infeasible_stop``) when an
            exact QP is infeasible, instead of falling back (hVO as the paper).

    Attributes:
        closed_form_solves: Exact QPs answered in closed form without PIQP
            (``u = u_ref``, or the slack-eliminated minimiser; not in
            ``stats.qp_solves``, which counts PIQP's exact solves, so
            ``qp_solves + closed_form_solves`` = controlled agent-steps).
        pairs_considered: Candidate agent-object pairs over the run (culling).
    """

    name = "cbfvo"

    def __init__(self, world: World, *, use_vo: bool = True, vo_hard: bool = False,
                 use_brake: bool = True, stop_on_infeasible: bool = False):
        super().__init__(world)
        self.use_vo = use_vo
        self.vo_hard = vo_hard
        self.use_brake = use_brake
        self.stop_on_infeasible = stop_on_infeasible
        self.dt = world.scene.timestep
        self.pool = SolverPool()
        self.stats.setup_seconds += pair_rows.warm_up() + qp.warm_up()
        n = world.n
        infl = np.array([1.0 + p.inflation for p in world.params])
        obstacles = world.scene.obstacles
        # Disc-like static obstacles enter the pairwise arrays as objects with
        # zero velocity; the others get their rows from StaticRows.
        self.static = StaticRows(world)
        disc = self.static.as_disc
        self.obs_pos = np.array([o.position for o in obstacles], dtype=float).reshape(-1, 2)[disc]
        obs_r = self.static.disc_radius[disc]
        base_infl = world.params[0].inflation if n else 0.0
        self.R = np.concatenate([world.radius * infl, obs_r * (1.0 + base_infl)])
        # Guard distance per object: true radius + guard_fraction of its margin.
        gf = np.array([q.guard_fraction for q in world.params])
        true_r = np.concatenate([world.radius, obs_r])
        self.R_guard = true_r + np.concatenate([gf, np.full(len(obs_r), gf.min(initial=0.5))]) \
            * (self.R - true_r)
        # c = 2 for controlled neighbours (reciprocal halves), 1 otherwise.
        self.guard_share = np.concatenate([np.where(world.passive, 1.0, 2.0),
                                           np.ones(len(obs_r))])
        self.use_guard = np.array([q.discrete_guard for q in world.params])
        self.M = n + int(disc.sum())
        p = world.params
        self.alpha_vo = np.array([q.alpha_vo for q in p])
        self.alpha_c = np.array([q.alpha_c for q in p])
        self.k_u = np.array([q.k_u for q in p])
        self.k_vo = np.array([q.k_vo for q in p])
        self.u_max = np.array([q.u_max for q in p])
        self.t_overlap = np.array([q.t_overlap for q in p])
        self.horizon = np.array([q.tcol_horizon for q in p])
        self.slack_w = np.array([q.hard_slack_weight for q in p])
        # VO rows only for objects within the sensing radius (inf: all, the
        # paper); braking rows are culled by brake_radius() alone.
        self.sensing = np.array([q.sensing_radius for q in p])
        self.goal = world.goal
        self._soft_static = getattr(self.static, "soft_rows", None)
        self.closed_form_solves = 0
        self.use_closed_form = True  # False: PIQP for every agent (tests compare both)
        self.pairs_considered = 0
        self._tree_step = None
        self._all_pairs: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

    # ------------------------------------------------------------------------------

    def compute(self, data) -> list[np.ndarray]:
        world = self.world
        self._data = data
        states, P, V = world.read(data)
        allP = np.concatenate([P, self.obs_pos], axis=0)
        allV = np.concatenate([V, np.zeros_like(self.obs_pos)], axis=0)
        self._tree_step = None
        self._speed_max = float(np.sqrt(np.max(np.einsum("mi,mi->m", allV, allV))))
        commands = []
        step_min_h = np.inf
        for g, X_all, rows in zip(world.groups, states, self._ctrl_rows):
            if len(rows) == 0:
                commands.append(np.zeros((0, g.vehicle.nu)))
                continue
            U, hmin = self._group(g.vehicle, X_all, rows, g.index, allP, allV)
            step_min_h = min(step_min_h, hmin)
            commands.append(U)
        st = self.stats
        st.min_h_c = min(st.min_h_c, step_min_h)
        if step_min_h < 0:
            st.negative_h_c_steps += 1
        return commands

    # -- candidate pairs ---------------------------------------------------------

    def _query_radius(self, idx, v_i, a, B, verts) -> float:
        """Radius within which an object can give agent rows (see module doc)."""
        r_vo = float(self.sensing[idx].max()) if self.use_vo else 0.0
        if not self.use_brake or not math.isfinite(r_vo):
            return r_vo  # (inf: every pair is a candidate anyway)
        if verts is None:
            return math.inf  # no bound on |a + B u|: keep every pair
        speed = float(np.sqrt(np.max(np.einsum("ki,ki->k", v_i, v_i)))) + self._speed_max
        acc = a[:, None, :] + np.matmul(verts, np.swapaxes(B, 1, 2))    # (k, nv, 2)
        accel = float(np.sqrt(np.max(np.sum(acc * acc, axis=2))))
        delta = float(self.R[idx].max() + self.R.max())
        r_c = brake_radius(delta, speed, accel, float(self.u_max[idx].min()),
                           float(self.alpha_c[idx].min()))
        # A small margin covers the row tolerance of the support test.
        return max(r_vo, 1.01 * r_c + 1e-3)

    def _pairs(self, idx, p_i, allP, radius):
        """Candidate pairs ``(n, j)`` (local agent, object), sorted by n then j,
        with centre distance <= ``radius``, and that distance (``None`` for an
        infinite radius: then every pair, cached per group)."""
        k, M = len(idx), self.M
        if not math.isfinite(radius):
            # Every pair: no distances needed (the VO sensing test is void too).
            key = idx.tobytes()
            if key not in self._all_pairs:
                near = np.ones((k, M), dtype=bool)
                near[np.arange(k), idx] = False
                self._all_pairs[key] = np.nonzero(near)
            n, j = self._all_pairs[key]
            return n, j, None
        if k * M <= _DENSE_PAIRS:
            d = allP[None, :, :] - p_i[:, None, :]
            dist = np.sqrt(np.einsum("kmi,kmi->km", d, d))
            near = dist <= radius
            near[np.arange(k), idx] = False
            n, j = np.nonzero(near)
            return n, j, dist[n, j]
        if self._tree_step is None or self._tree_step[0] < radius:
            from scipy.spatial import cKDTree

            tree = cKDTree(allP)
            ab = tree.query_pairs(radius, output_type="ndarray")
            self._tree_step = (radius, np.concatenate([ab[:, 0], ab[:, 1]]),
                               np.concatenate([ab[:, 1], ab[:, 0]]))
        _, src, dst = self._tree_step
        local = np.full(M, -1, dtype=np.int64)
        local[idx] = np.arange(k)
        n = local[src]
        keep = n >= 0
        n, j = n[keep], dst[keep]
        d = allP[j] - p_i[n]
        dist = np.sqrt(np.einsum("pi,pi->p", d, d))
        keep = dist <= radius
        n, j, dist = n[keep], j[keep], dist[keep]
        order = np.lexsort((j, n))
        return n[order], j[order], dist[order]

    def _guard_rows(self, pos, vel, aa, BB, j, i, dt):
        """Discrete-time guard rows ``G u <= b`` of pairs (Q,) and their mask."""
        d = np.sqrt(np.einsum("qi,qi->q", pos, pos))
        p_hat = pos / np.maximum(d, 1e-12)[:, None]
        c = self.guard_share[j] * dt * dt
        G = c[:, None] * np.einsum("qi,qij->qj", p_hat, BB)
        b = (d + dt * np.einsum("qi,qi->q", p_hat, vel) - (self.R_guard[j] + self.R_guard[i])
             - c * np.einsum("qi,qi->q", p_hat, aa))
        return G, b, self.use_guard[i] & (d > 1e-12)

    # -- one vehicle group -----------------------------------------------------------

    def _group(self, veh, X_all, rows, gidx, allP, allV):
        # Vehicle methods always see the whole group (passive agents included),
        # then the controlled rows are selected.
        idx = gidx[rows]
        k = len(idx)
        nu = veh.nu
        dt = self.dt
        p_i, v_i, a, B = (q[rows] for q in veh.point_dynamics(X_all))
        G_in, h_in, G_spd, h_spd = (q[rows] for q in veh.input_rows(X_all, dt))
        verts = veh.input_vertices(X_all)
        verts = None if verts is None else verts[rows]
        U_ref = veh.reference(X_all, self.goal[gidx], dt)[rows]

        n_, j_, dist = self._pairs(idx, p_i, allP, self._query_radius(idx, v_i, a, B, verts))
        self.pairs_considered += len(n_)
        # Same input polygon for every agent (the usual case).
        uniform = verts is not None and (k == 1 or bool(np.all(verts == verts[:1])))
        # Braking, guard and VO rows of every candidate pair, with the agents
        # whose u_ref violates one (see mjcbf.controllers.pair_rows).
        c_ = np.ascontiguousarray
        use_vo = self.use_vo and bool(self.k_vo[idx].max() > 0 or self.vo_hard)
        hmin, Gc, bc, nc, Gv, bv, nv, wv, bad, soft_bad = pair_rows.group_rows(
            c_(n_), c_(j_), idx, allP, allV, c_(p_i), c_(v_i), c_(a), c_(B), c_(U_ref),
            self.R, self.R_guard, self.guard_share, self.use_guard, self.u_max[idx],
            self.alpha_c[idx], self.alpha_vo[idx], self.horizon[idx], self.sensing[idx],
            self.k_vo[idx], _EMPTY if dist is None else c_(dist),
            np.empty((k, 0, nu)) if verts is None else c_(verts), uniform,
            self.use_brake, bool(self.use_guard[idx].any()), use_vo, dt, _ROW_TOL)
        static_rows = self.static.rows(self._data, idx, p_i, v_i, a, B) \
            if self.use_brake else None
        static_soft = self._soft_static(self._data, idx, p_i, v_i, a, B) \
            if self.use_vo and self._soft_static is not None else None
        G_in, h_in, G_spd, h_spd = c_(G_in), c_(h_in), c_(G_spd), c_(h_spd)
        if verts is not None:
            spd_keep = pair_rows.polygon_keep(G_spd, h_spd, c_(verts), _ROW_TOL)
        else:
            spd_keep = np.ones(h_spd.shape, dtype=bool)
        in_keep = np.ones(h_in.shape, dtype=bool)
        bad |= pair_rows.violates(G_spd, h_spd, spd_keep, U_ref)
        bad |= pair_rows.violates(G_in, h_in, in_keep, U_ref)
        U = U_ref.copy()
        # Tried only where u_ref violates nothing but soft rows (a point that
        # moves away from u_ref rarely repairs a hard row it violates).
        try_soft = soft_bad & ~bad
        bad |= soft_bad
        if self.use_closed_form and not self.vo_hard and static_rows is None \
                and static_soft is None and try_soft.any():
            # Second exact shortcut: the minimiser of the objective with the
            # slacks eliminated, where it satisfies every hard row.
            U_s, ok = _soft_minimiser(U_ref, self.k_u[idx], Gv, bv, wv, nv)
            ok &= try_soft & ~pair_rows.violates(G_in, h_in, in_keep, U_s)
            ok &= ~pair_rows.violates(G_spd, h_spd, spd_keep, U_s)
            ok &= ~pair_rows.rows_violated(nc, Gc, bc, U_s, k)
            U[ok] = U_s[ok]
            bad &= ~ok
        # Row ranges of each agent in the pair-sorted row arrays (Python ints:
        # the loop below indexes them per agent).
        oc = np.searchsorted(nc, np.arange(k + 1)).tolist()
        ov = np.searchsorted(nv, np.arange(k + 1)).tolist()
        k_u = self.k_u[idx].tolist()
        E2, E1 = np.zeros((0, nu)), np.zeros(0)

        st = self.stats
        fast = k
        # Without static rows only the agents flagged above need a solve.
        todo = range(k) if static_rows is not None or static_soft is not None \
            else np.nonzero(bad | (not self.use_closed_form))[0].tolist()
        for n in todo:
            sr = static_rows[n] if static_rows is not None else None
            ss = static_soft[n] if static_soft is not None else None
            if self.use_closed_form and not bad[n] \
                    and (sr is None or sr.violation(U_ref[n]) <= 0.0) \
                    and (ss is None or ss[0].violation(U_ref[n]) <= 0.0):
                continue  # u_ref satisfies every row: it is the QP's solution
            fast -= 1
            i = idx[n]
            c0, c1, v0, v1 = oc[n], oc[n + 1], ov[n], ov[n + 1]
            sr_G, sr_h = (c_(sr.G), c_(sr.h)) if sr is not None and len(sr) else (E2, E1)
            ss_G, ss_h, ss_w = (c_(ss[0].G), c_(ss[0].h), c_(ss[1])) \
                if ss is not None and len(ss[0]) else (E2, E1, E1)
            # Soft rows: VO, static soft; hard rows: braking/guard, static, (VO if
            # hard), kept speed rows, input rows (pair_rows.agent_problem).
            P, c, G, h = pair_rows.agent_problem(
                U_ref[n], k_u[n], Gv, bv, wv, v0, v1, ss_G, ss_h, ss_w, Gc, bc, c0, c1,
                sr_G, sr_h, G_spd[n], h_spd[n], spd_keep[n], G_in[n], h_in[n], self.vo_hard)
            m = 0 if self.vo_hard else v1 - v0 + len(ss_h)
            prob = qp.Problem(P, c, G, h, *qp.variable_bounds(nu, m), nu)
            sol = self.pool.solve(prob)
            st.qp_solves += 1
            st.solve_seconds.append(sol.seconds)
            if sol.ok:
                u = sol.x[:nu]
            else:
                st.qp_failures += 1
                if self.stop_on_infeasible:
                    st.infeasible_stop = True
                # Every row but the input set is relaxable (VO rows too, if hard).
                keep = spd_keep[n]
                vo = Rows.stack(Rows(Gv[v0:v1], bv[v0:v1]), Rows(ss_G, ss_h))
                relax = Rows.stack(Rows(Gc[c0:c1], bc[c0:c1]), Rows(sr_G, sr_h),
                                   vo if self.vo_hard else Rows.empty(nu),
                                   Rows(G_spd[n][keep], h_spd[n][keep]))
                soft, w_soft = (Rows.empty(nu), E1) if self.vo_hard \
                    else (vo, np.concatenate([wv[v0:v1], ss_w]))
                u = self._fallback(veh, X_all, rows[n], U_ref[n], i, soft, w_soft, relax,
                                   Rows(G_in[n], h_in[n]))
            U[n] = u
        self.closed_form_solves += fast
        # Hard-row check of the applied inputs (braking rows, pairwise and
        # static): violation > tol * (1 + max |h|) over the agent's rows.
        viol, hmax = pair_rows.hard_violation(nc, Gc, bc, U, k)
        if static_rows is not None:
            for n, sr in enumerate(static_rows):
                if len(sr):
                    viol[n] = max(viol[n], sr.violation(U[n]))
                    hmax[n] = max(hmax[n], float(np.max(np.abs(sr.h))))
        st.hard_row_violations += int(np.count_nonzero(viol > _ROW_TOL * (1.0 + hmax)))
        return U, hmin

    def _fallback(self, veh, X_all, row, u_ref, i, soft, weights, relaxable, inputs):
        """Relaxed QP (all rows but the input set get a heavy slack), then brake."""
        nu = veh.nu
        w = np.concatenate([weights, np.full(len(relaxable), self.slack_w[i])])
        prob = assemble(u_ref, self.k_u[i], Rows.stack(soft, relaxable), w, inputs)
        sol = self.pool.solve(prob)
        if sol.ok:
            self.stats.fallback_relaxed += 1
            return sol.x[:nu]
        self.stats.fallback_brake += 1
        return veh.brake(X_all)[row]
