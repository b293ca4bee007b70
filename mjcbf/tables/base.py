"""The shape every typed scene table has.

A table is a frozen dataclass whose field defaults are what a scene without
the table means, so ``cls()`` is "the table is absent".
"""

from __future__ import annotations

from dataclasses import asdict
from typing import Any, TypeVar

from ..fields import Fields

T = TypeVar("T", bound="Table")


class Table:
    """Base of the typed optional top-level tables of a scene file.

    Subclasses are frozen dataclasses constructible without arguments (the
    defaults) and implement :meth:`from_fields`.
    """

    @classmethod
    def from_fields(cls: type[T], f: Fields) -> T:
        """Read and validate the table; must read every key it accepts and
        call ``f.finish()``.

        Raises:
            SceneError: One line naming ``<table>.<key>``.
        """
        raise NotImplementedError

    def to_document(self) -> dict[str, Any]:
        """The table as a scene file holds it (JSON/TOML-able; ``None``
        fields left out), which :meth:`from_fields` reads back to an equal
        table."""
        fields = asdict(self)  # type: ignore[call-overload]
        return {k: v for k, v in fields.items() if v is not None}


__all__ = ["Table"]
