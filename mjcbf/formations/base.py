"""What a formation is: a ``[formation]`` generator plus the built-in scene
``mjcbf run <kind>`` made from it, declared as data beside the generator."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from ..fields import Fields
from ..spec import AgentSpec

FormationFn = Callable[[Fields, np.random.Generator, str], list[AgentSpec]]
"""``generate(table, rng, dynamics) -> agents``: the ``[formation]`` table as
:class:`~mjcbf.fields.Fields` (every key it accepts must be read; ``kind`` is
read already), the scene's seeded generator (all randomness comes from it) and
the scene's default vehicle name."""


@dataclass(frozen=True)
class Formation:
    """A registered formation kind.

    Attributes:
        generate: The generator (:data:`FormationFn`).
        description: One line for ``mjcbf scenes``.
        agents: Agents of the built-in scene when ``--agents`` is not given.
        scene: Top-level keys of the built-in scene (``timestep``,
            ``duration``, ``record``, ...), beside ``name`` and ``formation``.
        table: Keys of the built-in scene's ``[formation]`` table beside
            ``kind`` and ``agents``.
        params: Makes the built-in scene's ``[params]`` table when the scene
            is built (for values computed by other modules); ``None``: none.
    """

    generate: FormationFn
    description: str = ""
    agents: int = 12
    scene: Mapping[str, Any] = field(default_factory=dict)
    table: Mapping[str, Any] = field(default_factory=dict)
    params: Callable[[], Mapping[str, Any]] | None = None


def as_formation(entry: Formation | FormationFn) -> Formation:
    """A registry entry as a :class:`Formation` (a bare generator function
    registered as a formation has no built-in scene defaults)."""
    if isinstance(entry, Formation):
        return entry
    return Formation(generate=entry, description=(entry.__doc__ or "").strip().split("\n")[0])


__all__ = ["Formation", "FormationFn", "as_formation"]
