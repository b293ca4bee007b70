"""Sampling baselines of the paper: VO, RVO and OVVO (methods ``vo``, ``rvo``,
``ovvo``).

The paper (Experiments, "Comparison to Baselines") gives the baselines no
motion model of their own; at every step each controlled agent

1. samples ``samples = 250`` admissible velocities ``v'``: reachable from its
   current velocity ``v`` within one step, ``|v' - v| <= u_max dt`` (a disc;
   a ball in 3-D), and within the speed limit ``|v'| <= v_max``;
2. scores every sample with the method's penalty ``J(v')`` and keeps the least;
3. applies ``u = (v' - v) / dt``, so ``|u| <= u_max`` by construction and
   MuJoCo's Euler step reaches ``v'`` exactly.

Penalties (``A`` the agent, ``B`` each other object it considers; ``p = p_B - p_A``,
``r`` the sum of the radii *inflated* by ``params.inflation`` as in CBF-VO):

* **VO**: ``J = 1 / T_col + |v' - v_des|``, ``T_col`` the smallest time to
  collision over all ``B`` for the relative velocity ``v' - v_B`` (constant
  velocities, :func:`mjcbf.barriers.time_to_collision`; ``1/inf = 0`` when no
  collision is predicted; ``t_overlap`` when the inflated discs overlap:
  for every sample with ``[sampling] overlap = "all"``, the default; with
  ``overlap = "approaching"`` samples that move the centres apart,
  ``p . v_rel > 0`` for ``v_rel`` the velocity of B relative to A, get
  ``inf`` instead).
* **RVO**: the same with the relative velocity ``2 v' - v_A - v_B`` (van den
  Berg et al. 2008). Static obstacles and passive agents do not reciprocate,
  so for them RVO uses the VO relative velocity ``v' - v_B``.
* **OVVO** (Kim et al. 2016): ``J = k_tp sum_B d_v^-c1 t_p^-c2 + k_vd |v' - v_des|``
  with ``k_tp = 2``, ``k_vd = 1``, ``c1 = c2 = 1`` (paper, Table I). Kim et
  al. describe ``t_p`` as the remaining time for an obstacle to pass the robot
  and ``d_v`` as the perpendicular ("vertical") clearance of the relative
  velocity; the paper does not define them further. This module uses, with
  ``w = v' - v_B`` the velocity of ``A`` relative to ``B``:

  - **pass time** ``t_p = (p . w) / |w|^2`` in [s]: the time of closest
    approach under constant velocities, i.e. when ``B`` passes ``A``.
  - **clearance** ``d_v = |p - t_p w| - r`` in [m]: the miss distance at that
    instant (perpendicular distance of ``B``'s centre from the line of
    relative motion) minus the inflated radii. ``d_v < 0`` iff ``w`` lies
    inside the collision cone, so the VO test is ``d_v < 0``.

  Only approaching objects (``t_p > 0``) contribute; an object already
  passed (``t_p <= 0``) or at zero relative velocity costs nothing. ``d_v``
  is clamped below at ``min_clearance`` (0.01 m) so that velocities inside the
  cone get the largest finite clearance factor and are still ranked by pass
  time; ``t_p`` is clamped below at ``min_pass_time`` (1 ms) against division
  by zero. Contributions are summed over objects (Kim et al. sum their cost
  over the obstacles in sensor range), where VO/RVO take the most urgent one
  (the paper's "minimum time-to-collision among obstacles");
  ``[sampling] combine = "max"`` takes the largest contribution instead. An
  overlapping pair needs no special case here: separating samples have
  ``t_p <= 0`` and cost nothing, approaching ones get the clamped clearance.

**Desired velocity.** The paper says the baselines are "PD-based, using the
position error"; its VO/RVO times at N = 2 (15.2 s) match the PD law's
2/3 m/s cruise, not the 1 m/s preferred speed. So ``v_des = v + dt u_ref``
with ``u_ref`` the vehicle's PD reference (:meth:`Vehicle.reference`): with
nothing in the way the least-penalty sample is the one closest to what the PD
law would do.

**Sampling** (:mod:`mjcbf.controllers.sampling_draw`). Uniform in the reach
disc (radius ``u_max dt``) by rejection against the speed disc; samples still
missing after a few rounds (only when ``|v|`` is at the speed limit) are
radially clipped onto ``|v'| = v_max``, which keeps them reachable because
projection onto a convex set containing ``v`` does not move them farther from
``v``. The generator of step ``k`` is
``np.random.default_rng([scene.seed, k, method_salt])``: runs are
deterministic given the scene seed, and steps and methods draw independent
streams.

**In 3-D** (sphere agents, ``double_integrator_3d``) everything above holds
with balls for discs: samples uniform in the reach ball ``|v' - v| <= u_max dt``
within the speed ball, the same generator per step, and the same penalties,
which are written for any dimension ``d`` (``time_to_collision`` is; OVVO's
``t_p`` and ``d_v`` are the closest approach along the line of relative
motion in space). A static obstacle is, as in the plane, the ball of its
bounding radius (:attr:`mjcbf.spec.ObstacleSpec.bounding_radius`, the
smallest centred sphere in space) around its (x, y, z) position. The sample
count stays ``samples`` = 250 per agent and step; the planar density would
need 2974 (cost and spacing in :mod:`mjcbf.controllers.sampling_draw`). 3-D
vehicles that do not reach the sampled velocity in one MuJoCo step
(``zoh_exact`` false: the quadrotor, whose input ball is also smaller than
``u_max``) are refused in one line. The planar code path is unchanged.

Only vehicles whose reference point is a double integrator (``dv/dt = u``)
can use these methods: the sampled velocity change must be the input.
"""

from __future__ import annotations

import zlib

import numpy as np

from .. import barriers
from ..errors import MjcbfError, ParameterError
from ..tables.sampling import COMBINE_READINGS, OVERLAP_READINGS, SamplingConfig
from ..world import World
from .base import Controller, require_point_mass
from .sampling_draw import sample_velocities


# ---------------------------------------------------------------------------
# Pure functions: penalties (tested on hand-computed cases); the samples are
# drawn by :func:`mjcbf.controllers.sampling_draw.sample_velocities`.


def vo_penalty(cand: np.ndarray, p_i: np.ndarray, v_i: np.ndarray, p_o: np.ndarray,
               v_o: np.ndarray, r: np.ndarray, mask: np.ndarray, v_des: np.ndarray, *,
               reciprocal: np.ndarray | None = None, t_overlap: float = 1e-3,
               overlap: str = "all") -> np.ndarray:
    """VO / RVO penalty ``1/T_col + |v' - v_des|`` of every sample.

    Args:
        cand: Sampled velocities (k, n, d), d = 2 or 3, in [m/s].
        p_i, v_i: The agents' positions (k, d) and velocities (k, d).
        p_o, v_o: Other objects' positions (M, d) and velocities (M, d).
        r: Sums of (inflated) radii (k, M), in [m].
        mask: Objects each agent considers (k, M) (not itself).
        v_des: Desired velocities (k, d), in [m/s].
        reciprocal: (k, M) true where RVO's ``2 v' - v_A - v_B`` applies;
            ``None`` is plain VO.
        t_overlap: Time to collision where the discs overlap, in [s].
        overlap: Which samples of an overlapping pair get ``t_overlap``:
            ``"all"``, or ``"approaching"`` (samples moving the centres
            apart, ``p . v_rel > 0``, get ``T_col = inf``; the rest keep
            ``t_overlap``).

    Returns:
        Penalties (k, n).
    """
    if overlap not in OVERLAP_READINGS:
        raise MjcbfError(f"sampling.overlap: unknown value {overlap!r} "
                         f"(valid: {', '.join(OVERLAP_READINGS)})")
    p = (p_o[None, :, :] - p_i[:, None, :])[:, None, :, :]           # (k, 1, M, d)
    # Velocity of B relative to A as time_to_collision expects (v_B - v_A').
    rel = v_o[None, None, :, :] - cand[:, :, None, :]                  # (k, n, M, d)
    if reciprocal is not None:
        rvo = v_o[None, None, :, :] + v_i[:, None, None, :] - 2.0 * cand[:, :, None, :]
        rel = np.where(reciprocal[:, None, :, None], rvo, rel)
    p_b = np.broadcast_to(p, rel.shape)
    r_b = np.broadcast_to(r[:, None, :], rel.shape[:-1])
    tcol = barriers.time_to_collision(p_b, rel, r_b, t_overlap)
    if overlap == "approaching":
        # Inside the overlap a sample that moves the centres apart is the way
        # out, not a collision: only closing samples keep the overlap's urgency.
        inside = np.einsum("...i,...i->...", p_b, p_b) <= r_b * r_b
        apart = np.einsum("...i,...i->...", p_b, rel) > 0.0
        tcol = np.where(inside & apart, np.inf, tcol)
    inv = np.where(mask[:, None, :], 1.0 / tcol, 0.0)
    urgency = inv.max(axis=2) if inv.shape[2] else np.zeros(inv.shape[:2])
    return urgency + np.linalg.norm(cand - v_des[:, None, :], axis=-1)


def pass_time_clearance(p: np.ndarray, w: np.ndarray, r: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
    """OVVO's pass time ``t_p`` and clearance ``d_v`` (see the module docstring).

    Args:
        p: Relative positions ``p_B - p_A`` (..., d), in [m].
        w: Velocities of A relative to B, ``v_A' - v_B`` (..., d), in [m/s].
        r: Sums of radii (...), in [m].

    Returns:
        ``(t_p, d_v)`` (...): ``t_p = p.w/|w|^2`` in [s] (``-inf`` where
        ``w = 0``) and ``d_v = |p - t_p w| - r`` in [m] (``|p| - r`` where ``w = 0``).
    """
    ww = np.einsum("...i,...i->...", w, w)
    pw = np.einsum("...i,...i->...", p, w)
    moving = ww > 1e-12
    t_p = np.where(moving, pw / np.where(moving, ww, 1.0), -np.inf)
    closest = p - np.where(moving, t_p, 0.0)[..., None] * w
    d_v = np.linalg.norm(closest, axis=-1) - r
    return t_p, d_v


def ovvo_penalty(cand: np.ndarray, p_i: np.ndarray, p_o: np.ndarray, v_o: np.ndarray,
                 r: np.ndarray, mask: np.ndarray, v_des: np.ndarray,
                 cfg: SamplingConfig = SamplingConfig()) -> np.ndarray:
    """OVVO penalty ``k_tp sum_B d_v^-c1 t_p^-c2 + k_vd |v' - v_des|`` (k, n).

    Arguments as :func:`vo_penalty`; ``cfg`` holds the weights, the clamps and
    ``combine`` (``"sum"`` over objects, or ``"max"``: ``k_tp max_B ...``).
    """
    if cfg.combine not in COMBINE_READINGS:
        raise MjcbfError(f"sampling.combine: unknown value {cfg.combine!r} "
                         f"(valid: {', '.join(COMBINE_READINGS)})")
    p = (p_o[None, :, :] - p_i[:, None, :])[:, None, :, :]            # (k, 1, M, d)
    w = cand[:, :, None, :] - v_o[None, None, :, :]                    # (k, n, M, d)
    t_p, d_v = pass_time_clearance(np.broadcast_to(p, w.shape), w, r[:, None, :])
    active = mask[:, None, :] & (t_p > 0.0)
    d = np.maximum(d_v, cfg.min_clearance)
    t = np.maximum(np.where(active, t_p, 1.0), cfg.min_pass_time)
    term = np.where(active, d ** (-cfg.c1) * t ** (-cfg.c2), 0.0)
    if cfg.combine == "max":
        urgency = term.max(axis=2) if term.shape[2] else np.zeros(term.shape[:2])
    else:
        urgency = term.sum(axis=2)
    return cfg.k_tp * urgency + cfg.k_vd * np.linalg.norm(
        cand - v_des[:, None, :], axis=-1)


# ---------------------------------------------------------------------------
# The controller.

CHUNK = 1 << 20
"""3-D worlds score at most about this many (sample, object) pairs at once."""


class SamplingController(Controller):
    """Least-penalty velocity among sampled admissible velocities (2-D or 3-D).

    Args:
        world: The compiled scene (double-integrator-like vehicles only).
        penalty: ``"vo"``, ``"rvo"`` or ``"ovvo"``.
        config: Sampling parameters; default: the scene's ``[sampling]``
            table, else :class:`SamplingConfig` ().
    """

    dims = (2, 3)

    def __init__(self, world: World, penalty: str, config: SamplingConfig | None = None):
        super().__init__(world)
        if penalty not in ("vo", "rvo", "ovvo"):
            raise MjcbfError(f"method: unknown sampling penalty {penalty!r} (valid: ovvo, rvo, vo)")
        self.name = penalty
        self.penalty = penalty
        self.config = config or world.scene.table("sampling")
        self.dt = world.scene.timestep
        self.seed = int(world.scene.seed)
        self.salt = zlib.crc32(penalty.encode())
        obstacles = world.scene.obstacles
        if world.dim != 2:
            slow = sorted({g.vehicle.name for g in world.groups if not g.vehicle.zoh_exact})
            if slow:
                raise ParameterError(f"method: {penalty!r} in {world.dim}-D needs vehicles whose "
                                     f"MuJoCo step reaches the sampled velocity (zoh_exact); "
                                     f"{slow[0]!r} is not")
        self.obs_pos = np.array([o.position for o in obstacles],
                                dtype=float).reshape(-1, world.dim)
        infl = 1.0 + world.param_array("inflation")
        base_infl = world.params[0].inflation if world.n else 0.0
        obs_r = np.array([o.bounding_radius for o in obstacles], dtype=float)
        self.R = np.concatenate([world.radius * infl, obs_r * (1.0 + base_infl)])
        self.M = world.n + len(obstacles)
        # Who reciprocates (RVO): controlled agents only.
        self.reciprocal_obj = np.concatenate([~world.passive, np.zeros(len(obstacles), bool)])
        self.u_max = world.param_array("u_max").copy()
        self.v_max = world.param_array("v_max").copy()
        self.t_overlap = world.param_array("t_overlap").copy()
        self.sensing = world.param_array("sensing_radius").copy()
        require_point_mass(world, penalty)

    def step_rng(self, step: int) -> np.random.Generator:
        """Generator of control step ``step`` (0 = the step at t = 0)."""
        return np.random.default_rng([self.seed, int(step), self.salt])

    def _penalty(self, cand, p_i, v_i, allP, allV, r, mask, v_des, t_overlap: float
                 ) -> np.ndarray:
        """The method's penalty (k, n) of samples ``cand`` (k, n, d) of k agents."""
        if self.penalty == "ovvo":
            return ovvo_penalty(cand, p_i, allP, allV, r, mask, v_des, self.config)
        recip = None
        if self.penalty == "rvo":
            recip = np.broadcast_to(self.reciprocal_obj, mask.shape)
        return vo_penalty(cand, p_i, v_i, allP, allV, r, mask, v_des, reciprocal=recip,
                          t_overlap=t_overlap, overlap=self.config.overlap)

    def compute(self, data) -> list[np.ndarray]:
        world = self.world
        states, P, V = self.observe(data)
        allP = np.concatenate([P, self.obs_pos], axis=0)
        allV = np.concatenate([V, np.zeros_like(self.obs_pos)], axis=0)
        rng = self.step_rng(int(round(data.time / self.dt)))
        commands = []
        for gi, (g, X_all, rows) in enumerate(zip(world.groups, states, self._ctrl_rows)):
            veh = g.vehicle
            if len(rows) == 0:
                commands.append(np.zeros((0, veh.nu)))
                continue
            idx = g.index[rows]
            # Vehicle methods take the whole group (passive agents included).
            p_i, v_i, _, _ = (q[rows] for q in veh.point_dynamics(X_all))
            u_ref = self.reference(gi, X_all, world.goal[g.index], self.dt)[rows]
            v_des = v_i + self.dt * u_ref
            cand = sample_velocities(rng, v_i, self.u_max[idx] * self.dt, self.v_max[idx],
                                     self.config.samples)
            r = self.R[idx][:, None] + self.R[None, :]
            dist = np.linalg.norm(allP[None, :, :] - p_i[:, None, :], axis=-1)
            mask = dist <= self.sensing[idx][:, None]
            mask[np.arange(len(idx)), idx] = False
            t_overlap = float(self.t_overlap[idx].min())
            if world.dim == 2:
                J = self._penalty(cand, p_i, v_i, allP, allV, r, mask, v_des, t_overlap)
            else:
                # Agents in chunks: (k, n, M, 3) arrays of a whole group would
                # take hundreds of MB at 32 agents and 2974 samples.
                step = max(1, CHUNK // max(1, cand.shape[1] * allP.shape[0]))
                J = np.concatenate([
                    self._penalty(cand[a:a + step], p_i[a:a + step], v_i[a:a + step], allP,
                                  allV, r[a:a + step], mask[a:a + step], v_des[a:a + step],
                                  t_overlap) for a in range(0, len(idx), step)])
            best = cand[np.arange(len(idx)), np.argmin(J, axis=1)]
            commands.append((best - v_i) / self.dt)
        return commands


def vo(world) -> SamplingController:
    """Sampling-based velocity obstacles."""
    return SamplingController(world, "vo")


def rvo(world) -> SamplingController:
    """Sampling-based reciprocal velocity obstacles."""
    return SamplingController(world, "rvo")


def ovvo(world) -> SamplingController:
    """Sampling-based OVVO."""
    return SamplingController(world, "ovvo")
