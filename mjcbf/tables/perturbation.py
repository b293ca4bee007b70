"""The ``[perturbation]`` table: levels of the perturbations of a run (the
behaviour is :mod:`mjcbf.sim.perturbation`); every level defaults to "off".

Example::

    [perturbation]
    position_noise = 0.05     # std of Gaussian noise on observed positions, in [m]
    velocity_noise = 0.05     # std of Gaussian noise on observed velocities, in [m/s]
    delay_steps = 2           # commands act this many control steps late
    disturbance_force = 0.5   # std of a random force on each agent body, per axis, in [N]
    mass_scale = 1.3          # true mass / the mass the controller assumes
    seed = 7                  # default: the scene's seed
"""

from __future__ import annotations

from dataclasses import dataclass

from ..fields import Fields
from .base import Table


@dataclass(frozen=True)
class Perturbation(Table):
    """Levels of every perturbation (all zero / one = off).

    Attributes:
        position_noise: Std of the noise on observed positions, in [m].
        velocity_noise: Std of the noise on observed velocities, in [m/s].
        delay_steps: Control delay, in steps (>= 0).
        disturbance_force: Std of each component of the random force on each
            controlled agent's body, in [N].
        mass_scale: True mass over nominal mass (> 0).
        seed: Seed of the perturbations' random generator (``None``: the
            scene's seed).
    """

    position_noise: float = 0.0
    velocity_noise: float = 0.0
    delay_steps: int = 0
    disturbance_force: float = 0.0
    mass_scale: float = 1.0
    seed: int | None = None

    @property
    def active(self) -> bool:
        """Whether any perturbation is switched on."""
        return bool(self.position_noise or self.velocity_noise or self.delay_steps
                    or self.disturbance_force or self.mass_scale != 1.0)

    @classmethod
    def from_fields(cls, f: Fields) -> "Perturbation":
        """Validate a ``[perturbation]`` table."""
        p = cls(
            position_noise=f.number("position_noise", 0.0, minimum=0.0, maximum=1.0e3),
            velocity_noise=f.number("velocity_noise", 0.0, minimum=0.0, maximum=1.0e3),
            delay_steps=f.integer("delay_steps", 0, minimum=0, maximum=10_000),
            disturbance_force=f.number("disturbance_force", 0.0, minimum=0.0, maximum=1.0e6),
            mass_scale=f.number("mass_scale", 1.0, positive=True, maximum=1.0e3),
            seed=f.integer("seed", minimum=0, maximum=2**32 - 1) if f.has("seed") else None)
        f.finish()
        return p


__all__ = ["Perturbation"]
