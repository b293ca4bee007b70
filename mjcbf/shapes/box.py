"""A box obstacle: half extents ``size = [hx, hy]`` [m], rotated by ``yaw``."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .base import Shape


class Box(Shape):
    name = "box"
    fields = ("size", "yaw")

    def parse(self, f) -> dict[str, Any]:
        size = f.vec2("size")
        if min(size) <= 0:
            raise f.error("size", f"half extents must be > 0, got {list(size)}")
        return {"size": size, "yaw": f.number("yaw", 0.0)}

    def document(self, o) -> dict[str, Any]:
        return {"size": list(o.size), "yaw": o.yaw}

    def bounding_radius(self, o) -> float:
        return float(math.hypot(*o.size))

    def signed_distance(self, o, point: np.ndarray) -> float:
        local = np.array(self.to_local(o, point))
        q = np.abs(local) - np.array(o.size)
        outside = np.linalg.norm(np.maximum(q, 0.0))
        return float(outside + min(max(q[0], q[1]), 0.0))

    def add_geom(self, body, o, z: float, **common: Any) -> None:
        quat = [math.cos(o.yaw / 2.0), 0.0, 0.0, math.sin(o.yaw / 2.0)]
        body.add("geom", type="box", size=[o.size[0], o.size[1], max(z, 0.5)], quat=quat,
                 **common)

    def polygon(self, o, sides: int = 16) -> list[tuple[float, float]]:
        cx, cy = o.position
        hx, hy = o.size
        c, s = math.cos(o.yaw), math.sin(o.yaw)
        corners = [(hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)]
        return [(cx + c * x - s * y, cy + s * x + c * y) for x, y in corners]

    def outline(self, o) -> np.ndarray:
        return np.asarray(self.polygon(o))

    def extents(self, o) -> tuple[float, float]:
        """Half extents (hx, hy), in [m]."""
        return (float(o.size[0]), float(o.size[1]))

    def kappa(self, o, point: np.ndarray, D: float) -> float:
        x, y = self.to_local(o, point)
        ex, ey = o.size
        if abs(x) <= ex or abs(y) <= ey:
            return 0.0                      # face: p_hat constant
        return 1.0 / max(D, 1e-12)          # corner: a point obstacle
