"""Static obstacle shapes, registered by name (``shape = "..."`` in scene files).

Everything mjcbf knows about a shape lives in its module: how a scene file
describes it, its MJCF geom, signed distance, bounding radius, the polygon
ORCA and plots use, and the curvature term of the braking barrier. A new
shape is one module with a :class:`~mjcbf.shapes.base.Shape` subclass,
registered here or through the ``mjcbf.shapes`` entry-point group.
"""

from __future__ import annotations

from ..registry import Registry
from .base import Shape

SHAPES: Registry[type[Shape]] = Registry(
    "obstacle shape", "mjcbf.shapes",
    {"disc": "mjcbf.shapes.disc:Disc", "box": "mjcbf.shapes.box:Box",
     "capsule": "mjcbf.shapes.capsule:Capsule"},
    field="shape")


def shape_of(obstacle) -> Shape:
    """The :class:`Shape` instance describing ``obstacle`` (an ObstacleSpec)."""
    return SHAPES.get(obstacle.shape)()


__all__ = ["SHAPES", "Shape", "shape_of"]
