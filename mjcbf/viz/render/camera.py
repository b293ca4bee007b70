"""The camera of every video: top-down, framing the whole scene."""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from ...world import World, scene_extent


@dataclass(frozen=True)
class TopCamera:
    """A top-down perspective camera (x right, y up in the image).

    Attributes:
        center: Point looked at (x, y, z), in [m].
        distance: Height of the camera above ``center``, in [m].
        fovy: Vertical field of view, in [deg] (MuJoCo's free camera uses
            ``model.vis.global_.fovy``).
        size: Frame (width, height), in [px].
    """

    center: np.ndarray
    distance: float
    fovy: float
    size: tuple[int, int]

    @classmethod
    def framing(cls, world: World, size: tuple[int, int], margin: float = 1.15) -> "TopCamera":
        """Frame every start, goal and obstacle of ``world.scene`` for ``size``."""
        lo, hi = scene_extent(world.scene)
        w, h = size
        aspect = w / h
        fovy = float(world.model.vis.global_.fovy)
        c = 0.5 * (lo + hi)
        half = 0.5 * (hi - lo) * margin
        half_y = max(half[1], half[0] / aspect, 1.0)
        z = float(world.radius.max())  # the plane of the agents' centres
        dist = half_y / math.tan(math.radians(fovy) / 2.0)
        return cls(np.array([c[0], c[1], z]), dist, fovy, (int(w), int(h)))

    def mjv_camera(self) -> mujoco.MjvCamera:
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = self.center
        cam.distance = self.distance
        cam.azimuth = 90.0    # image up = +y
        cam.elevation = -90.0  # straight down
        return cam

    def project(self, xy: np.ndarray, z: float | None = None) -> np.ndarray:
        """Pixel coordinates (column, row) (..., 2) of world points (..., 2) at height ``z``.

        Row 0 is the top of the image; ``z`` defaults to the agents' plane.
        """
        xy = np.asarray(xy, dtype=float)
        z = self.center[2] if z is None else z
        depth = self.distance - (z - self.center[2])
        w, h = self.size
        scale = (h / 2.0) / (depth * math.tan(math.radians(self.fovy) / 2.0))  # [px/m]
        col = w / 2.0 + (xy[..., 0] - self.center[0]) * scale
        row = h / 2.0 - (xy[..., 1] - self.center[1]) * scale
        return np.stack([col, row], axis=-1)


__all__ = ["TopCamera"]
