"""Deadlock resolution for stalled agents (the optional ``[deadlock]`` table;
``docs/deadlock.md``).

Symmetric scenes (a doorway, the circle swap, a head-on crossing) can stall
CBF-VO agents the way they stall ORCA: every agent's QP answers "stop" (or a
creep that chatters between ``+-u_max``) and the situation stays symmetric.
With ``[deadlock] enabled = true`` every vehicle group gets a *reference
filter* (:attr:`mjcbf.controllers.base.Controller.reference_filters`) of the
scheme ``[deadlock] scheme`` names in :data:`SCHEMES`:

* ``"symmetry"`` (default, :class:`SymmetryBreaker`): the stalled agent's
  reference input is rotated by a small seeded angle for a while, a
  perturbation of the nominal input in the spirit of the deadlock
  perturbation of Wang, Ames and Egerstedt, "Safety barrier certificates for
  collisions-free multirobot systems", IEEE Transactions on Robotics 33(3),
  2017;
* ``"right_hand"`` (:class:`mjcbf.sim.deadlock_right_hand.RightHandRule`): the
  stalled agent steers to a temporary goal on its right until it reaches it,
  the right-hand rule of Zhou, Wang, Bandyopadhyay and Schwager, "Fast,
  on-line collision avoidance for dynamic vehicles using buffered Voronoi
  cells", IEEE Robotics and Automation Letters 2(2), 2017.

A scheme **never touches the safety rows**: it changes only ``u_ref`` in the
QP's objective; the braking-CBF, guard, VO, speed and input rows are built
from the state as before, so every safety property of the controller is
kept. Other packages add schemes through the ``mjcbf.deadlock_schemes``
entry-point group (``factory(world, group, config, rng) -> filter``).

The symmetry breaker, in detail: an agent whose stall trigger fires
(:class:`~mjcbf.sim.deadlock_common.StallTrigger`: slower than
``stall_speed`` for ``stall_time``, or with ``trigger = "progress"`` less
than ``stall_progress`` of progress toward its goal over ``stall_time``)
while outside its goal tolerance gets for ``hold_time``

    u_ref' = Rot(s_i * angle_i) u_ref

``s_i = -1`` for ``direction = "right"`` (clockwise: every agent veers to its
right, which turns a head-on swap into a roundabout), ``+1`` for ``"left"``, or a
seeded random sign per agent for ``"random"``; ``angle_i = angle (1 + jitter
w_i)`` with ``w_i`` uniform in [-1, 1] drawn once from the scene's seed, so
identical agents do not react identically and runs are reproducible. With
``alternate = true`` (default) the sign flips at each new trigger of the same
agent, and each new trigger holds the rotation ``growth`` times longer than
the previous one (up to ``max_hold``): an agent pressed against a wall face
sweeps left, then right twice as far, and so on, until it finds the opening.
For a vehicle whose input is not its reference point's acceleration (cars:
``(tan phi, a)``), rotating the input pair would mix steering and
acceleration; there the *goal direction* is rotated by the same angle and
the vehicle's own reference law steers toward it.

Example::

    [deadlock]
    enabled = true
    scheme = "symmetry"
    stall_speed = 0.1    # m/s
    stall_time = 2.0     # s
    angle = 0.5          # rad
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..errors import MjcbfError
from ..registry import Registry
from ..spec import Scene
from ..tables.deadlock import DIRECTIONS, TRIGGERS, DeadlockConfig  # noqa: F401
from .deadlock_yield import Yielding
from .deadlock_common import RedirectedReference, SchemeFilter, StallTrigger, rotate, turn_signs

SchemeFactory = Callable[..., SchemeFilter]
"""``factory(world, group, config, rng) -> filter`` of one vehicle group."""

SCHEMES: Registry[SchemeFactory] = Registry(
    "deadlock scheme", "mjcbf.deadlock_schemes",
    {"symmetry": "mjcbf.sim.deadlock:SymmetryBreaker.for_group",
     "right_hand": "mjcbf.sim.deadlock_right_hand:RightHandRule.for_group"},
    field="deadlock.scheme")
"""Deadlock-resolution schemes by ``[deadlock] scheme`` name."""


def config_of(scene: Scene) -> DeadlockConfig:
    """The scene's option (disabled when the table is absent)."""
    return scene.table("deadlock")  # type: ignore[return-value]


class SymmetryBreaker(SchemeFilter):
    """The stall rotation of one vehicle group's reference inputs (module
    docstring). Arguments and counters: :class:`SchemeFilter`."""

    def __init__(self, vehicle, index: np.ndarray, controlled: np.ndarray,
                 goal_tolerance: np.ndarray, config: DeadlockConfig, rng: np.random.Generator):
        super().__init__(vehicle, index, controlled, goal_tolerance, config, rng)
        k = len(self.index)
        sign = turn_signs(config.direction, k, rng)
        self.theta = sign * config.angle * (1.0 + config.jitter * rng.uniform(-1.0, 1.0, k))
        self.trigger = StallTrigger(k, config)
        self.hold_left = np.zeros(k)
        self.fired = np.zeros(k, dtype=bool)
        self.count = np.zeros(k)
        self.redirect = RedirectedReference(vehicle)

    @property
    def stalled_for(self) -> np.ndarray:
        """Speed rule: how long each agent has been slow, in [s]."""
        return self.trigger.stalled_for

    def __call__(self, X: np.ndarray, goals: np.ndarray, dt: float, U: np.ndarray
                 ) -> np.ndarray:
        """The reference inputs ``U`` (k, nu) of the group's state ``X``, rotated
        for the agents that are stalled."""
        rows = self._rows(X.shape[0])
        if rows is None:
            return U
        p, v, a, B = self.vehicle.point_dynamics(X)
        accel_input = U.shape[1] == 2 and np.allclose(a, 0.0) and np.allclose(B, np.eye(2))
        speed = np.linalg.norm(v, axis=1)
        dist = np.linalg.norm(goals - p, axis=1)
        away = dist > self.tol[rows]
        ready = self.trigger.update(rows, speed, dist, away, dt)
        fire = ready & (self.hold_left[rows] <= 0)
        if np.any(fire):
            hit = rows[fire]
            self.triggers += int(fire.sum())
            if self.config.alternate:
                # The first trigger turns the configured way, later ones alternate.
                self.theta[hit] = np.where(self.fired[hit], -self.theta[hit], self.theta[hit])
            self.fired[hit] = True
            hold = self.config.hold_time * self.config.growth ** self.count[hit]
            self.hold_left[hit] = np.minimum(hold, max(self.config.max_hold,
                                                       self.config.hold_time))
            self.count[hit] += 1
            self.trigger.reset(hit)
        on = (self.hold_left[rows] > 0) & away
        self.hold_left[rows] = np.maximum(self.hold_left[rows] - dt, 0.0)
        if not np.any(on):
            self.redirect.idle()
            return U
        self.active_steps += int(on.sum())
        th = self.theta[rows][on]
        U = U.copy()
        if accel_input:
            U[on] = rotate(U[on], th)
            return U
        turned = np.array(goals, dtype=float)
        turned[on] = p[on] + rotate(goals[on] - p[on], th)
        U[on] = self.redirect(X, turned, dt, on)[on]
        return U


def install(controller, scene: Scene) -> list[SchemeFilter]:
    """Filter every group's reference inputs if the scene enables the option.

    Sets ``controller.deadlock_filters`` (and its older name
    ``controller.symmetry_breakers``; empty when disabled) and returns it.
    A filter only changes ``u_ref``; it does not see or change any row.

    Raises:
        MjcbfError: ``deadlock.scheme: unknown deadlock scheme ...`` (checked
            whether or not the option is enabled).
    """
    cfg = config_of(scene)
    try:
        factory = SCHEMES.get(cfg.scheme)
    except MjcbfError as exc:   # (name the scene file, as its other fields' errors do)
        raise MjcbfError(f"{scene.source}: {exc}") from None
    out: list[SchemeFilter] = []
    if cfg.enabled:
        rng = np.random.default_rng([scene.seed, 0x5EED])
        world = controller.world
        for gi, g in enumerate(world.groups):
            f = factory(world, gi, cfg, rng)
            if cfg.yield_distance > 0 and world.dim == 2:
                infl = 1.0 + world.param_array("inflation")[g.index]
                f = Yielding(f, world.radius[g.index] * infl, f.tol, cfg)
            out.append(f)
            controller.reference_filters[gi] = f
    controller.deadlock_filters = out
    controller.symmetry_breakers = out
    return out


__all__ = ["SCHEMES", "DeadlockConfig", "SymmetryBreaker", "config_of", "install"]
