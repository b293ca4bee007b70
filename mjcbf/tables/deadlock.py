"""The ``[deadlock]`` table: settings of the symmetry breaking of stalled
agents (the behaviour is :mod:`mjcbf.sim.deadlock`).

Example::

    [deadlock]
    enabled = true
    stall_speed = 0.1    # m/s
    stall_time = 2.0     # s
    angle = 0.5          # rad
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..fields import Fields
from .base import Table

DIRECTIONS = ("right", "left", "random")


@dataclass(frozen=True)
class DeadlockConfig(Table):
    """Symmetry-breaking option.

    Attributes:
        enabled: Turn the option on (a ``[deadlock]`` table alone does not).
        stall_speed: An agent slower than this is stalled, in [m/s].
        stall_time: Stall duration that triggers the rotation, in [s].
        hold_time: How long the rotation stays on once triggered, in [s].
        angle: Rotation of the reference input, in [rad].
        direction: ``"right"``, ``"left"`` or ``"random"`` (seeded per agent).
        jitter: Relative spread of the per-agent angle, in [0, 1) (seeded).
        alternate: Flip an agent's turning direction at each new trigger.
        growth: Factor on the hold time of each new trigger of an agent (>= 1).
        max_hold: Upper bound on the hold time, in [s].
    """

    enabled: bool = False
    stall_speed: float = 0.1
    stall_time: float = 2.0
    hold_time: float = 1.5
    angle: float = 0.6
    direction: str = "right"
    jitter: float = 0.2
    alternate: bool = True
    growth: float = 2.0
    max_hold: float = 12.0

    @classmethod
    def from_fields(cls, f: Fields) -> "DeadlockConfig":
        """Validate a ``[deadlock]`` table; defaults fill the keys it lacks."""
        d = cls()
        cfg = cls(
            enabled=f.boolean("enabled", False),
            stall_speed=f.number("stall_speed", d.stall_speed, positive=True),
            stall_time=f.number("stall_time", d.stall_time, positive=True),
            hold_time=f.number("hold_time", d.hold_time, positive=True),
            angle=f.number("angle", d.angle, minimum=-math.pi, maximum=math.pi),
            direction=f.string("direction", d.direction, choices=DIRECTIONS),
            jitter=f.number("jitter", d.jitter, minimum=0.0, maximum=0.999),
            alternate=f.boolean("alternate", d.alternate),
            growth=f.number("growth", d.growth, minimum=1.0),
            max_hold=f.number("max_hold", d.max_hold, positive=True),
        )
        f.finish()
        return cfg


__all__ = ["DeadlockConfig", "DIRECTIONS"]
