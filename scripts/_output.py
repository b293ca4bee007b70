"""A script's output files (shared by scripts/): checked before any work,
written whole or not at all through :func:`mjcbf.rundir.write_file` (a
temporary file from ``mkstemp`` beside the target: no name of the user's,
such as ``OUT.tmp``, is ever used as scratch).

An existing file is replaced only with ``--overwrite``, or when git can give
it back: a file under the repository's ``results/`` or ``docs/`` that is
committed and unchanged (how a script regenerates its own results file).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_RESTORABLE_DIRS = ("results", "docs")

OVERWRITE_HELP = ("replace output files that exist (without it, only a file under results/ or "
                  "docs/ that git has committed and unchanged is replaced)")


def add_overwrite(ap: argparse.ArgumentParser) -> None:
    """The ``--overwrite`` option every script with output files takes."""
    ap.add_argument("--overwrite", action="store_true", help=OVERWRITE_HELP)


def committed(path: Path) -> bool:
    """``path`` is a file under the repository's results/ or docs/ that git
    tracks, unchanged from HEAD: replacing it loses nothing."""
    try:
        rel = path.resolve().relative_to(ROOT)
    except ValueError:
        return False
    if not rel.parts or rel.parts[0] not in _RESTORABLE_DIRS or not path.is_file():
        return False
    try:
        tracked = subprocess.run(["git", "ls-files", "--error-unmatch", "--", str(rel)],
                                 cwd=ROOT, capture_output=True)
        if tracked.returncode != 0:
            return False
        same = subprocess.run(["git", "diff", "--quiet", "HEAD", "--", str(rel)],
                              cwd=ROOT, capture_output=True)
    except OSError:  # no git: nothing can give the file back
        return False
    return same.returncode == 0


def check_output(path: Path, flag: str = "--out", *, overwrite: bool) -> Path:
    """Exit 2 with one line, before any work, unless a file can be written at
    ``path`` (:func:`mjcbf.experiments.check_output_path`) and an existing
    file there may be replaced (``overwrite``, or :func:`committed`)."""
    from mjcbf.errors import MjcbfError
    from mjcbf.experiments import check_output_path

    name = Path(sys.argv[0]).name
    try:
        path = check_output_path(path, flag)
    except MjcbfError as exc:
        _exit(f"{name}: {exc}")
    if path.exists() and not overwrite and not committed(path):
        _exit(f"{name}: {flag}: {path} exists; pass --overwrite to replace it")
    return path


def check_outputs(outputs: dict[str, Path | None], *, overwrite: bool) -> None:
    """:func:`check_output` for each ``{flag: path}`` (``None``: not asked
    for); two flags naming one file are refused too."""
    seen: dict[Path, str] = {}
    name = Path(sys.argv[0]).name
    for flag, path in outputs.items():
        if path is None:
            continue
        check_output(Path(path), flag, overwrite=overwrite)
        key = Path(path).resolve()
        if key in seen:
            _exit(f"{name}: {flag}: the same file as {seen[key]} ({path})")
        seen[key] = flag


def _exit(message: str) -> None:
    print(message, file=sys.stderr)
    sys.exit(2)


def write_atomic(path: Path, data: str | bytes) -> None:
    """Write ``data`` (text as UTF-8) to ``path`` whole or not at all."""
    from mjcbf.rundir import write_file

    raw = data.encode("utf-8") if isinstance(data, str) else data
    write_file(path, lambda tmp: tmp.write_bytes(raw))
