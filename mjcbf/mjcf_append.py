"""Attaching many models to one PyMJCF root in linear time.

PyMJCF increments the revision counter of a name scope, and of every scope
below it, on each element added or model attached, so attaching N agents
one by one makes O(N^2) calls (at N = 2000, 14 million calls and 14 s of a
40 s build; at N = 10 000 most of the ten minutes). The counter only
invalidates cached identifiers, and adding elements or scopes beside an
attached model does not change that model's identifiers, so in an
append-only build the recursion does no work.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

from dm_control import mjcf


@contextlib.contextmanager
def append_only(root: mjcf.RootElement) -> Iterator[None]:
    """While the block runs, ``root``'s own name scope counts its revisions
    without recursing into the scopes attached to it; on exit one full
    increment invalidates every cache below it once.

    Only for blocks that add elements and attach models to ``root`` (no
    renaming, no detaching). An instance attribute of ``root``'s scope:
    other models, other threads and PyMJCF's class are untouched.
    tests/test_world_build.py checks that the scenes' XML is the same with
    and without it.
    """
    scope = root.namescope

    def increment() -> None:
        scope._revision += 1

    scope.increment_revision = increment
    try:
        yield
    finally:
        del scope.increment_revision
        scope.increment_revision()
