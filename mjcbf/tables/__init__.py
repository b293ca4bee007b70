"""Typed optional top-level tables of a scene file, registered by name.

A scene file may hold ``[record]``, ``[deadlock]``, ``[perturbation]`` and
``[sampling]`` tables (and any table a plug-in registers). Each is a frozen
dataclass (:class:`~mjcbf.tables.base.Table`) with
``from_fields(fields) -> table`` (validation, one-line errors) and
``to_document() -> dict`` (what ``Scene.to_document()`` writes back); its
defaults are what the scene means without the table
(:meth:`mjcbf.spec.Scene.table`). Plug-ins add tables in :data:`TABLES` or
through the ``mjcbf.tables`` entry-point group.
"""

from __future__ import annotations

from ..registry import Registry
from .base import Table

TABLES: Registry[type[Table]] = Registry(
    "scene table", "mjcbf.tables",
    {"deadlock": "mjcbf.tables.deadlock:DeadlockConfig",
     "perturbation": "mjcbf.tables.perturbation:Perturbation",
     "provenance": "mjcbf.tables.provenance:Provenance",
     "record": "mjcbf.tables.record:RecordConfig",
     "sampling": "mjcbf.tables.sampling:SamplingConfig"},
    field="table")


__all__ = ["TABLES", "Table"]
