"""Writing a script's output file whole or not at all (shared by scripts/).

A temporary file from :func:`tempfile.mkstemp` beside the target is written
and moved in place (:func:`mjcbf.rundir.publish`): no name of the user's
(``OUT.tmp``) is ever used as scratch, and a failure leaves the target as it
was.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path


def check_output(path: Path, flag: str = "--out") -> Path:
    """Exit 2 with one line, before any work, if ``path`` is a directory or
    its folder cannot be made."""
    path = Path(path)
    if path.is_dir():
        sys.exit(f"{Path(sys.argv[0]).name}: {flag}: {path} is a directory")
    probe = path.resolve().parent
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        sys.exit(f"{Path(sys.argv[0]).name}: {flag}: cannot write {path} ({probe} is not a "
                 f"directory)")
    return path


def write_atomic(path: Path, data: str | bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file beside it."""
    from mjcbf.rundir import publish

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode("utf-8") if isinstance(data, str) else data)
        publish(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
