"""Closest points of boxes and capsules to many agent spheres in one compiled call.

The controller's braking and VO rows against a box or a capsule need, per
agent ``n`` (a sphere of radius ``r_n`` centred at ``P[n]``) and nearby
obstacle ``m``, the vector ``rel`` from the centre to the closest point of the
obstacle and the curvature term ``kappa`` of :meth:`mjcbf.shapes.Shape.kappa`.
:func:`closest_points` computes them for every (agent, obstacle) pair of a
vehicle group in one ``numba.njit`` loop, analytically:

* **box** (half extents ``ext``, rotation ``rot``): ``q = clip(rot^T (p - c),
  -ext, ext)``, closest point ``c + rot q``; inside the box the centre
  distance is minus the distance to the nearest face;
* **capsule** (half length ``ext[0]``, radius ``ext[1]``, axis ``rot[:, 0]``):
  the foot ``f`` of the centre on the segment, closest point
  ``f + r_cap (p - f) / |p - f|``, centre distance ``|p - f| - r_cap``.

In the plane the agents' spheres and the obstacles' geoms share one height
(:func:`mjcbf.world.add_obstacle`), so the planar closest point is MuJoCo's
(``mujoco.mj_geomDistance``; ``tests/test_closest.py`` checks both on random
configurations, 2-D and 3-D, rotated, touching and inside). MuJoCo's contacts
stay the judge of collisions; this is the controller's view only.

Where the centre is on or inside the obstacle (centre distance ``<= 1e-9``
m) the direction is taken toward the obstacle's centre and ``|rel| = 1e-9``
(the rows then ask for braking away from it), as the MuJoCo query did.
"""

from __future__ import annotations

import math

import numba
import numpy as np

BOX = 0
CAPSULE = 1
_TINY = 1e-9  # centre distance below which the direction is the centre's (m)


def pack(obstacles, shapes, dim: int):
    """The kernel's arrays of obstacles, or ``None`` if one is neither a box
    nor a capsule (a plug-in shape: the controller falls back to MuJoCo).

    Args:
        obstacles: ObstacleSpecs (K,). shapes: Their :class:`Shape` instances.
        dim: 2 (the plane) or 3 (space).

    Returns:
        ``(kind (K,) int64, centre (K, d), rot (K, d, d) local to world,
        ext (K, d), bound (K,))``: ``ext`` is the box's half extents, or
        ``(half length, radius, 0)`` for a capsule [m]; ``bound`` the bounding
        radius [m].
    """
    from .box import Box
    from .capsule import Capsule
    from .space import rotation

    K = len(obstacles)
    kind = np.empty(K, dtype=np.int64)
    centre = np.zeros((K, dim))
    rot = np.zeros((K, dim, dim))
    ext = np.zeros((K, dim))
    bound = np.zeros(K)
    for m, (o, s) in enumerate(zip(obstacles, shapes)):
        if type(s) is Box:
            kind[m] = BOX
            ext[m] = o.size
        elif type(s) is Capsule:
            kind[m] = CAPSULE
            ext[m, :2] = (0.5 * o.length, o.radius)
        else:
            return None
        centre[m] = o.position
        if dim == 3:
            rot[m] = rotation(o)
        else:
            c, sn = math.cos(o.yaw), math.sin(o.yaw)
            rot[m] = ((c, -sn), (sn, c))
        bound[m] = s.bounding_radius(o)
    return kind, centre, rot, ext, bound


@numba.njit(cache=True)
def closest_points(P, r, distmax, kind, centre, rot, ext, bound):
    """Closest points of obstacles to agent spheres within a cut-off.

    Args:
        P: Agent centres (k, d), in [m]. r: Their radii (k,), in [m].
        distmax: Surface-distance cut-off per agent (k,), in [m]: a pair is
            returned where the sphere's surface distance ``D - r`` is below it.
        kind, centre, rot, ext, bound: Obstacles (K,), as :func:`pack` gives.

    Returns:
        ``(n, m, rel, D, kappa, evaluated)``: local agent (Q,) (sorted, then
        by obstacle), obstacle (Q,), vector from the centre to the closest
        point (Q, d) [m], centre distance (Q,) [m] (negative inside),
        ``kappa`` (Q,) [1/m] (0 on a face or a capsule's side, ``1/D`` at a
        box corner, ``1/(D + r_cap)`` on a cap; in space 0 on box edges and
        the capsule's cylinder, see :mod:`mjcbf.shapes.box`), and the number
        of pairs that passed the bounding-sphere pre-filter.
    """
    k, dim = P.shape
    K = kind.shape[0]
    n_out = np.empty(k * K, dtype=np.int64)
    m_out = np.empty(k * K, dtype=np.int64)
    rel = np.empty((k * K, dim))
    D_out = np.empty(k * K)
    kap = np.empty(k * K)
    loc = np.empty(dim)
    cp = np.empty(dim)
    q = 0
    evaluated = 0
    for n in range(k):
        for m in range(K):
            s = 0.0
            for e in range(dim):
                t = centre[m, e] - P[n, e]
                s += t * t
            # The surface distance is at least the bounding sphere's.
            if math.sqrt(s) - bound[m] - r[n] > distmax[n]:
                continue
            evaluated += 1
            for e in range(dim):
                t = 0.0
                for f in range(dim):
                    t += rot[m, f, e] * (P[n, f] - centre[m, f])
                loc[e] = t
            if kind[m] == BOX:
                outside = 0
                depth = math.inf
                for e in range(dim):
                    x, hx = loc[e], ext[m, e]
                    if x > hx:
                        loc[e] = hx
                        outside += 1
                    elif x < -hx:
                        loc[e] = -hx
                        outside += 1
                    else:
                        depth = min(depth, hx - abs(x))
                for e in range(dim):
                    t = centre[m, e]
                    for f in range(dim):
                        t += rot[m, e, f] * loc[f]
                    cp[e] = t
                if outside == 0:
                    D = -depth
                else:
                    s = 0.0
                    for e in range(dim):
                        s += (cp[e] - P[n, e]) ** 2
                    D = math.sqrt(s)
                corner = outside >= 2 if dim == 2 else outside == 3
                kk = 1.0 / max(D, 1e-12) if corner else 0.0
            else:
                half, rc = ext[m, 0], ext[m, 1]
                x = min(max(loc[0], -half), half)
                s = 0.0
                for e in range(dim):
                    cp[e] = centre[m, e] + rot[m, e, 0] * x
                    s += (P[n, e] - cp[e]) ** 2
                foot = math.sqrt(s)
                D = foot - rc
                if foot > 0.0:
                    for e in range(dim):
                        cp[e] += (P[n, e] - cp[e]) * (rc / foot)
                kk = 0.0 if abs(loc[0]) <= half else 1.0 / max(D + rc, 1e-12)
            if D - r[n] >= distmax[n]:
                continue
            if D > _TINY:
                for e in range(dim):
                    rel[q, e] = cp[e] - P[n, e]
            else:  # on or inside the boundary: toward the obstacle's centre
                s = 0.0
                for e in range(dim):
                    s += (centre[m, e] - P[n, e]) ** 2
                s = max(math.sqrt(s), 1e-12)
                for e in range(dim):
                    rel[q, e] = (centre[m, e] - P[n, e]) / s * _TINY
            n_out[q] = n
            m_out[q] = m
            D_out[q] = D
            kap[q] = kk
            q += 1
    return n_out[:q], m_out[:q], rel[:q], D_out[:q], kap[:q], evaluated


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernel for the plane and space."""
    for dim in (2, 3):
        closest_points(np.zeros((1, dim)), np.ones(1), np.ones(1), np.zeros(2, dtype=np.int64)
                       + np.array([BOX, CAPSULE]), np.ones((2, dim)),
                       np.repeat(np.eye(dim)[None], 2, axis=0), np.ones((2, dim)), np.ones(2))
