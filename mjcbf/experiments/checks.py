"""Checks of a sweep's output paths, made before the first run: each fails
in one line naming the option, and creates nothing."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from ..errors import MjcbfError
from ..rundir import protected, read_only


def _nearest_existing(path: Path) -> Path:
    probe = path.resolve()
    while not probe.exists():
        probe = probe.parent
    return probe


def _probe_write(directory: Path, name: str, flag: str, what: str) -> None:
    # A real probe: os.access says yes to root even on a read-only mount.
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{name}.", suffix=".probe", dir=directory)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise MjcbfError(f"{flag}: cannot {what} ({exc.strerror or exc} in {directory})"
                         ) from None


def check_out_dir(out: str | Path, flag: str = "--out") -> Path:
    """Fail unless the sweep's output directory ``out`` exists as a writable
    directory or can be created."""

    out = Path(out)
    why = protected(out)
    if why is not None:   # (the sweep writes its tree of runs in there)
        raise MjcbfError(f"{flag}: refusing to write a sweep into {out}: it {why}")
    if out.exists() and not out.is_dir():
        raise MjcbfError(f"{flag}: {out} exists and is not a directory")
    probe = _nearest_existing(out)
    if not probe.is_dir():
        raise MjcbfError(f"{flag}: cannot create {out} ({probe} is not a directory)")
    _probe_write(probe, out.name or "out", flag, f"create {out}" if probe != out.resolve()
                 else f"write into {out}")
    return out


def check_output_path(path: str | Path, flag: str) -> Path:
    """Fail unless a file can be written at ``path`` (replacing an existing
    one); missing parent directories will be created, so the nearest existing
    one must be writable."""
    path = Path(path)
    if path.is_dir():
        raise MjcbfError(f"{flag}: {path} is a directory")
    probe = _nearest_existing(path.parent)
    if not probe.is_dir():
        raise MjcbfError(f"{flag}: cannot write {path} ({probe} is not a directory)")
    _probe_write(probe, path.name, flag, f"write {path}")
    if read_only(path):
        raise MjcbfError(f"{flag}: cannot overwrite {path} (file is read-only)")
    return path
