"""One generic registry for every kind of plug-in (vehicles, methods, shapes,
formations, scene tables, metrics, CLI commands).

A registry maps names to objects. Entries come from three places, all loaded
the same way, lazily, on the first look-up:

1. built-ins, given as ``"module:attribute"`` strings when the registry is
   made (so importing a registry imports none of its entries);
2. Python entry points of the registry's group (``mjcbf.vehicles``,
   ``mjcbf.methods``, ...), which is how a separate package adds a plug-in
   without editing mjcbf::

       [project.entry-points."mjcbf.methods"]
       mymethod = "mypkg.mymethod:make_controller"

3. :meth:`Registry.register` at run time (tests, notebooks).

Errors are one line and list the valid names.
"""

from __future__ import annotations

import importlib
import warnings
from importlib import metadata
from typing import Callable, Generic, Iterator, Mapping, TypeVar

from .errors import MjcbfError

T = TypeVar("T")


def load_reference(ref: str) -> object:
    """The object named by ``"package.module:attribute"``."""
    module, _, attr = ref.partition(":")
    obj: object = importlib.import_module(module)
    for part in attr.split(".") if attr else ():
        obj = getattr(obj, part)
    return obj


class Registry(Generic[T]):
    """Named plug-ins of one kind.

    Args:
        kind: What an entry is, for error messages (``"vehicle"``).
        group: Entry-point group read for plug-ins from other packages.
        builtins: Name -> ``"module:attribute"`` of the built-in entries.
        field: The scene field or option naming an entry, for error
            messages (``"dynamics"``).
    """

    def __init__(self, kind: str, group: str, builtins: Mapping[str, str] | None = None,
                 field: str | None = None):
        self.kind = kind
        self.group = group
        self.field = field or kind
        self._refs: dict[str, str] = dict(builtins or {})
        self._entries: dict[str, T] = {}
        self._plugins_read = False
        self._shadowed: set[tuple[str, str]] = set()

    def _read_plugins(self) -> None:
        if self._plugins_read:
            return
        self._plugins_read = True
        for ep in metadata.entry_points(group=self.group):
            have = self._refs.setdefault(ep.name, ep.value)
            if have != ep.value and (ep.name, ep.value) not in self._shadowed:
                # (the first one wins: a plug-in cannot replace a built-in by its name)
                self._shadowed.add((ep.name, ep.value))
                warnings.warn(f"{self.group}: the plug-in {self.kind} {ep.name!r} "
                              f"({ep.value}) is not used: {ep.name!r} is taken by {have}; "
                              f"give the entry point another name")

    def refresh(self) -> None:
        """Read the entry-point group again (a package installed after the
        first look-up, e.g. in a test)."""
        self._plugins_read = False
        self._read_plugins()

    def register(self, name: str, obj: T | None = None, *, replace: bool = False
                 ) -> Callable[[T], T] | T:
        """Add ``obj`` as ``name``; without ``obj``, a decorator that does.

        Raises:
            ValueError: If ``name`` holds another object (unless ``replace``).
        """

        def add(value: T) -> T:
            current = self._entries.get(name)
            if current is not None and current is not value and not replace:
                raise ValueError(f"{self.kind} {name!r} is registered already")
            self._entries[name] = value
            self._refs.pop(name, None)
            return value

        return add if obj is None else add(obj)

    def unregister(self, name: str) -> None:
        """Remove an entry (tests add toys temporarily)."""
        self._entries.pop(name, None)
        self._refs.pop(name, None)

    def get(self, name: str) -> T:
        """The entry ``name``, loading it on first use.

        Raises:
            MjcbfError: ``<field>: unknown <kind> 'x' (valid: a, b, c)``.
        """
        if name not in self._entries:
            self._read_plugins()
            ref = self._refs.get(name)
            if ref is None:
                raise MjcbfError(f"{self.field}: unknown {self.kind} {name!r} "
                                 f"(valid: {', '.join(self.names())})")
            try:
                value = load_reference(ref)
            except (ImportError, AttributeError) as exc:
                raise MjcbfError(f"{self.field}: {self.kind} {name!r} cannot be loaded from "
                                 f"{ref!r} ({type(exc).__name__}: {exc})") from None
            self._entries.setdefault(name, value)  # type: ignore[arg-type]
            self._refs.pop(name, None)
        return self._entries[name]

    def names(self) -> list[str]:
        """Every registered name, sorted."""
        self._read_plugins()
        return sorted(set(self._entries) | set(self._refs))

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and name in self.names()

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def items(self) -> list[tuple[str, T]]:
        """Every entry, loaded."""
        return [(name, self.get(name)) for name in self.names()]
