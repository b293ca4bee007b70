"""Where a run came from: mjcbf's version and commit, its dependencies'
versions, Python, the platform and the machine's numerics (``metrics.json``
and ``scene.json``)."""

from __future__ import annotations

import functools
import platform
import subprocess
from importlib import metadata
from pathlib import Path

from ..numerics import numerics
from ..version import __version__

PACKAGES = ("mujoco", "dm-control", "piqp", "numba", "numpy", "scipy")


@functools.lru_cache(maxsize=1)
def git_commit() -> str | None:
    """The commit of the source checkout mjcbf runs from (``+dirty`` with
    uncommitted changes), or ``None`` outside a git checkout."""
    root = Path(__file__).resolve().parents[2]
    if not (root / ".git").exists():
        return None
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                              text=True, timeout=5)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--", "mjcbf"],
                               capture_output=True, text=True, timeout=5)
        return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


@functools.lru_cache(maxsize=1)
def _versions() -> dict[str, str | None]:
    out: dict[str, str | None] = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def provenance() -> dict[str, object]:
    """``{"mjcbf", "git_commit", "python", "platform", "packages": {...},
    "numerics": {...}}`` (:func:`mjcbf.numerics.numerics`)."""
    return {"mjcbf": __version__, "git_commit": git_commit(),
            "python": platform.python_version(), "platform": platform.platform(),
            "packages": dict(_versions()), "numerics": numerics()}
