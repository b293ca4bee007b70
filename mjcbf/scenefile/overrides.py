"""Reading scene documents and applying ``--set key=value`` overrides."""

from __future__ import annotations

import copy
import sys
from pathlib import Path
from typing import Any, Mapping, Sequence

from ..errors import SceneError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def read_document(path: str | Path) -> dict[str, Any]:
    """Read a TOML scene file into a dict; errors name the file."""
    p = Path(path)
    if not p.exists():
        raise SceneError("scene", f"file not found: {p}", str(p))
    if p.is_dir():
        raise SceneError("scene", f"is a directory, not a scene file: {p}", str(p))
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError("scene", f"cannot be read ({exc.__class__.__name__}: {exc})", str(p))
    try:
        if p.suffix == ".json":
            import json
            return json.loads(text)
        return tomllib.loads(text)
    except Exception as exc:  # tomllib.TOMLDecodeError, json.JSONDecodeError
        msg = str(exc).splitlines()[0] if str(exc) else exc.__class__.__name__
        raise SceneError("scene", f"is not valid {'JSON' if p.suffix == '.json' else 'TOML'}: "
                                  f"{msg}", str(p))


def apply_overrides(doc: Mapping[str, Any], assignments: Sequence[str]) -> dict[str, Any]:
    """Apply ``key=value`` assignments (``--set``) to a scene document.

    ``key`` is dotted (``params.alpha_vo``, ``formation.agents``); ``value`` is
    read as a TOML value (``3``, ``0.5``, ``true``, ``[1, 2]``), else kept as a
    string. Returns a new document.
    """
    if isinstance(assignments, str):
        raise SceneError("overrides", f"expected a list of 'key=value' strings, got the string "
                         f"{assignments!r} (write [{assignments!r}])")
    out = copy.deepcopy(dict(doc))
    for item in assignments:
        if "=" not in item:
            raise SceneError("--set", f"expected key=value, got {item!r}")
        key, text = item.split("=", 1)
        key = key.strip()
        if not key or any(not part for part in key.split(".")):
            raise SceneError("--set", f"bad key in {item!r}")
        try:
            value = tomllib.loads(f"v = {text.strip()}")["v"]
        except Exception:
            value = text.strip()
        node: Any = out
        parts = key.split(".")
        for part in parts[:-1]:
            if not isinstance(node, dict):
                raise SceneError(key, "cannot set a key inside a non-table")
            node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise SceneError(key, "cannot set a key inside a non-table")
        node[parts[-1]] = value
    return out


__all__ = ["read_document", "apply_overrides"]
