"""Scenes that come with mjcbf: the built-in formation scenes
(``mjcbf run circle --agents N``), the shipped scene library
(``scenes/*.toml``, ``mjcbf run circle12``), and what a scene name given on
a command line means (:func:`scene_source`).

The library is the top-level ``scenes/`` directory of a source checkout; an
installed package carries the same files as the package data
``mjcbf.scenes``.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Sequence

from ..errors import SceneError
from ..formations import FORMATIONS, get_formation
from .overrides import read_document


def builtin_scene(kind: str, agents: int | None = None) -> dict[str, Any]:
    """The document of a built-in formation scene (``mjcbf run circle --agents N``).

    Its keys come from the formation's declaration
    (:class:`~mjcbf.formations.base.Formation`): ``name = "<kind><N>"``, the
    formation's top-level defaults, and ``[formation]`` with ``kind``,
    ``agents = N`` (default :attr:`Formation.agents`) and its table defaults.
    """
    if kind not in FORMATIONS:
        raise SceneError("scene", f"no such file, shipped scene or built-in formation {kind!r} "
                                  f"(`mjcbf scenes` lists them; built-ins: "
                                  f"{', '.join(FORMATIONS.names())})", kind)
    form = get_formation(kind)
    n = form.agents if agents is None else agents
    doc: dict[str, Any] = {"name": f"{kind}{n}"}
    doc.update(copy.deepcopy(dict(form.scene)))
    doc["formation"] = {"kind": kind, "agents": n, **copy.deepcopy(dict(form.table))}
    if form.params is not None:
        doc["params"] = {**doc.get("params", {}), **form.params()}
    return doc


def scene_library_dir() -> Path:
    """Directory of the shipped scene files.

    An installed package has them as ``mjcbf.scenes`` (``pyproject.toml``
    maps the top-level ``scenes/`` there); a source checkout run without
    installing reads ``scenes/`` beside the package.
    """
    try:
        return Path(str(resources.files("mjcbf.scenes")))
    except ModuleNotFoundError:
        return Path(__file__).resolve().parents[2] / "scenes"


@dataclass(frozen=True)
class ShippedScene:
    """One scene file of the library.

    Attributes:
        name: What ``mjcbf run`` takes: the path below the library without
            ``.toml`` (``circle12``, ``sub/x``).
        path: The file.
        description: Its ``description`` (or why it cannot be read).
    """

    name: str
    path: Path
    description: str


def shipped_scenes() -> list[ShippedScene]:
    """Every scene file of the library, sorted by name."""
    root = scene_library_dir()
    if not root.is_dir():
        return []
    out = []
    for path in sorted(root.rglob("*.toml")):
        name = path.relative_to(root).with_suffix("").as_posix()
        try:
            text = read_document(path).get("description", "")
            description = text if isinstance(text, str) else ""
        except SceneError as exc:
            description = f"(cannot be read: {exc})"
        out.append(ShippedScene(name, path, description))
    return out


def find_scene(name: str) -> Path | None:
    """The shipped scene file ``name`` (``scenes/<name>.toml``; a scene in a
    subdirectory also by its bare file name if that is unique), or ``None``."""
    parts = Path(name).parts
    if not name or Path(name).is_absolute() or ".." in parts:
        return None
    root = scene_library_dir()
    path = root / f"{name}.toml"
    if path.is_file():
        return path
    if len(parts) != 1 or not root.is_dir():
        return None
    matches = sorted(root.rglob(f"{name}.toml"))
    return matches[0] if len(matches) == 1 else None


def scene_source(name: str, agents: int | None = None, overrides: Sequence[str] = ()
                 ) -> tuple[str | dict[str, Any], list[str]]:
    """What a scene argument (``mjcbf run SCENE``) names, as ``(source for
    load_scene, overrides)``.

    A path with a suffix or one that exists is a file; otherwise a built-in
    formation kind, then a scene of the shipped library
    (:func:`find_scene`). ``agents`` becomes the formation's
    ``agents`` (the first override, so ``--set`` still wins).
    """
    src: str | dict[str, Any] = name
    path = Path(name)
    if not path.suffix and not path.exists():
        shipped = None if name in FORMATIONS else find_scene(name)
        if shipped is None:
            return builtin_scene(name, agents), list(overrides)
        src = str(shipped)
    if agents is not None:
        doc = read_document(src)
        if isinstance(doc, dict) and "formation" not in doc:
            raise SceneError("--agents", "sets a [formation]'s agent count; this scene lists its "
                                         "agents one by one (no [formation] table)", str(src))
        return src, [f"formation.agents={agents}"] + list(overrides)
    return src, list(overrides)


__all__ = ["builtin_scene", "scene_library_dir", "shipped_scenes", "find_scene",
           "scene_source", "ShippedScene"]
