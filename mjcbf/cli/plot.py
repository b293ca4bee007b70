"""``mjcbf plot``: trajectory figures of saved run directories."""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import Command


def _configure(p: argparse.ArgumentParser) -> None:
    p.description = ("Trajectory figure of saved runs: one panel per RUN_DIR, arrows, equal "
                     "aspect, scale bar.")
    p.add_argument("run_dirs", nargs="+", type=Path, metavar="RUN_DIR",
                   help="directories written by mjcbf run")
    p.add_argument("--out", type=Path, required=True, metavar="FIG.png",
                   help="figure file (.png, .pdf or .svg)")
    p.add_argument("--cols", type=int, default=None,
                   help="panels per row (default: one row, at most 4)")
    p.add_argument("--dpi", type=int, default=150, help="resolution of a .png (default 150)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing file at --out")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")


def _handle(args: argparse.Namespace) -> int:
    from ..viz.plot import plot_runs

    out = plot_runs(args.run_dirs, args.out, cols=args.cols, dpi=args.dpi,
                    overwrite=args.overwrite)
    if not args.quiet:
        print(f"wrote {out} ({len(args.run_dirs)} panels)")
    return 0


COMMAND = Command(
    help="draw trajectory figures of run directories (png, pdf, svg)",
    description="Draw the paths of one or more run directories, one panel each.",
    configure=_configure, handler=_handle)
