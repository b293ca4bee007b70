"""A capsule obstacle: end-cap ``radius`` [m], ``length`` between the cap
centres [m], axis rotated by ``yaw``; in space the axis is the local x axis
turned by ``Rz(yaw) R(quat)``, or given directly as ``axis = [x, y, z]``.

**Curvature in space.** Beside its straight part a capsule is a cylinder: the
distance's Hessian is ``(I - p_hat p_hat^T - e e^T) / (D + r)`` (``e`` the
axis), curved about the axis only. As for a box edge (:mod:`.box`),
:meth:`Capsule.kappa` returns 0 there (exact for motion along the axis,
conservative otherwise) and ``1 / (D + r)`` on the end caps (spheres: exact).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .base import Shape
from .space import dim_of, document_orientation, read_orientation, rotation, to_local3


class Capsule(Shape):
    name = "capsule"
    fields = ("radius", "length", "yaw", "quat", "axis")
    dims = (2, 3)

    def parse(self, f, dim: int = 2) -> dict[str, Any]:
        out = {"radius": f.number("radius", positive=True),
               "length": f.number("length", minimum=0.0)}
        if dim == 2:
            return {**out, "yaw": f.number("yaw", 0.0)}
        return {**out, **read_orientation(f, axis=True)}

    def document(self, o) -> dict[str, Any]:
        return {"radius": o.radius, "length": o.length, **document_orientation(o)}

    def bounding_radius(self, o) -> float:
        return o.radius + 0.5 * o.length

    def _local(self, o, point: np.ndarray) -> np.ndarray:
        if dim_of(o) == 3:
            return to_local3(o, point)
        return np.array(self.to_local(o, point))

    def signed_distance(self, o, point: np.ndarray) -> float:
        local = self._local(o, point)
        half = 0.5 * o.length
        closest = np.zeros_like(local)
        closest[0] = min(max(local[0], -half), half)
        return float(np.linalg.norm(local - closest) - o.radius)

    def add_geom(self, body, o, z: float, **common: Any) -> None:
        # MuJoCo capsules lie along local z: rotate z onto the obstacle's x axis.
        if dim_of(o) == 3:
            axis = rotation(o)[:, 0]
            body.add("geom", type="capsule", size=[o.radius, 0.5 * o.length],
                     zaxis=[float(c) for c in axis], **common)
            return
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
        x = float(self._local(o, point)[0])
        half = 0.5 * o.length
        if abs(x) <= half:
            return 0.0                          # straight side (a cylinder in space)
        return 1.0 / max(D + o.radius, 1e-12)   # end cap: disc (sphere) of radius r at the end
