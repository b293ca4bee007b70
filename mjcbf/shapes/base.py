"""What a static obstacle shape must provide.

A shape is stateless: every method takes the obstacle
(:class:`~mjcbf.spec.ObstacleSpec`, duck-typed here so this layer imports
nothing above it) whose ``position`` (x, y) [m], ``yaw`` [rad] and
shape-specific fields (``radius``, ``size``, ``length``) it reads. A shape
whose :attr:`Shape.dims` holds 3 also stands in space: its ``position`` is
(x, y, z), its orientation ``Rz(yaw) R(quat)`` (:mod:`mjcbf.shapes.space`),
and its geometry methods take points (3,).
"""

from __future__ import annotations

import abc
import math
from typing import Any, ClassVar

import numpy as np


class Shape(abc.ABC):
    """One kind of static obstacle.

    Class attributes:
        name: Registry name (``shape = "name"`` in scene files).
        is_disc: The controller may treat the obstacle as a disc of radius
            :meth:`bounding_radius` in its pairwise arrays (exact for discs).
        fields: The scene-file keys of this shape besides ``shape`` and
            ``position`` (for documentation and error messages).
        dims: Dimensions the shape supports (2: the plane; 3: in space, where
            :meth:`parse` is called with ``dim=3``).
    """

    name: ClassVar[str]
    is_disc: ClassVar[bool] = False
    fields: ClassVar[tuple[str, ...]] = ()
    dims: ClassVar[tuple[int, ...]] = (2,)

    # -- scene files ---------------------------------------------------------------

    @abc.abstractmethod
    def parse(self, f) -> dict[str, Any]:
        """Read this shape's keys from the obstacle's :class:`~mjcbf.fields.Fields`;
        returns the ObstacleSpec keyword arguments they set. A shape with 3
        in :attr:`dims` takes a keyword ``dim`` (2 or 3); it is passed only
        for 3-D scenes."""

    def check(self, o, dim: int) -> tuple[str, str] | None:
        """``(field, problem)`` if ``o`` cannot stand in a ``dim``-D scene
        (checked on every compiled world, also for scenes built in code);
        ``None`` if it can. The position's length is checked by the world."""
        return None

    @abc.abstractmethod
    def document(self, o) -> dict[str, Any]:
        """The shape-specific entries of the obstacle's scene document."""

    # -- geometry ------------------------------------------------------------------

    @abc.abstractmethod
    def bounding_radius(self, o) -> float:
        """Radius of the smallest centred disc (sphere, in space) containing
        the obstacle, in [m]."""

    @abc.abstractmethod
    def signed_distance(self, o, point: np.ndarray) -> float:
        """Distance from ``point`` (d,) to the surface, negative inside, in [m]."""

    @abc.abstractmethod
    def add_geom(self, body, o, z: float, **common: Any) -> None:
        """Add the obstacle's MJCF geom to ``body`` (the world body); a planar
        obstacle is centred at height ``z`` [m]; ``common`` holds name,
        position (x, y, z), colour and contact bits."""

    def polygon(self, o, sides: int = 16) -> list[tuple[float, float]]:
        """Counter-clockwise convex polygon containing the obstacle, in [m]
        (ORCA's obstacle; planar obstacles only). Default: the circumscribed
        ``sides``-gon of the bounding disc."""
        cx, cy = o.position
        rad = self.bounding_radius(o) / math.cos(math.pi / sides)
        return [(cx + rad * math.cos(2 * math.pi * k / sides),
                 cy + rad * math.sin(2 * math.pi * k / sides)) for k in range(sides)]

    def outline(self, o) -> np.ndarray:
        """The obstacle's outline (K, 2) for drawing, in [m] (planar obstacles)."""
        return np.asarray(self.polygon(o, 48))

    def kappa(self, o, point: np.ndarray, D: float) -> float:
        """``1 / (D + rho)`` in [1/m]: how fast the direction to the closest
        point turns as ``point`` (2,) moves sideways, with ``D`` the distance
        from ``point`` to that closest point and ``rho`` the boundary's radius
        of curvature there (0 on a face, the cap radius on a round end). The
        braking barrier of a convex obstacle uses it
        (:func:`mjcbf.barriers.h_brake`). In space ``point`` is (3,); where
        the boundary curves in one direction only (a box edge, a cylinder)
        the built-in shapes return 0, the conservative choice (see
        :mod:`mjcbf.shapes.box`)."""
        return 1.0 / max(D, 1e-12)

    # -- helpers -------------------------------------------------------------------

    @staticmethod
    def to_local(o, point: np.ndarray) -> tuple[float, float]:
        """``point`` (2,) in a planar obstacle's frame (yawed, centred), in [m]
        (in space: :func:`mjcbf.shapes.space.to_local3`)."""
        c, s = math.cos(o.yaw), math.sin(o.yaw)
        rx, ry = point[0] - o.position[0], point[1] - o.position[1]
        return c * rx + s * ry, -s * rx + c * ry
