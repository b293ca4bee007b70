"""Typed field reader for scene documents: one place for type, range and
finiteness checks, so every malformed field ends in one line naming it."""

from __future__ import annotations

import math
import numbers
from typing import Any, Iterable, Mapping, Sequence

from .errors import SceneError


class Fields:
    """Reads typed fields out of one table of a scene document.

    Every accessor raises :class:`SceneError` naming ``path.key``. Call
    :meth:`finish` at the end to reject keys nobody read.
    """

    def __init__(self, table: Any, path: str, source: str):
        if not isinstance(table, Mapping):
            raise SceneError(path or "scene", f"must be a table, got {kind_of(table)}", source)
        self.table = table
        self.path = path
        self.source = source
        self._seen: set[str] = set()

    def _name(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def error(self, key: str, problem: str) -> SceneError:
        return SceneError(self._name(key), problem, self.source)

    def has(self, key: str) -> bool:
        return key in self.table

    def raw(self, key: str, default: Any = None) -> Any:
        self._seen.add(key)
        return self.table.get(key, default)

    def number(self, key: str, default: float | None = None, *, minimum: float | None = None,
               maximum: float | None = None, positive: bool = False,
               allow_inf: bool = False) -> float:
        self._seen.add(key)
        if key not in self.table:
            if default is None:
                raise self.error(key, "is required")
            return float(default)
        value = self.table[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(key, f"must be a number, got {kind_of(value)}")
        value = float(value)
        if math.isnan(value):
            raise self.error(key, "must be a number, got NaN")
        if math.isinf(value) and not allow_inf:
            raise self.error(key, f"must be finite, got {value}")
        if positive and not value > 0:
            raise self.error(key, f"must be > 0, got {value:g}")
        if minimum is not None and value < minimum:
            raise self.error(key, f"must be >= {minimum:g}, got {value:g}")
        if maximum is not None and value > maximum:
            raise self.error(key, f"must be <= {maximum:g}, got {value:g}")
        return value

    def integer(self, key: str, default: int | None = None, *, minimum: int | None = None,
                maximum: int | None = None) -> int:
        self._seen.add(key)
        if key not in self.table:
            if default is None:
                raise self.error(key, "is required")
            return default
        value = self.table[key]
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            else:
                raise self.error(key, f"must be an integer, got {kind_of(value)}")
        if minimum is not None and value < minimum:
            raise self.error(key, f"must be >= {minimum}, got {value}")
        if maximum is not None and value > maximum:
            raise self.error(key, f"must be <= {maximum}, got {value}")
        return int(value)

    def vec2(self, key: str, default: Sequence[float] | None = None) -> tuple[float, float]:
        self._seen.add(key)
        if key not in self.table:
            if default is None:
                raise self.error(key, "is required")
            return (float(default[0]), float(default[1]))
        value = self.table[key]
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise self.error(key, f"must be a list of two numbers [x, y], got {kind_of(value)}")
        out = []
        for c in value:
            if isinstance(c, bool) or not isinstance(c, numbers.Real):
                raise self.error(key, f"must be a list of two numbers, got an element {kind_of(c)}")
            if not math.isfinite(c):
                raise self.error(key, f"must be finite, got {c}")
            out.append(float(c))
        return (out[0], out[1])

    def string(self, key: str, default: str | None = None,
               choices: Iterable[str] | None = None) -> str:
        self._seen.add(key)
        if key not in self.table:
            if default is None:
                raise self.error(key, "is required")
            value = default
        else:
            value = self.table[key]
        if not isinstance(value, str):
            raise self.error(key, f"must be a string, got {kind_of(value)}")
        if choices is not None:
            options = sorted(choices)
            if value not in options:
                raise self.error(key, f"unknown value {value!r} (valid: {', '.join(options)})")
        return value

    def boolean(self, key: str, default: bool) -> bool:
        self._seen.add(key)
        value = self.table.get(key, default)
        if not isinstance(value, bool):
            raise self.error(key, f"must be true or false, got {kind_of(value)}")
        return value

    def table_list(self, key: str) -> list[Any]:
        self._seen.add(key)
        value = self.table.get(key, [])
        if not isinstance(value, list):
            raise self.error(key, f"must be an array of tables ([[{key}]]), got {kind_of(value)}")
        return value

    def finish(self) -> None:
        for key in self.table:
            if key not in self._seen:
                raise self.error(key, "unknown key")


def kind_of(value: Any) -> str:
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return f"a boolean ({str(value).lower()})"
    if isinstance(value, (int, float)):
        return f"a number ({value!r})"
    if isinstance(value, str):
        return f"a string ({value!r})"
    if isinstance(value, Mapping):
        return "a table"
    if isinstance(value, (list, tuple)):
        return f"a list of {len(value)}"
    return type(value).__name__
