"""The ``[record]`` table: how much of the trajectory a run stores.

``every`` [1] keeps every n-th step of the trajectory, ``dtype``
["float64"] stores it as float32 or float64, ``clearance_every`` [1]
computes ``min_clearance`` every n-th step only (it is then sampled; MuJoCo
contacts are still counted every step, so ``collisions`` stays exact).

Example::

    [record]
    every = 10
    dtype = "float32"
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..fields import Fields
from .base import Table

RECORD_DTYPES = {"float32": np.float32, "float64": np.float64}


@dataclass(frozen=True)
class RecordConfig(Table):
    """Recording settings of a run.

    Attributes:
        every: Keep every n-th step of the trajectory (>= 1).
        dtype: Storage type of the trajectory, ``"float32"`` or ``"float64"``.
        clearance_every: Compute ``min_clearance`` every n-th step (>= 1).
    """

    every: int = 1
    dtype: str = "float64"
    clearance_every: int = 1

    @classmethod
    def from_fields(cls, f: Fields) -> "RecordConfig":
        """Validate ``[record]``: ``every``, ``dtype``, ``clearance_every``."""
        every = f.integer("every", 1, minimum=1)
        dtype = f.string("dtype", "float64", choices=RECORD_DTYPES)
        clearance_every = f.integer("clearance_every", 1, minimum=1)
        f.finish()
        return cls(every=every, dtype=dtype, clearance_every=clearance_every)


def record_settings(scene: Any) -> tuple[int, type, int]:
    """``(every, dtype, clearance_every)`` of a scene's ``[record]`` table
    (``(1, float64, 1)`` without one)."""
    rec = scene.table("record")
    return (int(rec.every), RECORD_DTYPES[rec.dtype], int(rec.clearance_every))


__all__ = ["RecordConfig", "RECORD_DTYPES", "record_settings"]
