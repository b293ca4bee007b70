"""A capsule obstacle: end-cap ``radius`` [m], ``length`` between the cap
centres [m], axis rotated by ``yaw``."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .base import Shape


class Capsule(Shape):
    name = "capsule"
    fields = ("radius", "length", "yaw")

    def parse(self, f) -> dict[str, Any]:
        return {"radius": f.number("radius", positive=True),
                "length": f.number("length", minimum=0.0), "yaw": f.number("yaw", 0.0)}

    def document(self, o) -> dict[str, Any]:
        return {"radius": o.radius, "length": o.length, "yaw": o.yaw}

    def bounding_radius(self, o) -> float:
        return o.radius + 0.5 * o.length

    def signed_distance(self, o, point: np.ndarray) -> float:
        local = np.array(self.to_local(o, point))
        half = 0.5 * o.length
        closest = np.array([min(max(local[0], -half), half), 0.0])
        return float(np.linalg.norm(local - closest) - o.radius)

    def add_geom(self, body, o, z: float, **common: Any) -> None:
        # MuJoCo capsules lie along local z: rotate z onto the yawed x axis.
        c, s = math.cos(o.yaw), math.sin(o.yaw)
        body.add("geom", type="capsule", size=[o.radius, 0.5 * o.length],
                 zaxis=[c, s, 0.0], **common)

    def outline(self, o) -> np.ndarray:
        half, r = 0.5 * o.length, o.radius
        a = np.linspace(-np.pi / 2, np.pi / 2, 12)
        right = np.stack([half + r * np.cos(a), r * np.sin(a)], axis=1)
        corners = np.concatenate([right, -right])
        c, s = math.cos(o.yaw), math.sin(o.yaw)
        R = np.array([[c, -s], [s, c]])
        return corners @ R.T + np.asarray(o.position)

    def extents(self, o) -> tuple[float, float]:
        """(half length, cap radius), in [m]."""
        return (0.5 * o.length, float(o.radius))

    def kappa(self, o, point: np.ndarray, D: float) -> float:
        x, _ = self.to_local(o, point)
        half = 0.5 * o.length
        if abs(x) <= half:
            return 0.0                          # straight side of the capsule
        return 1.0 / max(D + o.radius, 1e-12)   # end cap: disc of radius r at the end
