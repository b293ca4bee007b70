"""The CBF-VO controller (the paper's method) and its QP variants.

For each controlled agent ``i`` and every other object ``j`` (agents, passive
agents, disc obstacles, closest points of boxes and capsules) from one
snapshot of ``MjData``, the agent's QP (``docs/method.md``, ``docs/safety.md``):

* **VO guidance rows** (soft, slack weight ``k_vo / T_col``) where a collision
  is predicted and the inflated radii do not overlap;
* **braking rows** (hard): the sampled-data row of the double integrators
  (exact for one zero-order-hold step; split evenly or as :mod:`.pinning`
  says), the paper's continuous row with the guard row (cars), the stopping
  row, the bicycle's sampled-data row, or the disc-car pairs' shared barrier
  (:mod:`.barrier`);
* **input set and speed limit** (hard): the vehicle's polygon rows.

Rows that no admissible input can violate are dropped. Candidate pairs:
:mod:`.neighbours`; boxes and capsules: :mod:`.static`; rows of all pairs of
a group in one compiled pass: :mod:`mjcbf.qp.pair_kernel`; exact shortcuts:
:mod:`mjcbf.qp.shortcuts`; the rest get one small QP each (PIQP, or the
compiled exact solver with ``params.qp_solver = "exact"``). When no solution
exists the failure is counted and :mod:`.fallback` acts.
"""

from __future__ import annotations

import numpy as np

from ... import qp
from ...errors import ParameterError
from ...qp import exact, exact3, pair_kernel, projection, shortcuts, static_kernel
from ...qp.problem import agent_arrays
from ...qp.rows import RowBlock, keep_rows
from ...world import World
from ..base import Controller
from .config import CBFVO, CbfVoConfig
from .barrier import (BicycleRows, MixedRows, barrier_of_groups, extra_radius, shared_pairs,
                      split_by_group)
from .fallback import fail
from . import fused, joint, kernel, pinning, whole
from .neighbours import Neighbours
from .static import StaticRows
from .step import GroupInputs, GroupStep, plain

ROW_TOL = 1e-6
"""Tolerance of the "can bind" tests and of the hard-row audit (relative to ``1 + max |h|``)."""
_EMPTY = np.empty(0)
_EMPTY2 = np.empty((0, 2))
_EMPTY_I = np.empty(0, dtype=np.int64)


class CbfVoController(Controller):
    """CBF-VO and its variants.

    Args:
        world: The compiled scene.
        config: Which rows to build (:mod:`.config`: ``CBFVO``, ``HVO``, ``CBF``).

    Attributes:
        closed_form_solves: Exact QPs answered without PIQP (``u = u_ref`` or
            the slack-eliminated minimiser; ``stats.qp_solves`` counts PIQP's
            exact solves, so the two add up to the controlled agent-steps).
        pairs_considered: Candidate agent-object pairs over the run (culling).
        last: One :class:`GroupStep` per vehicle group of the last step.
    """

    name = "cbfvo"
    dims = (2, 3)
    ROW_TOL = ROW_TOL
    use_fused = True
    """Groups that allow it take the compiled step of :mod:`.fused` (same results)."""
    use_whole = True
    """Worlds that allow it take the compiled whole step of :mod:`.whole` (same results)."""

    def __init__(self, world: World, config: CbfVoConfig = CBFVO):
        super().__init__(world)
        self.config = config
        self.dt = world.scene.timestep
        self.pool = qp.SolverPool()
        self.stats.setup_seconds += qp.warm_up(tuple({g.vehicle.nu for g in world.groups}))
        n = world.n
        p = world.params
        infl = 1.0 + world.param_array("inflation")
        obstacles = world.scene.obstacles
        self.static = StaticRows(world)
        disc = self.static.as_disc
        self.obs_pos = np.array([o.position for o in obstacles],
                                dtype=float).reshape(-1, world.dim)[disc]
        obs_r = self.static.disc_radius[disc]
        base_infl = p[0].inflation if n else 0.0
        self.R = np.concatenate([world.radius * infl, obs_r * (1.0 + base_infl)])
        # Guard distance per object: true radius + guard_fraction of its margin.
        gf = world.param_array("guard_fraction").copy()
        true_r = np.concatenate([world.radius, obs_r])
        self.R_guard = true_r + np.concatenate([gf, np.full(len(obs_r), gf.min(initial=0.5))]) \
            * (self.R - true_r)
        # c = 2 for controlled neighbours (reciprocal halves), 1 otherwise.
        self.guard_share = np.concatenate([np.where(world.passive, 1.0, 2.0),
                                           np.ones(len(obs_r))])
        self.use_guard = world.param_array("discrete_guard").copy()
        self.M = n + int(disc.sum())
        self.alpha_vo = world.param_array("alpha_vo").copy()
        self.alpha_c = world.param_array("alpha_c").copy()
        self.k_u = world.param_array("k_u").copy()
        self.k_vo = world.param_array("k_vo").copy()
        self.u_max = world.param_array("u_max").copy()
        self.horizon = world.param_array("tcol_horizon").copy()
        self.slack_w = world.param_array("hard_slack_weight").copy()
        self.sensing = world.param_array("sensing_radius").copy()
        self.goal = world.goal
        solvers = {q.qp_solver for q in p}
        if len(solvers) > 1:
            raise ParameterError(f"params.qp_solver: one solver per scene, got {sorted(solvers)}")
        self.exact = solvers == {"exact"}
        if self.exact:   # (the joint QP's exact solver)
            self.stats.setup_seconds += projection.warm_up()
        self.joint = any(q.joint_conflicts for q in p)
        self._failed: list[int] = []   # (local indices of this group's failed QPs)
        self.modes, cap = barrier_of_groups(world)
        # Braking capacity per object: the input polygon's (sampled); else inf.
        self.cap = np.concatenate([cap, np.full(len(obs_r), np.inf)])
        self.neighbours = Neighbours(self.R, self.u_max, self.alpha_c, self.sensing,
                                     config.use_vo, config.use_brake, cap, self.dt)
        mode = np.array(["continuous"] * n, dtype=object)
        for g, m in zip(world.groups, self.modes):
            mode[g.index] = m
        self.static.set_capacity(cap, mode == "sampled", mode == "stopping", mode == "bicycle")
        shared = shared_pairs(world, self.modes)   # (disc-car pairs of one barrier)
        self.bike = BicycleRows(world, self.modes, self.M, shared) if "bicycle" in self.modes \
            else None
        self.mixed = MixedRows(world, self.modes, shared, self.cap) if shared.any() else None
        self.group_objects = split_by_group(world, self.modes, self.guard_share, self.cap, shared)
        self.pin_range = world.param_array("pin_range").copy()
        self.pin_share = world.param_array("pin_share").copy()
        # Uneven split (sampled groups only): objects that do not brake, share 1 in a
        # sampled group's view (passive agents, agents with another row, disc obstacles).
        share_s = next((o[0] for o, m in zip(self.group_objects, self.modes) if m == "sampled"),
                       self.guard_share)
        self._nonbraking = np.nonzero(share_s == 1.0)[0]
        self.pinning = bool(np.any(self.pin_range[world.controlled] > 0)) and \
            "sampled" in self.modes and (len(self._nonbraking) > 0 or self.static.active)
        self.closed_form_solves = 0
        self.pairs_considered = 0
        self._last_steps: list = []    # GroupStep, or a callable making one (see last)
        self._plans = fused.plans(self)
        self.stats.setup_seconds += kernel.warm_up() if self.use_fused and any(self._plans) else 0.0
        # P, V are World.snapshot's copies of each group's point_dynamics (unless observation
        # filters change them, or a subclass observes otherwise: the safety filter's states).
        self.snapshot_points = type(self).observe is Controller.observe
        self._args = fused.Args()
        self._accel: dict = {}
        # The step's top speed matters only to finite query radii.
        self._need_speed = not all(len(r) == 0 or fused.always_infinite(self, g.index[r])
                                   for g, r in zip(world.groups, self._ctrl_rows))
        self._whole = whole.plan(self) if self.use_whole else None
        self._ctrl_written = False     # (the whole step's kernel wrote this step's ctrl)
        self._whole_preset = None      # (whole.preset: a stretch's kernel result for a step)
        self.stats.setup_seconds += whole.warm_up(self, self._whole) if self._whole else 0.0

    @property
    def last(self) -> list[GroupStep]:
        """The rows and answers of each group with controlled agents at the
        last step (diagnostics), in group order. The fused step records what
        makes its entry and the entry is made when first read: most steps
        are never read from Python."""
        steps = self._last_steps
        for t, entry in enumerate(steps):
            if not isinstance(entry, GroupStep):
                steps[t] = entry()
        return steps

    def compute(self, data) -> list[np.ndarray]:
        if whole.applies(self):
            return whole.step(self, data)
        world = self.world
        states, P, V = self.observe(data)
        if len(self.obs_pos) or not plain(P) or not plain(V):
            allP = np.concatenate([P, self.obs_pos], axis=0)
            allV = np.concatenate([V, np.zeros_like(self.obs_pos)], axis=0)
        else:
            allP, allV = P, V     # (no disc obstacles: the same values, no copy)
        self._PV = (allP, allV)
        if self._need_speed:
            self.neighbours.start_step(allV)
        # Every group's point dynamics and static rows first: the pins of
        # the uneven split need every agent's barriers against obstacles.
        prep = [self._prepare(gi, g.vehicle, X_all, rows, g.index) if len(rows) else None
                for gi, (g, X_all, rows) in enumerate(zip(world.groups, states,
                                                            self._ctrl_rows))]
        pin = pinning.object_pins(self, prep, allP, allV) if self.pinning else _EMPTY
        commands = []
        self._last_steps = []
        step_min_h = np.inf
        for gi, (g, X_all, rows) in enumerate(zip(world.groups, states, self._ctrl_rows)):
            if len(rows) == 0:
                commands.append(np.zeros((0, g.vehicle.nu)))
                continue
            self._failed = []
            U, hmin = self._group(gi, g.vehicle, X_all, rows, prep[gi], allP, allV, pin)
            step_min_h = min(step_min_h, hmin)
            commands.append(U)
        st = self.stats
        st.min_h_c = min(st.min_h_c, step_min_h)
        if step_min_h < 0:
            st.negative_h_c_steps += 1
        return commands

    def _write(self, data, commands: list[np.ndarray]) -> None:
        if not self._ctrl_written:   # (else the whole step's kernel wrote it, this step)
            super()._write(data, commands)
        self._ctrl_written = False

    # -- rows ------------------------------------------------------------------------

    def _prepare(self, gi, veh, X_all, rows, gidx) -> GroupInputs:
        # Vehicle methods always see the whole group (passive agents included),
        # then the controlled rows are selected.
        plan = self._plans[gi] if self.use_fused else None
        if plan is not None:
            return fused.prepare(self, gi, veh, X_all, plan)
        idx = gidx[rows]
        dt = self.dt
        p_i, v_i, a, B = (q[rows] for q in veh.point_dynamics(X_all))
        verts = veh.input_vertices(X_all)
        U_ref = self.reference(gi, X_all, self.goal[gidx], dt)[rows]
        static = self.static.closest(idx, p_i, v_i) if self.static.active else None
        static_h = self.static.barrier_min(static, idx, v_i) if self.pinning \
            and static is not None and self.config.use_brake else np.full(len(idx), np.inf)
        return GroupInputs(idx, p_i, v_i, a, B, None if verts is None else verts[rows], U_ref,
                           static, static_h)

    def _group(self, gi, veh, X_all, rows, pr, allP, allV, pin):
        plan = self._plans[gi] if self.use_fused else None
        if plan is not None:
            return fused.group_step(self, gi, veh, X_all, pr, plan, allP, allV, pin)
        cfg = self.config
        idx, p_i, v_i, a, B, verts, U_ref, static = pr[:8]
        k = len(idx)
        nu = veh.nu
        dt = self.dt
        rows_all = veh.input_rows(X_all, dt)
        G_in, h_in, G_spd, h_spd = (q[rows] for q in rows_all)
        nb = self.neighbours
        sampled = self.modes[gi] == "sampled"
        stopping = self.modes[gi] == "stopping"
        bike = self.modes[gi] == "bicycle" and cfg.use_brake  # (rows: self.bike.rows)
        radius = nb.query_radius(idx, v_i, a, B, verts, self.modes[gi])
        radius = extra_radius(self, gi, idx, radius, bike)
        n_, j_, dist = nb.pairs(idx, p_i, allP, radius)
        self.pairs_considered += len(n_)
        c_ = np.ascontiguousarray
        share, cap = self.group_objects[gi]
        objs = (allP, allV, self.R, self.R_guard, share, cap)
        dist, kappa = _EMPTY if dist is None else c_(dist), _EMPTY
        if static is not None:
            # Closest points of boxes and capsules: one more object each.
            n_, j_, kappa, dist, *objs = static_kernel.merge(
                c_(n_), c_(j_), dist, static.n, static.p, static.kappa, c_(p_i), *objs)
        P_o, V_o, R_o, Rg_o, share_o, cap_o = objs
        # Same input polygon for every agent (the usual case).
        best, uniform = (None, False) if verts is None else self._args.polygon(
            gi, rows, rows_all.G_spd, veh.input_vertices(X_all))
        use_vo = cfg.use_vo and bool(self.k_vo[idx].max() > 0 or cfg.vo_hard)
        hmin, Gc, bc, nc, sc, Gv, bv, nv, wv, bad, soft_bad, hmin_a, jc = pair_kernel.group_rows(
            c_(n_), c_(j_), kappa, idx, P_o, V_o, c_(p_i), c_(v_i), c_(a), c_(B),
            c_(U_ref), R_o, Rg_o, share_o, self.use_guard, self.u_max[idx],
            self.alpha_c[idx], self.alpha_vo[idx], self.horizon[idx], self.sensing[idx],
            self.k_vo[idx], dist, np.empty((k, 0, nu)) if verts is None else c_(verts),
            uniform, cfg.use_brake and not bike,
            bool(self.use_guard[idx].any()) and not (sampled or bike), use_vo,
            dt, ROW_TOL, sampled, cap_o, cfg.vo_all_pairs, stopping, pin)
        if bike:
            hmin, Gc, bc, nc, sc, bad_b, hmin_a = self.bike.rows(
                veh, X_all[rows], rows, idx, (c_(n_), c_(j_), kappa),
                (P_o, V_o, R_o, share_o, cap_o), p_i, U_ref, self.cap[idx], ROW_TOL)
            bad = bad | bad_b
            jc = _EMPTY_I   # (the bicycle's rows: no joint resolution)
        if self.mixed is not None and gi in self.mixed.groups and cfg.use_brake:
            hmin, Gc, bc, nc, sc, bad, hmin_a, jc = self.mixed.merge(
                c_(n_), c_(j_), idx, (P_o, V_o, R_o, share_o, cap_o), p_i, v_i, a, B, verts,
                uniform, U_ref, ROW_TOL, (hmin, Gc, bc, nc, sc, bad, hmin_a, jc))
        self._hmin_a = hmin_a
        hard = RowBlock(Gc, bc, nc, k, sc, jc)
        soft = RowBlock(Gv, bv, nv, k, wv)
        G_spd, h_spd = c_(G_spd), c_(h_spd)
        spd_keep = None if verts is None else keep_rows(best, h_spd, ROW_TOL)
        speed = RowBlock.per_agent(G_spd, h_spd, spd_keep)
        inputs = RowBlock.per_agent(c_(G_in), c_(h_in))
        U, answer = self._shortcuts(U_ref, idx, bad, soft_bad, hard, soft, speed, inputs)
        if self.exact and veh.nu in (2, 3) and (answer < 0).any():
            self._exact(veh, X_all, rows, idx, U_ref, U, answer, hard, soft, speed, inputs)
        self._solve_rest(veh, X_all, rows, idx, U_ref, U, answer, hard, soft, speed, inputs)
        self.closed_form_solves += int(np.count_nonzero(answer <= 1))
        joint_set = joint.resolve_group(self, gi, veh, X_all, rows, idx, U, answer, hard, speed,
                                        inputs)
        self.stats.hard_row_violations += hard.violators(U, ROW_TOL, joint_set)   # (the audit)
        self._last_steps.append(GroupStep(idx, U_ref, U, soft, hard, speed, inputs, answer))
        return U, hmin

    # -- answers ---------------------------------------------------------------------

    def _shortcuts(self, U_ref, idx, bad, soft_bad, hard, soft, speed, inputs):
        """Inputs of the agents an exact shortcut answers; ``answer`` (k,) is -1
        for the others (see :class:`GroupStep`)."""
        bad = bad | speed.violated(U_ref) | inputs.violated(U_ref)
        U = U_ref.copy()
        answer = np.zeros(len(idx), dtype=np.int64)
        # Tried only where u_ref violates nothing but soft rows (a point that
        # moves away from u_ref rarely repairs a hard row it violates).
        try_soft = soft_bad & ~bad
        bad = bad | soft_bad
        if not self.config.vo_hard and U_ref.shape[1] in (2, 3) and try_soft.any():
            U_s, ok = shortcuts.soft_minimiser(U_ref, self.k_u[idx], soft.G, soft.h, soft.w,
                                               soft.owner, 4)
            ok &= try_soft & ~inputs.violated(U_s)
            ok &= ~speed.violated(U_s)
            ok &= ~hard.violated(U_s)
            U[ok] = U_s[ok]
            answer[ok] = 1
            bad &= ~ok
        answer[bad] = -1
        return U, answer

    def _solve_rest(self, veh, X_all, rows, idx, U_ref, U, answer, hard, soft, speed, inputs):
        """PIQP (then the fallback if it fails) for every agent ``answer``
        (k,) leaves at -1; ``U`` and ``answer`` are updated in place."""
        todo = (answer < 0).nonzero()[0].tolist()
        if not todo:
            return
        # Row offsets of the four blocks, looked up once for every solve.
        offs = (soft._offsets(), hard._offsets(), speed._offsets(), inputs._offsets())
        E2 = _EMPTY2 if veh.nu == 2 else np.zeros((0, veh.nu))
        vo_hard = self.config.vo_hard

        def problem(n: int) -> tuple:
            v0, v1, c0, c1, s0, s1, i0, i1 = (x for off in offs for x in (off[n], off[n + 1]))
            P, c, G, h = agent_arrays(U_ref[n], float(self.k_u[idx[n]]), vo_hard,
                                      soft.G, soft.h, soft.w, v0, v1, E2, _EMPTY, _EMPTY,
                                      hard.G, hard.h, c0, c1, E2, _EMPTY, speed.G, speed.h, s0,
                                      s1, inputs.G, inputs.h, i0, i1)
            return P, c, G, h, 0 if vo_hard else v1 - v0

        self._solve_qps(veh, X_all, rows, idx, U_ref, U, answer, (hard, soft, speed, inputs),
                        todo, problem)

    def _exact(self, veh, X_all, rows, idx, U_ref, U, answer, hard, soft, speed, inputs):
        """The compiled exact solver for every agent no shortcut answered
        (``params.qp_solver = "exact"``): certified optima are applied
        (``answer`` 5), certified infeasible QPs take the fallback, the rest
        (degenerate; ``answer`` stays -1) go to PIQP."""
        todo = answer < 0
        k = len(idx)
        if self.config.vo_hard:
            soft_blocks = (np.zeros((0, veh.nu)), _EMPTY, _EMPTY, np.zeros(k + 1, dtype=np.int64))
            hard_list = [hard, soft, speed, inputs]
        else:
            soft_blocks = (soft.G, soft.h, soft.w, soft.offsets_array())
            hard_list = [hard, speed, inputs]
        status, U_e, _, _ = (exact3.solve_batch3 if veh.nu == 3 else exact.solve_batch)(
            U_ref, np.ascontiguousarray(self.k_u[idx]), (soft_blocks[0],), (soft_blocks[1],),
            (soft_blocks[2],), (soft_blocks[3],), tuple(b.G for b in hard_list),
            tuple(b.h for b in hard_list), tuple(b.offsets_array() for b in hard_list), todo)
        ok, infeasible = todo & (status == 0), todo & (status == 1)
        U[ok], answer[ok] = U_e[ok], 5
        self.stats.exact_solves += int(np.count_nonzero(ok | infeasible))
        for n in np.nonzero(infeasible)[0].tolist():   # (the fallback does not read U)
            U[n], answer[n] = self._fail(veh, X_all, rows[n], idx[n], U_ref[n], n, hard, soft,
                                         speed, inputs, True)

    def _solve_qps(self, veh, X_all, rows, idx, U_ref, U, answer, blocks, todo, problem):
        """PIQP on each agent ``n`` of ``todo`` (local indices, in turn), on its
        arrays ``problem(n) = (P, c, G, h, m slacks)``; where it fails, the
        fallback on the group's hard, soft, speed and input-set ``blocks``.
        ``U`` (k, nu) and ``answer`` (k,) are updated in place."""
        # (One loop for the fused and unfused steps, its lookups made once: the
        # Python around a solve was a third of its time at N = 12.)
        st = self.stats
        solve = self.pool.solve_arrays
        times = st.solve_seconds
        bounds = qp.variable_bounds
        nu = veh.nu
        for n in todo:
            P, c, G, h, m = problem(n)
            x, ok, _, seconds = solve(P, c, G, h, *bounds(nu, m))
            st.qp_solves += 1
            times.append(seconds)
            if ok:
                U[n] = x[:nu]
                answer[n] = 2
            else:
                U[n], answer[n] = self._fail(veh, X_all, rows[n], idx[n], U_ref[n], n, *blocks)

    def _fail(self, veh, X_all, row, i, u_ref, n, hard, soft, speed, inputs,
              certified: bool = False):
        """An exact QP without a solution: :func:`.fallback.fail`."""
        return fail(self, veh, X_all, row, i, u_ref, n, hard, soft, speed, inputs, certified)
