"""Command-line plumbing shared by scripts/: argument types (one-line argparse
errors, exit 2) and the entry point's handling of Ctrl-C and errors."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Callable, NoReturn


def bounded(low: float, *, integer: bool = False, strict: bool = False):
    """An argparse type: an integer (``integer``) or a finite number, at
    least ``low`` (above it with ``strict``)."""
    need = f"must be {'an integer' if integer else 'a number'} {'>' if strict else '>='} {low:g}"

    def parse(text: str):
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{need}, got {text!r}") from None
        if not math.isfinite(value) or (value <= low if strict else value < low):
            raise argparse.ArgumentTypeError(f"{need}, got {text}")
        return value
    return parse


positive_int = bounded(1, integer=True)
"""An integer >= 1 (``--workers``, ``--seeds``, ``--steps``, ...)."""
nonnegative_int = bounded(0, integer=True)
"""An integer >= 0 (``--rvo-seeds``: 0 runs none; seeds)."""
positive_float = bounded(0, strict=True)
"""A finite number > 0 (a duration or a period in [s], ...)."""
nonnegative_float = bounded(0)
"""A finite number >= 0 (a time in [s], a half side in [m], ...)."""


ROOT = Path(__file__).resolve().parents[1]


def scene_stem(text: str) -> str:
    """A shipped scene's name, the stem of a file under ``scenes/``."""
    if not (ROOT / "scenes" / f"{text}.toml").is_file():
        raise argparse.ArgumentTypeError(
            f"no scene {text!r} (the names are the stems of scenes/*.toml: mjcbf scenes)")
    return text


def scene_file(text: str) -> str:
    """A scene file's absolute path: as given (relative to the working
    directory), else relative to the repository (``scenes/x.toml``)."""
    for path in (Path(text), ROOT / text):
        if path.is_file():
            return str(path.resolve())
    raise argparse.ArgumentTypeError(f"no scene file {text!r}")


def command_line(script: str, argv: list[str] | None = None) -> str:
    """The command a results file records: ``python scripts/NAME.py`` (from
    the script's ``__file__``) and its arguments (``argv``, else the
    process's), quoted for a shell. ``--overwrite`` is left out: it decides
    which files may be replaced, not what is measured."""
    import shlex

    args = sys.argv[1:] if argv is None else argv
    return " ".join(["python", f"scripts/{Path(script).name}",
                     *(shlex.quote(a) for a in args if a != "--overwrite")])


def read_json(path: Path, flag: str, keys: tuple[str, ...] = ()) -> dict:
    """The JSON object in ``path`` (an earlier call's output, given as
    ``flag``), with each of ``keys``; otherwise exit 2 with one line."""
    import json

    name = Path(sys.argv[0]).name
    try:
        doc = json.loads(Path(path).read_text())
    except OSError as exc:
        _exit(f"{name}: {flag}: cannot read {path} ({exc.strerror or exc})")
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        _exit(f"{name}: {flag}: {path} is not JSON ({exc})")
    if not isinstance(doc, dict):
        _exit(f"{name}: {flag}: {path} is not a JSON object")
    missing = [k for k in keys if k not in doc]
    if missing:
        _exit(f"{name}: {flag}: {path} has no {missing[0]!r} (not written by this script?)")
    return doc


def _exit(message: str) -> NoReturn:
    print(message, file=sys.stderr)
    sys.exit(2)


def run_main(main: Callable[[], int | None], *, errors: bool = False,
             interrupted: str | None = "nothing written") -> NoReturn:
    """Exit with ``main()``'s status; on Ctrl-C with one line (``interrupted``
    says what is left; ``None``: ``main`` said it) and status 130, and with
    ``errors`` an :class:`mjcbf.errors.MjcbfError` as one line, status 1."""
    name = Path(sys.argv[0]).name
    try:
        if not errors:
            sys.exit(main())
        from mjcbf.errors import MjcbfError

        try:
            sys.exit(main())
        except MjcbfError as exc:
            sys.exit(f"{name}: {exc}")
    except KeyboardInterrupt:
        if interrupted is not None:
            print(f"{name}: interrupted; {interrupted}", file=sys.stderr)
        sys.exit(130)
