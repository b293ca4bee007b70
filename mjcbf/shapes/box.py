"""A box obstacle: half extents ``size = [hx, hy]`` [m], rotated by ``yaw``;
in space ``size = [hx, hy, hz]`` and the rotation ``Rz(yaw) R(quat)``.

**Curvature in space.** The distance ``D`` from a point outside a box has the
Hessian ``(I - p_hat p_hat^T - sum_e e e^T) / D`` summed over the box axes
``e`` along which the closest point lies inside the box's extent: 0 in a face
region (one coordinate outside its half extent), ``(I - p_hat p_hat^T - e
e^T) / D`` in an edge region (two outside; ``e`` the edge), ``(I - p_hat
p_hat^T) / D`` at a corner (all three: a point obstacle). The braking row
takes one scalar ``kappa`` times ``I - p_hat p_hat^T``, and its predicted
``dh/dt`` gains ``-(nu / u_max) kappa |v_perp|^2 >= 0`` while approaching, so
a ``kappa`` too large admits unsafe inputs and one too small is conservative.
:meth:`Box.kappa` returns 0 on faces and edges (exact on faces; on an edge
exact for motion across it and conservative otherwise) and ``1 / D`` at
corners (exact).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .base import Shape
from .space import dim_of, document_orientation, matrix_quat, read_orientation, read_vector
from .space import rotation, to_local3


class Box(Shape):
    name = "box"
    fields = ("size", "yaw", "quat")
    dims = (2, 3)

    def parse(self, f, dim: int = 2) -> dict[str, Any]:
        if dim == 2:
            size = f.vec2("size")
        else:
            size = read_vector(f, "size", 3, where=" in a 3-D scene")
        if min(size) <= 0:
            raise f.error("size", f"half extents must be > 0, got {list(size)}")
        if dim == 2:
            return {"size": size, "yaw": f.number("yaw", 0.0)}
        return {"size": size, **read_orientation(f)}

    def check(self, o, dim: int) -> tuple[str, str] | None:
        if len(o.size) != dim:
            return "size", f"needs {dim} half extents in a {dim}-D scene, got {len(o.size)}"
        return None

    def document(self, o) -> dict[str, Any]:
        return {"size": list(o.size), **document_orientation(o)}

    def bounding_radius(self, o) -> float:
        return float(math.hypot(*o.size))

    def signed_distance(self, o, point: np.ndarray) -> float:
        if dim_of(o) == 3:
            local = to_local3(o, point)
        else:
            local = np.array(self.to_local(o, point))
        q = np.abs(local) - np.array(o.size)
        outside = np.linalg.norm(np.maximum(q, 0.0))
        return float(outside + min(float(q.max()), 0.0))

    def add_geom(self, body, o, z: float, **common: Any) -> None:
        if dim_of(o) == 3:
            body.add("geom", type="box", size=list(o.size), quat=matrix_quat(rotation(o)),
                     **common)
            return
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
        if dim_of(o) == 3:
            outside = int(np.count_nonzero(np.abs(to_local3(o, point)) > np.array(o.size)))
            return 1.0 / max(D, 1e-12) if outside == 3 else 0.0  # corner; face or edge
        x, y = self.to_local(o, point)
        ex, ey = o.size
        if abs(x) <= ex or abs(y) <= ey:
            return 0.0                      # face: p_hat constant
        return 1.0 / max(D, 1e-12)          # corner: a point obstacle
