"""Planar geometry of a user's model: agent radii (bounding circles) and
static obstacles as :class:`~mjcbf.spec.ObstacleSpec`."""

from __future__ import annotations

import math
from typing import Sequence

import mujoco
import numpy as np

from ..errors import MjcbfError
from ..spec import ObstacleSpec
from .world import Binding

# Plain ints: numpy's geom_type entries compare equal to mjtGeom members but
# are not found by ``in`` on a tuple of them.
SPHERE, CAPSULE, CYLINDER, BOX, ELLIPSOID, PLANE, HFIELD = (
    int(getattr(mujoco.mjtGeom, f"mjGEOM_{t}"))
    for t in ("SPHERE", "CAPSULE", "CYLINDER", "BOX", "ELLIPSOID", "PLANE", "HFIELD"))
AXIS_TOL = 1e-9
"""Tolerance of "axis along x, y or z" tests (unit vectors)."""


def collides(model: mujoco.MjModel, g: int) -> bool:
    return bool(model.geom_contype[g] or model.geom_conaffinity[g]) and \
        int(model.geom_type[g]) not in (PLANE, HFIELD)


def extent(model, data, g: int) -> tuple[float, float]:
    """Planar bounding radius about the geom centre and half height, in [m]."""
    t, s, R = int(model.geom_type[g]), model.geom_size[g], data.geom_xmat[g].reshape(3, 3)
    az = abs(R[2, 2])
    axy = math.sqrt(max(0.0, 1.0 - az * az))
    if t == SPHERE:
        return float(s[0]), float(s[0])
    if t in (CAPSULE, CYLINDER):
        cap = s[0] if t == CAPSULE else s[0] * axy
        return float(s[0] + s[1] * axy), float(s[1] * az + cap)
    if t == BOX:
        corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * s
        world = corners @ R.T
        return float(np.max(np.hypot(world[:, 0], world[:, 1]))), float(np.max(world[:, 2]))
    if t == ELLIPSOID:
        return float(max(s)), float(max(s))
    return float(model.geom_rbound[g]), float(model.geom_rbound[g])


def radii(model, data, bindings: Sequence[Binding], radius) -> np.ndarray:
    """Agent radii (N,) in [m]: ``radius`` (one or N), or each body's planar
    bounding circle about its origin."""
    n = len(bindings)
    if radius is not None:
        r = np.asarray(radius, dtype=float)
        if r.shape not in ((), (n,)):
            raise MjcbfError(f"radius: expected one value or {n} (one per agent), "
                             f"got shape {r.shape}")
        r = np.broadcast_to(r, (n,)).copy()
        if not np.all(r > 0) or not np.all(np.isfinite(r)):
            raise MjcbfError(f"radius: must be > 0, got {radius!r}")
        return r
    out = np.empty(n)
    for i, b in enumerate(bindings):
        c = data.xpos[b.body, :2]
        out[i] = max(float(np.hypot(*(data.geom_xpos[g, :2] - c))) + extent(model, data, g)[0]
                     for g in b.geoms)
        if len(b.geoms) == 1 and model.geom_type[b.geoms[0]] == SPHERE and \
                np.hypot(*(data.geom_xpos[b.geoms[0], :2] - c)) > 1e-9:
            raise MjcbfError(f"agents: body {b.name!r}: its collision sphere must be centred "
                             f"on the body origin")
    return out


def obstacles_of(model, data, agent_geoms, names) -> tuple[np.ndarray, list]:
    """Static obstacle geoms (M,) and their :class:`ObstacleSpec` (M)."""
    if names is not None:
        ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, nm) for nm in names]
        for nm, g in zip(names, ids):
            if g < 0:
                raise MjcbfError(f"obstacles: model has no geom {nm!r}")
            if model.body_weldid[model.geom_bodyid[g]] != 0:
                raise MjcbfError(f"obstacles: geom {nm!r} is not static")
    else:
        zs = [(data.geom_xpos[g, 2], extent(model, data, g)[1]) for g in agent_geoms]
        lo, hi = min(z - e for z, e in zs), max(z + e for z, e in zs)
        ct, ca = model.geom_contype, model.geom_conaffinity
        ids = []
        for g in range(model.ngeom):
            if model.body_weldid[model.geom_bodyid[g]] != 0 or not collides(model, g):
                continue
            if not any((ct[g] & ca[a]) or (ct[a] & ca[g]) for a in agent_geoms):
                continue
            z, e = data.geom_xpos[g, 2], extent(model, data, g)[1]
            if z + e > lo and z - e < hi:
                ids.append(g)
    return np.array(ids, dtype=np.int64), [obstacle_spec(model, data, g) for g in ids]


def obstacle_spec(model, data, g: int) -> ObstacleSpec:
    """The planar shape of static geom ``g``: its exact projection for
    spheres, upright or lying capsules, cylinders and boxes, else the disc
    of its planar bounding radius (conservative)."""
    t, s, R = int(model.geom_type[g]), model.geom_size[g], data.geom_xmat[g].reshape(3, 3)
    pos = (float(data.geom_xpos[g, 0]), float(data.geom_xpos[g, 1]))
    az = abs(R[2, 2])
    yaw_axis = math.atan2(R[1, 2], R[0, 2])
    if t == SPHERE or (t in (CAPSULE, CYLINDER) and abs(az - 1.0) < AXIS_TOL):
        return ObstacleSpec(position=pos, radius=float(s[0]))
    if t == CAPSULE and az < AXIS_TOL:
        return ObstacleSpec(position=pos, radius=float(s[0]), shape="capsule",
                            length=float(2.0 * s[1]), yaw=yaw_axis)
    if t == CYLINDER and az < AXIS_TOL:
        return ObstacleSpec(position=pos, shape="box", size=(float(s[1]), float(s[0])),
                            yaw=yaw_axis)
    if t == BOX:
        up = [k for k in range(3) if abs(abs(R[2, k]) - 1.0) < AXIS_TOL]
        if up:  # one local axis vertical: the other two span the footprint
            a, b = [k for k in range(3) if k != up[0]]
            return ObstacleSpec(position=pos, shape="box", size=(float(s[a]), float(s[b])),
                                yaw=math.atan2(R[1, a], R[0, a]))
    return ObstacleSpec(position=pos, radius=extent(model, data, g)[0])
