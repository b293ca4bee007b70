"""What one run of a sweep is: :class:`RunSpec`, and :func:`grid` of them."""

from __future__ import annotations

import hashlib
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Iterable, Sequence


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep.

    Attributes:
        method: Controller name.
        agents: Number of agents (fills ``{n}`` in ``scene``).
        seed: Scene seed (start noise, sampling streams).
        scene: Scene file path (``{n}`` is replaced by ``agents``) or a
            built-in formation name (``circle``).
        overrides: ``--set`` assignments, e.g. ``("timestep=0.01",)``.
        tag: Name of the parameter setting; groups runs in the output tree.
    """

    method: str
    agents: int
    seed: int
    scene: str = "circle"
    overrides: tuple[str, ...] = ()
    tag: str = "default"

    @property
    def key(self) -> str:
        """Run directory relative to the sweep's output directory."""
        return f"{self.tag}/{self.method}/n{self.agents:02d}-s{self.seed:03d}"

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["overrides"] = list(self.overrides)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "RunSpec":
        return cls(**{**d, "overrides": tuple(d.get("overrides", ()))})

    def load(self):
        """The scene of this run."""
        from ..scenefile import load_scene, scene_source

        src: Any = self.scene.replace("{n}", str(self.agents))
        overrides = list(self.overrides)
        if "{n}" not in self.scene:
            # A file, a built-in formation or a shipped scene, with N agents.
            src, overrides = scene_source(src, self.agents, overrides)
        return load_scene(src, overrides=overrides, seed=self.seed, method=self.method)


def grid(methods: Iterable[str], agents: Iterable[int], seeds: Iterable[int], *,
         scene: str = "circle", overrides: Sequence[str] = (), tag: str | None = None
         ) -> list[RunSpec]:
    """The specs of methods x agents x seeds (file paths made absolute)."""
    if Path(scene).suffix:
        scene = str(Path(scene).resolve())
    overrides = tuple(overrides)
    tag = tag or default_tag(overrides)
    return [RunSpec(m, int(n), int(s), scene, overrides, tag)
            for n in agents for m in methods for s in seeds]


def default_tag(overrides: Sequence[str]) -> str:
    """``default`` without overrides, else a short hash of them."""
    if not overrides:
        return "default"
    return "set-" + hashlib.sha1("\n".join(overrides).encode()).hexdigest()[:8]
