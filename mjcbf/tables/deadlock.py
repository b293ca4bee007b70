"""The ``[deadlock]`` table: settings of the deadlock resolution of stalled
agents (the behaviour is :mod:`mjcbf.sim.deadlock`; ``docs/deadlock.md``).

``enabled`` is the one switch; ``scheme`` chooses what a stalled agent does
(a name of :data:`mjcbf.sim.deadlock.SCHEMES`: ``"symmetry"``, the rotation of
its reference input, or ``"right_hand"``, a temporary goal to its right);
``trigger`` chooses how a stall is detected. Every scheme changes only the
reference input ``u_ref``; no field here touches a row of the QP.

Example::

    [deadlock]
    enabled = true
    scheme = "right_hand"
    trigger = "progress"
    stall_time = 2.0          # s
    stall_progress = 0.1      # m
    waypoint_distance = 2.0   # m
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..fields import Fields
from .base import Table

DIRECTIONS = ("right", "left", "random")
"""Values of ``deadlock.direction``."""
TRIGGERS = ("progress", "speed")
"""Values of ``deadlock.trigger``."""
_NAME_CHARS = frozenset("abcdefghijklmnopqrstuvwxyz0123456789_")


@dataclass(frozen=True)
class DeadlockConfig(Table):
    """Deadlock-resolution option.

    Attributes:
        enabled: Turn the option on (a ``[deadlock]`` table alone does not).
        scheme: Name of the scheme (:data:`mjcbf.sim.deadlock.SCHEMES`); an
            unknown name is reported when the run installs it.
        trigger: ``"speed"``: an agent is stalled while slower than
            ``stall_speed``, and the scheme fires after ``stall_time`` of it
            (the option's original rule); ``"progress"``: the scheme fires when
            the agent's distance to its goal fell by less than
            ``stall_progress`` over the last ``stall_time`` (the rule of
            :mod:`mjcbf.sim.stall`, which sees chattering stalls the speed
            rule misses). Either way only outside the goal tolerance.
        stall_speed: Speed rule: an agent slower than this is stalled, in [m/s].
        stall_time: Speed rule: stall duration that fires the scheme;
            progress rule: the progress window, in [s].
        stall_progress: Progress rule: least decrease of the distance to the
            goal over ``stall_time``, in [m].
        hold_time: Symmetry: how long the rotation stays on once fired, in [s].
        angle: Symmetry: rotation of the reference input, in [rad].
        direction: ``"right"``, ``"left"`` or ``"random"`` (seeded per agent):
            the way both schemes turn.
        jitter: Symmetry: relative spread of the per-agent angle, in [0, 1) (seeded).
        alternate: Symmetry: flip an agent's turning direction at each new trigger.
        growth: Symmetry: factor on the hold time of each new trigger of an agent (>= 1).
        max_hold: Symmetry: upper bound on the hold time, in [s].
        waypoint_distance: Right-hand rule: distance from the agent to its
            temporary goal, in [m].
        waypoint_angle: Right-hand rule: angle from the goal direction to the
            temporary goal's direction, toward ``direction``, in [rad].
        waypoint_timeout: Right-hand rule: the temporary goal is dropped after
            this long even if not reached, in [s]; also the longest a parked
            agent yields to one blocked agent.
        yield_distance: Parked agents within this distance of a blocked
            agent step off its path (:mod:`mjcbf.sim.deadlock_yield`), in
            [m] (default 3); 0 turns yielding off. Planar scenes only.
        yield_margin: How far beyond the inflated radii a yielding agent
            clears the blocked agent's path, in [m].
        yield_room: A parked agent that only crowds the blocked agent's
            path (its inflated disc clear of the path, but within
            ``yield_margin``) steps aside only where its temporary goal is
            free: no other agent's inflated disc, where it stands,
            overlapping its own there; one that blocks the path yields
            regardless (default true; false: every such agent yields, the
            previous rule).
        yield_moving: Two blocked agents that block each other (each within
            ``yield_distance`` and near the other's path) settle it by
            index: the higher one steps off the lower one's path until it
            has passed (default false).
    """

    enabled: bool = False
    scheme: str = "symmetry"
    trigger: str = "speed"
    stall_speed: float = 0.1
    stall_time: float = 2.0
    stall_progress: float = 0.1
    hold_time: float = 1.5
    angle: float = 0.6
    direction: str = "right"
    jitter: float = 0.2
    alternate: bool = True
    growth: float = 2.0
    max_hold: float = 12.0
    waypoint_distance: float = 2.0
    waypoint_angle: float = math.pi / 2
    waypoint_timeout: float = 4.0
    yield_distance: float = 3.0
    yield_margin: float = 0.2
    yield_room: bool = True
    yield_moving: bool = False

    @classmethod
    def from_fields(cls, f: Fields) -> DeadlockConfig:
        """Validate a ``[deadlock]`` table; defaults fill the keys it lacks."""
        d = cls()
        scheme = f.string("scheme", d.scheme)
        if not scheme or not set(scheme) <= _NAME_CHARS:
            raise f.error("scheme", f"must be a scheme name (lower-case letters, digits, _), "
                                    f"got {scheme!r}")
        cfg = cls(
            enabled=f.boolean("enabled", False),
            scheme=scheme,
            trigger=f.string("trigger", d.trigger, choices=TRIGGERS),
            stall_speed=f.number("stall_speed", d.stall_speed, positive=True),
            stall_time=f.number("stall_time", d.stall_time, positive=True),
            stall_progress=f.number("stall_progress", d.stall_progress, positive=True),
            hold_time=f.number("hold_time", d.hold_time, positive=True),
            angle=f.number("angle", d.angle, minimum=-math.pi, maximum=math.pi),
            direction=f.string("direction", d.direction, choices=DIRECTIONS),
            jitter=f.number("jitter", d.jitter, minimum=0.0, maximum=0.999),
            alternate=f.boolean("alternate", d.alternate),
            growth=f.number("growth", d.growth, minimum=1.0),
            max_hold=f.number("max_hold", d.max_hold, positive=True),
            waypoint_distance=f.number("waypoint_distance", d.waypoint_distance,
                                       positive=True, maximum=1.0e3),
            waypoint_angle=f.number("waypoint_angle", d.waypoint_angle, minimum=0.0,
                                    maximum=math.pi),
            waypoint_timeout=f.number("waypoint_timeout", d.waypoint_timeout, positive=True),
            yield_distance=f.number("yield_distance", d.yield_distance, minimum=0.0,
                                    maximum=1.0e3),
            yield_margin=f.number("yield_margin", d.yield_margin, minimum=0.0, maximum=1.0e3),
            yield_moving=f.boolean("yield_moving", d.yield_moving),
            yield_room=f.boolean("yield_room", d.yield_room),
        )
        f.finish()
        return cfg


__all__ = ["DIRECTIONS", "TRIGGERS", "DeadlockConfig"]
