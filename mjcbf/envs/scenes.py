"""Which scene an environment runs, its seeds, and when a reset can keep the
compiled world."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ..errors import MjcbfError
from ..scenefile import find_scene, scene_source
from ..spec import Scene

DEFAULT_SCENE = "scenes/circle12.toml"
"""The 12-agent circle swap (a shipped scene: found from any working directory)."""

SEED_RANGE = 2 ** 31 - 1
"""Scene seeds drawn at a reset without a seed are in [0, SEED_RANGE)."""


def check_seed(seed) -> None:
    """Raise unless ``seed`` is a non-negative integer (a reset's ``seed``)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise MjcbfError(f"seed: must be a non-negative integer, got {seed!r}")


def next_scene_seed(rng: np.random.Generator | None, seed: int | None, default_seed: int
                    ) -> tuple[np.random.Generator, int | None]:
    """``(rng, scene seed)`` of a reset.

    ``seed`` itself when given (the generator restarts from it); at a first
    reset without one, the scene's own seed (``None``; the generator starts
    from ``default_seed``, the scene's seed); later, a seed drawn from the
    generator. So an environment is reproducible without any seed too.
    """
    if seed is not None:
        check_seed(seed)
        return np.random.default_rng(seed), int(seed)
    if rng is None:
        return np.random.default_rng(default_seed), None
    return rng, int(rng.integers(SEED_RANGE))


def resolve_scene(scene: str | Path | Mapping[str, Any] | Scene, agents: int | None = None,
                  overrides: Sequence[str] = ()) -> tuple[Any, list[str], Scene | None]:
    """What ``scene`` names, as ``(source for load_scene, overrides, fixed scene)``.

    ``scene`` is a path, a shipped scene's name (``"circle12"``), a built-in
    formation kind (``"circle"``, with ``agents``), a scene document, or a
    :class:`Scene` (then returned as the fixed scene: seeds do not change it).
    A path ``scenes/<name>.toml`` that does not exist relative to the working
    directory is looked up in the shipped library.
    """
    if isinstance(scene, Scene):
        return None, [], scene
    if isinstance(scene, Mapping):
        ovr = list(overrides)
        if agents is not None:
            ovr = [f"formation.agents={agents}"] + ovr
        return dict(scene), ovr, None
    text = str(scene)
    path = Path(text)
    if path.suffix and not path.exists() and path.parts[:1] == ("scenes",) and len(path.parts) > 1:
        shipped = find_scene(Path(*path.parts[1:]).with_suffix("").as_posix())
        if shipped is not None:
            text = str(shipped)
    src, ovr = scene_source(text, agents, overrides)
    return src, ovr, None


def scene_structure(scene: Scene) -> tuple:
    """What a compiled world depends on besides the start states."""
    agents = tuple((a.goal, a.radius, a.dynamics, a.passive, a.name) for a in scene.agents)
    return (agents, scene.obstacles, scene.params, dict(scene.param_overrides), scene.timestep,
            scene.name)


__all__ = ["DEFAULT_SCENE", "SEED_RANGE", "check_seed", "next_scene_seed", "resolve_scene",
           "scene_structure"]
