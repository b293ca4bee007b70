"""A disc obstacle (a sphere at the agents' height: sphere-sphere distance =
planar distance); in space, a sphere centred at its 3-element ``position``."""

from __future__ import annotations

from typing import Any

import numpy as np

from .base import Shape


class Disc(Shape):
    name = "disc"
    is_disc = True
    fields = ("radius",)
    dims = (2, 3)

    def parse(self, f, dim: int = 2) -> dict[str, Any]:
        return {"radius": f.number("radius", positive=True)}

    def document(self, o) -> dict[str, Any]:
        return {"radius": o.radius}

    def bounding_radius(self, o) -> float:
        return o.radius

    def signed_distance(self, o, point: np.ndarray) -> float:
        return float(np.linalg.norm(point - np.array(o.position)) - o.radius)

    def add_geom(self, body, o, z: float, **common: Any) -> None:
        body.add("geom", type="sphere", size=[o.radius], **common)

    def outline(self, o) -> np.ndarray:
        a = np.linspace(0.0, 2.0 * np.pi, 64, endpoint=False)
        return np.asarray(o.position) + o.radius * np.stack([np.cos(a), np.sin(a)], axis=1)
