"""The ``[sampling]`` table: parameters of the sampling baselines VO, RVO and
OVVO (the methods are :mod:`mjcbf.controllers.sampling`).

Example::

    [sampling]
    samples = 500
    k_tp = 2.0
"""

from __future__ import annotations

from dataclasses import dataclass

from ..fields import Fields
from .base import Table


@dataclass(frozen=True)
class SamplingConfig(Table):
    """Parameters of the sampling baselines (scene table ``[sampling]``).

    Attributes:
        samples: Admissible velocities sampled per agent and step.
        k_tp: OVVO weight of the clearance/pass-time term (dimensionless).
        k_vd: OVVO weight of the desired-velocity term, in [s/m].
        c1: OVVO exponent of the clearance ``d_v``.
        c2: OVVO exponent of the pass time ``t_p``.
        min_clearance: Lower clamp of ``d_v``, in [m].
        min_pass_time: Lower clamp of ``t_p``, in [s].
    """

    samples: int = 250
    k_tp: float = 2.0
    k_vd: float = 1.0
    c1: float = 1.0
    c2: float = 1.0
    min_clearance: float = 0.01
    min_pass_time: float = 1e-3

    @classmethod
    def from_fields(cls, f: Fields) -> "SamplingConfig":
        """Validate a ``[sampling]`` table."""
        d = cls()
        cfg = cls(
            samples=f.integer("samples", d.samples, minimum=1, maximum=100_000),
            k_tp=f.number("k_tp", d.k_tp, minimum=0.0),
            k_vd=f.number("k_vd", d.k_vd, minimum=0.0),
            c1=f.number("c1", d.c1, minimum=0.0),
            c2=f.number("c2", d.c2, minimum=0.0),
            min_clearance=f.number("min_clearance", d.min_clearance, positive=True),
            min_pass_time=f.number("min_pass_time", d.min_pass_time, positive=True),
        )
        f.finish()
        return cfg


__all__ = ["SamplingConfig"]
