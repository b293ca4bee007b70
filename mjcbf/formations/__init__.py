"""Formation generators, registered by kind (``[formation] kind = "..."``).

A formation makes agents from a few numbers: ``circle`` (the paper's circle
swap), ``crossing`` (groups crossing a square, for scale) and ``random``
(seeded random starts and goals), ``sphere`` (the circle swap in space, for
vehicles with ``dim = 3``), ``quad`` (quadrotors taking off from a circle
on the floor and swapping in the air), ``layers`` (two layers crossing
through each other in space), ``random3d`` (random starts and goals in a
box). Each is one module holding its generator
and the defaults of its built-in scene (``mjcbf run <kind> --agents N``) as a
:class:`~mjcbf.formations.base.Formation`. Another package adds one in
:data:`FORMATIONS` (``FORMATIONS.register("spiral", Formation(...))``) or
through the ``mjcbf.formations`` entry-point group; a bare generator function
is accepted too.
"""

from __future__ import annotations

from ..registry import Registry
from .base import Formation, FormationFn, as_formation

FORMATIONS: Registry[Formation] = Registry(
    "formation", "mjcbf.formations",
    {"circle": "mjcbf.formations.circle:FORMATION",
     "crossing": "mjcbf.formations.crossing:FORMATION",
     "random": "mjcbf.formations.random:FORMATION",
     "sphere": "mjcbf.formations.sphere:FORMATION",
     "quad": "mjcbf.formations.quad:FORMATION",
     "layers": "mjcbf.formations.layers:FORMATION",
     "random3d": "mjcbf.formations.random3d:FORMATION"},
    field="formation.kind")


def formation_kinds() -> list[str]:
    """Every registered formation kind, sorted."""
    return FORMATIONS.names()


def get_formation(kind: str) -> Formation:
    """The formation ``kind`` (one-line error listing the valid kinds)."""
    return as_formation(FORMATIONS.get(kind))


__all__ = ["FORMATIONS", "Formation", "FormationFn", "as_formation", "formation_kinds",
           "get_formation"]
