"""Candidate pairs of the CBF-VO controller: which objects can give an agent a row.

Candidate pairs come from a cell grid over all objects
(:func:`mjcbf.cells.pairs_within`; a k-d tree, :class:`scipy.spatial.cKDTree`,
where the grid would be sparse), or from a dense distance matrix for small
scenes, within a per-step query radius:

* Braking rows are never culled where they could matter. With the
  sampled-data row (``params.barrier = "sampled"``) the bound is
  :func:`mjcbf.barriers.sampled_brake_radius`; with the continuous row a
  pair can have a violable braking row only if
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
  ``d <= sensing_radius`` and ``T_col <= tcol_horizon``. A finite sensing
  radius never culls a braking row that could be violated.
"""

from __future__ import annotations

import math

import numpy as np

from ... import barriers
from ...cells import pairs_within
from ...params import Params

DENSE_PAIRS = 40000
"""Use a dense (k, M) distance matrix up to this many agent-object pairs, a
cell grid above (the grid's fixed cost is larger than the matrix's for
small scenes)."""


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


def input_accel(a: np.ndarray, B: np.ndarray, verts: np.ndarray) -> float:
    """Largest ``|a + B u|`` over the vertices of the input polygons, in
    [m/s^2]: drifts ``a`` (k, d), input maps ``B`` (k, d, nu), vertices
    ``verts`` (k, nv, nu)."""
    acc = a[:, None, :] + np.matmul(verts, np.swapaxes(B, 1, 2))    # (k, nv, d)
    return float(np.sqrt(np.max(np.sum(acc * acc, axis=2))))


class Neighbours:
    """Candidate pairs of one step, for every group of a world.

    Args:
        R: Inflated radius of every object (M,), agents first, in [m].
        u_max, alpha_c, sensing: Per agent (N,): braking deceleration
            [m/s^2], braking gain [1/s], sensing radius [m].
        use_vo, use_brake: Which rows the method builds.
        cap: Braking capacity per agent (N,), in [m/s^2], for groups with the
            sampled-data row (:func:`mjcbf.barriers.sampled_brake_radius`).
        dt: Control period, in [s].

    Attributes:
        speed_max: Largest object speed of the current step, in [m/s]
            (:meth:`start_step` sets it).
    """

    def __init__(self, R: np.ndarray, u_max: np.ndarray, alpha_c: np.ndarray,
                 sensing: np.ndarray, use_vo: bool, use_brake: bool,
                 cap: np.ndarray | None = None, dt: float = 0.05):
        self.R = R
        self.M = int(R.shape[0])
        self.u_max = u_max
        self.alpha_c = alpha_c
        self.sensing = sensing
        self.use_vo = use_vo
        self.use_brake = use_brake
        self.cap = np.full(len(u_max), np.inf) if cap is None else cap
        self.dt = float(dt)
        self.speed_max = 0.0
        self._edges_step = None
        self._all_pairs: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

    def start_step(self, allV: np.ndarray) -> None:
        """Forget the previous step's pairs; note this step's top speed."""
        self._edges_step = None
        self.speed_max = float(np.sqrt(np.max(np.einsum("mi,mi->m", allV, allV))))

    def query_radius(self, idx: np.ndarray, v_i: np.ndarray, a: np.ndarray, B: np.ndarray,
                     verts: np.ndarray | None, mode: str = "continuous",
                     accel: float | None = None) -> float:
        """Radius within which an object can give agent rows (see module doc);
        ``mode``: the group's braking row (``"sampled"``, ``"stopping"``,
        ``"continuous"``); ``accel``: :func:`input_accel` of ``a, B, verts``
        if the caller has it already."""
        r_vo = float(self.sensing[idx].max()) if self.use_vo else 0.0
        if not self.use_brake or not math.isfinite(r_vo):
            return r_vo  # (inf: every pair is a candidate anyway)
        if verts is None:
            return math.inf  # no bound on |a + B u|: keep every pair
        speed = float(np.sqrt(np.max(np.einsum("ki,ki->k", v_i, v_i)))) + self.speed_max
        if accel is None:
            accel = input_accel(a, B, verts)
        delta = float(self.R[idx].max() + self.R.max())
        if mode == "sampled":
            gamma = min(1.0, float(self.alpha_c[idx].min()) * self.dt)
            r_c = barriers.sampled_brake_radius(delta, speed, accel,
                                                float(self.cap[idx].min()), gamma, self.dt)
        elif mode == "stopping":
            # h_s >= d - delta - V^2 / a and dh_s/dt >= -V (1 + A / a) for the
            # agent's own terms; its row takes half of alpha_c h_s.
            a_c = float(self.cap[idx].min())
            r_c = (delta + speed * speed / a_c
                   + 2.0 * speed * (1.0 + accel / a_c) / float(self.alpha_c[idx].min()))
        else:
            r_c = brake_radius(delta, speed, accel, float(self.u_max[idx].min()),
                               float(self.alpha_c[idx].min()))
        # A small margin covers the row tolerance of the support test.
        return max(r_vo, 1.01 * r_c + 1e-3)

    def pairs(self, idx: np.ndarray, p_i: np.ndarray, allP: np.ndarray, radius: float):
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
        if k * M <= DENSE_PAIRS:
            d = allP[None, :, :] - p_i[:, None, :]
            dist = np.sqrt(np.einsum("kmi,kmi->km", d, d))
            near = dist <= radius
            near[np.arange(k), idx] = False
            n, j = np.nonzero(near)
            return n, j, dist[n, j]
        src, dst = self.tree_edges(allP, radius)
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

    def tree_edges(self, allP: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
        """Every ordered pair ``(src, dst)`` (E,) of objects of ``allP`` (M, d)
        within ``radius`` (or a larger radius of an earlier group of the step),
        both directions, in no particular order; the callers keep those within
        ``radius`` by their own distance. Found once per step (unless a group
        needs a larger radius) on the cell grid, or a k-d tree where the grid
        declines; both give every pair within ``radius``, the grid a few more
        within ``radius (1 + PAD)`` (:data:`mjcbf.cells.PAD`)."""
        if self._edges_step is None or self._edges_step[0] < radius:
            a, b, _, ok = pairs_within(allP, radius)
            if not ok:
                from scipy.spatial import cKDTree

                ab = cKDTree(allP).query_pairs(radius, output_type="ndarray")
                a, b = ab[:, 0], ab[:, 1]
            self._edges_step = (radius, np.concatenate([a, b]), np.concatenate([b, a]))
        return self._edges_step[1], self._edges_step[2]
