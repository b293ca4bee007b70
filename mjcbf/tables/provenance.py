"""``[provenance]``: where a saved scene came from (written into a run's
``scene.json`` by :func:`mjcbf.write_run`; it does not change the simulation).

Keys: ``mjcbf`` (version), ``git_commit``, ``python``, ``platform`` (strings),
``packages`` (a table of package name -> version string) and ``numerics`` (a
table of strings: the CPU and the code paths of numpy, PIQP and numba,
:func:`mjcbf.sim.provenance.numerics`; absent in runs saved before it).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

from ..fields import Fields
from .base import Table


@dataclass(frozen=True)
class Provenance(Table):
    """Versions recorded with a run (all optional strings)."""

    mjcbf: str | None = None
    git_commit: str | None = None
    python: str | None = None
    platform: str | None = None
    packages: Mapping[str, str | None] = field(default_factory=dict)
    numerics: Mapping[str, str | None] = field(default_factory=dict)

    @classmethod
    def from_fields(cls, f: Fields) -> "Provenance":
        def text(key: str) -> str | None:
            return None if f.raw(key) is None else f.string(key)

        values = {k: text(k) for k in ("mjcbf", "git_commit", "python", "platform")}
        tables = {}
        for key, what in (("packages", "package name = version string"),
                          ("numerics", "name = string")):
            table = f.raw(key, {})
            if not isinstance(table, Mapping) or not all(
                    isinstance(k, str) and (v is None or isinstance(v, str))
                    for k, v in table.items()):
                raise f.error(key, f"must be a table of {what}")
            tables[key] = dict(table)
        f.finish()
        return cls(**tables, **values)

    def to_document(self) -> dict[str, Any]:
        doc = {k: v for k, v in (("mjcbf", self.mjcbf), ("git_commit", self.git_commit),
                                  ("python", self.python), ("platform", self.platform))
               if v is not None}
        doc["packages"] = dict(self.packages)
        if self.numerics:
            doc["numerics"] = dict(self.numerics)
        return doc
