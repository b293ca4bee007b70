"""Symmetry breaking for stalled agents (the optional ``[deadlock]`` table).

Symmetric scenes (a doorway, the circle swap) can stall CBF-VO agents the way
they stall ORCA: every agent's QP answers "stop" and the situation stays
symmetric. With the option on, an agent that has been slower than
``stall_speed`` for ``stall_time`` while outside its goal tolerance gets its
*reference input* rotated by a small angle for ``hold_time``:

    u_ref' = Rot(s_i * angle_i) u_ref

``s_i = -1`` for ``direction = "right"`` (clockwise: every agent veers to its
right, which turns a head-on swap into a roundabout), ``+1`` for ``"left"``, or a
seeded random sign per agent for ``"random"``; ``angle_i = angle (1 + jitter
w_i)`` with ``w_i`` uniform in [-1, 1] drawn once from the scene's seed, so
identical agents do not react identically and runs are reproducible. With
``alternate = true`` (default) the sign flips at each new trigger of the same
agent, and each new trigger holds the rotation ``growth`` times longer than
the previous one (up to ``max_hold``): an agent pressed against a wall face
sweeps left, then right twice as far, and so on, until it finds the opening;
for a symmetric head-on stall the first turn usually suffices.

It **never touches the safety rows**: only ``u_ref`` in the QP's objective
changes, the braking-CBF, VO, speed and input rows are built as before, so
every safety property of the controller is kept. It is installed by wrapping
each group's ``Vehicle.reference`` (:func:`install`, called from
:func:`mjcbf.sim.run` after the controller is made).

Example::

    [deadlock]
    enabled = true
    stall_speed = 0.1    # m/s
    stall_time = 2.0     # s
    angle = 0.5          # rad
"""

from __future__ import annotations

import numpy as np

from ..spec import Scene
from ..tables.deadlock import DIRECTIONS, DeadlockConfig  # noqa: F401  (the [deadlock] table)


def config_of(scene: Scene) -> DeadlockConfig:
    """The scene's option (disabled when the table is absent)."""
    return scene.table("deadlock")  # type: ignore[return-value]


class SymmetryBreaker:
    """The stall rotation of one vehicle group's reference inputs, a
    reference filter of the controller
    (:attr:`mjcbf.controllers.base.Controller.reference_filters`).

    Args:
        vehicle: The group's vehicle.
        index: Scene indices of the group's agents (k,).
        controlled: Positions within the group of its controlled agents.
        goal_tolerance: Per-agent goal tolerance (k,), in [m].
        config: The option.
        rng: Seeded generator for the signs and angle jitter.

    Attributes:
        triggers: Number of times a rotation was switched on.
        active_steps: Agent-steps with a rotated reference.
    """

    def __init__(self, vehicle, index: np.ndarray, controlled: np.ndarray,
                 goal_tolerance: np.ndarray, config: DeadlockConfig, rng: np.random.Generator):
        self.vehicle = vehicle
        self.index = np.asarray(index)
        self.controlled = np.asarray(controlled)
        self.tol = np.asarray(goal_tolerance, dtype=float)
        self.config = config
        k = len(self.index)
        if config.direction == "random":
            sign = rng.choice([-1.0, 1.0], size=k)
        else:
            sign = np.full(k, -1.0 if config.direction == "right" else 1.0)
        self.theta = sign * config.angle * (1.0 + config.jitter * rng.uniform(-1.0, 1.0, k))
        self.stalled_for = np.zeros(k)
        self.hold_left = np.zeros(k)
        self.fired = np.zeros(k, dtype=bool)
        self.count = np.zeros(k)
        self.triggers = 0
        self.active_steps = 0

    def _rows(self, n: int) -> np.ndarray | None:
        """Group positions of the rows a ``reference`` call was given."""
        if n == len(self.index):
            return np.arange(n)
        if n == len(self.controlled):
            return self.controlled
        return None

    def __call__(self, X: np.ndarray, goals: np.ndarray, dt: float, U: np.ndarray
                 ) -> np.ndarray:
        """The reference inputs ``U`` (k, nu) of the group's state ``X``, rotated
        for the agents that are stalled."""
        rows = self._rows(X.shape[0])
        if rows is None or U.shape[1] != 2:
            return U
        p, v, _, _ = self.vehicle.point_dynamics(X)
        speed = np.linalg.norm(v, axis=1)
        away = np.linalg.norm(goals - p, axis=1) > self.tol[rows]
        stalled = away & (speed < self.config.stall_speed)
        self.stalled_for[rows] = np.where(stalled, self.stalled_for[rows] + dt, 0.0)
        fire = (self.stalled_for[rows] >= self.config.stall_time) & (self.hold_left[rows] <= 0)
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
            self.stalled_for[hit] = 0.0
        on = (self.hold_left[rows] > 0) & away
        self.hold_left[rows] = np.maximum(self.hold_left[rows] - dt, 0.0)
        if not np.any(on):
            return U
        self.active_steps += int(on.sum())
        th = self.theta[rows][on]
        c, s = np.cos(th), np.sin(th)
        u = U[on]
        U = U.copy()
        U[on] = np.stack([c * u[:, 0] - s * u[:, 1], s * u[:, 0] + c * u[:, 1]], axis=1)
        return U


def install(controller, scene: Scene) -> list[SymmetryBreaker]:
    """Filter every group's reference inputs if the scene enables the option.

    Sets ``controller.symmetry_breakers`` (empty when disabled) and returns it.
    The rotation only changes ``u_ref``; it does not see or change any row.
    """
    cfg = config_of(scene)
    out: list[SymmetryBreaker] = []
    if cfg.enabled:
        world = controller.world
        rng = np.random.default_rng([scene.seed, 0x5EED])
        for g in world.groups:
            controlled = np.nonzero(~world.passive[g.index])[0]
            tol = np.array([world.params[i].goal_tolerance for i in g.index])
            out.append(SymmetryBreaker(g.vehicle, g.index, controlled, tol, cfg, rng))
            controller.reference_filters[len(out) - 1] = out[-1]
    controller.symmetry_breakers = out
    return out
