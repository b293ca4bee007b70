"""A method that tracks each vehicle's own reference law and avoids nothing:
one module with a ``make(world) -> Controller`` factory."""

from __future__ import annotations

from mjcbf.controllers.base import Controller


class Straight(Controller):
    name = "straight"

    def compute(self, data):
        states, _, _ = self.observe(data)
        dt = self.world.scene.timestep
        return [self.reference(gi, X, self.world.goal[g.index], dt)[rows]
                for gi, (g, X, rows) in enumerate(zip(self.world.groups, states,
                                                      self.controlled_rows))]


def make(world) -> Straight:
    return Straight(world)
