"""Obstacles in space: 3-D vectors of scene files and obstacle orientations.

A 3-D obstacle (in a scene whose vehicles move in space, ``Vehicle.dim = 3``)
has a 3-element ``position`` and is turned by ``yaw`` (about z, in [rad]) or
by a unit quaternion ``quat = [w, x, y, z]`` (MuJoCo's order), not both; a
capsule may instead give ``axis = [x, y, z]``, the direction of its axis
(the capsule's local x axis, as in the plane). The spec stores ``yaw`` and
``quat`` and the rotation is ``Rz(yaw) R(quat)`` (one of the two is the
identity when read from a file).
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from ..fields import kind_of

IDENTITY = (1.0, 0.0, 0.0, 0.0)
"""The identity quaternion (w, x, y, z)."""

_COUNT = {2: "two", 3: "three", 4: "four"}
_NAMES = {2: "[x, y]", 3: "[x, y, z]", 4: "[w, x, y, z]"}


def dim_of(o) -> int:
    """Dimension of an obstacle: the length of its ``position`` (2 or 3)."""
    return len(o.position)


def read_vector(f, key: str, n: int, default: Sequence[float] | None = None,
                where: str = "") -> tuple[float, ...]:
    """Read ``key`` of the Fields ``f`` as a list of ``n`` finite numbers.

    Args:
        f: The table's :class:`~mjcbf.fields.Fields`.
        key: The key.
        n: Number of entries (2, 3 or 4).
        default: Value when the key is absent (``None``: the key is required).
        where: Appended to the error message (``" in a 3-D scene"``).

    Raises:
        SceneError: One line naming ``path.key``.
    """
    if not f.has(key):
        if default is None:
            raise f.error(key, "is required")
        return tuple(float(c) for c in default)
    value = f.raw(key)
    want = f"a list of {_COUNT.get(n, n)} numbers {_NAMES.get(n, '')}".rstrip()
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise f.error(key, f"must be {want}{where}, got {kind_of(value)}")
    for c in value:
        if isinstance(c, bool) or not isinstance(c, (int, float)):
            raise f.error(key, f"must be {want}, got an element {kind_of(c)}")
        if not math.isfinite(c):
            raise f.error(key, f"must be finite, got {c}")
    return tuple(float(c) for c in value)


def quat_matrix(q: Sequence[float]) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion ``q = (w, x, y, z)``."""
    w, x, y, z = (float(c) for c in q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def yaw_matrix(yaw: float) -> np.ndarray:
    """Rotation (3, 3) about z by ``yaw`` [rad]."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation(o) -> np.ndarray:
    """The obstacle's rotation (3, 3), local to world: ``Rz(yaw) R(quat)``."""
    return yaw_matrix(o.yaw) @ quat_matrix(o.quat)


def matrix_quat(R: np.ndarray) -> list[float]:
    """A unit quaternion [w, x, y, z] of the rotation matrix ``R`` (3, 3)."""
    q = np.empty(4)
    tr = float(np.trace(R))
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q[:] = (0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s,
                (R[1, 0] - R[0, 1]) / s)
    else:
        k = int(np.argmax(np.diag(R)))
        i, j = (k + 1) % 3, (k + 2) % 3
        s = 2.0 * math.sqrt(max(1.0 + R[k, k] - R[i, i] - R[j, j], 1e-300))
        q[0] = (R[j, i] - R[i, j]) / s
        q[1 + k] = 0.25 * s
        q[1 + i] = (R[i, k] + R[k, i]) / s
        q[1 + j] = (R[j, k] + R[k, j]) / s
    return [float(c) for c in q / np.linalg.norm(q)]


def axis_quat(axis: Sequence[float]) -> tuple[float, ...]:
    """The shortest rotation (w, x, y, z) taking the x axis onto unit ``axis`` (3,)."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    c = float(a[0])                      # cos of the angle between x and a
    if c < -1.0 + 1e-12:                 # opposite: half a turn about z
        return (0.0, 0.0, 0.0, 1.0)
    # q = (1 + c, x cross a) normalised; x cross a = (0, -a_z, a_y).
    q = np.array([1.0 + c, 0.0, -a[2], a[1]])
    return tuple(float(v) for v in q / np.linalg.norm(q))


def read_orientation(f, axis: bool = False) -> dict[str, Any]:
    """``yaw`` and ``quat`` of a 3-D obstacle (spec keyword arguments).

    Reads ``yaw`` [rad], ``quat`` [w, x, y, z] (normalised; must not be 0)
    and, with ``axis``, the capsule's ``axis`` [x, y, z]; at most one of them.
    """
    given = [k for k in (("yaw", "quat", "axis") if axis else ("yaw", "quat")) if f.has(k)]
    if len(given) > 1:
        raise f.error(given[1], f"give {' or '.join(given)}, not both")
    yaw = f.number("yaw", 0.0)
    quat = IDENTITY
    if f.has("quat"):
        q = np.array(read_vector(f, "quat", 4))
        if np.linalg.norm(q) < 1e-9:
            raise f.error("quat", f"must be a nonzero quaternion, got {q.tolist()}")
        quat = tuple(float(c) for c in q / np.linalg.norm(q))
    if axis and f.has("axis"):
        a = np.array(read_vector(f, "axis", 3))
        if np.linalg.norm(a) < 1e-9:
            raise f.error("axis", f"must be a nonzero direction, got {a.tolist()}")
        quat = axis_quat(a)
    return {"yaw": yaw, "quat": quat}


def document_orientation(o) -> dict[str, Any]:
    """``yaw`` and, in 3-D, ``quat`` of an obstacle's scene document."""
    if dim_of(o) == 2:
        return {"yaw": o.yaw}
    if tuple(o.quat) == IDENTITY:
        return {"yaw": o.yaw}
    if o.yaw == 0.0:
        return {"quat": list(o.quat)}
    return {"quat": matrix_quat(rotation(o))}


def to_local3(o, point: np.ndarray) -> np.ndarray:
    """``point`` (3,) in the obstacle's frame (rotated, centred), in [m]."""
    return rotation(o).T @ (np.asarray(point, dtype=float) - np.asarray(o.position))


__all__ = ["IDENTITY", "axis_quat", "dim_of", "document_orientation", "matrix_quat",
           "quat_matrix", "read_orientation", "read_vector", "rotation", "to_local3",
           "yaw_matrix"]
