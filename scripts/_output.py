"""A script's output file (shared by scripts/): checked before any work,
written whole or not at all through :func:`mjcbf.rundir.write_file` (a
temporary file from ``mkstemp`` beside the target: no name of the user's,
such as ``OUT.tmp``, is ever used as scratch)."""

from __future__ import annotations

import sys
from pathlib import Path


def check_output(path: Path, flag: str = "--out") -> Path:
    """Exit 2 with one line, before any work, unless a file can be written at
    ``path`` (:func:`mjcbf.experiments.check_output_path`)."""
    from mjcbf.errors import MjcbfError
    from mjcbf.experiments import check_output_path

    try:
        return check_output_path(path, flag)
    except MjcbfError as exc:
        sys.exit(f"{Path(sys.argv[0]).name}: {exc}")


def write_atomic(path: Path, data: str | bytes) -> None:
    """Write ``data`` (text as UTF-8) to ``path`` whole or not at all."""
    from mjcbf.rundir import write_file

    raw = data.encode("utf-8") if isinstance(data, str) else data
    write_file(path, lambda tmp: tmp.write_bytes(raw))
