"""Command-line plumbing shared by scripts/: argument types (one-line argparse
errors, exit 2) and the entry point's handling of Ctrl-C and errors."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Callable, NoReturn


def positive_int(text: str) -> int:
    """An integer >= 1 (``--workers``, ``--seeds``, ``--steps``, ...)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {value}")
    return value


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
