"""Exceptions of mjcbf.

Every error meant for a user derives from :class:`MjcbfError`; its message is a
single line that names the offending field and the problem. The CLI prints it
and exits with status 2, without a traceback.
"""

from __future__ import annotations


class MjcbfError(Exception):
    """Root of all user-facing mjcbf errors."""


class SceneError(MjcbfError):
    """A scene file or scene document is malformed or physically impossible.

    Args:
        field: Dotted path of the offending field, e.g. ``"agents[3].radius"``.
        problem: What is wrong with it, e.g. ``"must be > 0, got -0.5"``.
        source: The file (or ``"<scene>"``) the field came from.
    """

    def __init__(self, field: str, problem: str, source: str = "<scene>"):
        self.field = field
        self.problem = problem
        self.source = source
        super().__init__(f"{source}: {field}: {problem}")

    def __reduce__(self):
        # (an error raised in a worker process comes back pickled: rebuild it
        # from its parts, not from the one formatted message)
        return (type(self), (self.field, self.problem, self.source))


class ParameterError(MjcbfError):
    """A controller or run parameter is out of range or of the wrong type."""


class RenderError(MjcbfError):
    """Off-screen rendering cannot start or its output cannot be written."""
