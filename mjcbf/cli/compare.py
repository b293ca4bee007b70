"""``mjcbf compare``: are two saved runs the same run, and where do they part?"""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import Command


def _configure(p: argparse.ArgumentParser) -> None:
    p.description = ("Compare two run directories: the scene, every trajectory array to the "
                     "bit, the first time the positions part (by any bit, 1e-9, 1e-6, 1e-3 m) "
                     "and the largest gap, the metrics (timings aside) and how each run was "
                     "made (code, versions, the machine's numerics). Exit status 0 if they "
                     "are the same run to the bit, 1 if not.")
    p.add_argument("run_a", type=Path, metavar="RUN_A", help="a directory written by mjcbf run")
    p.add_argument("run_b", type=Path, metavar="RUN_B", help="another one")


def _handle(args: argparse.Namespace) -> int:
    from ..sim.compare import compare_runs, report

    c = compare_runs(args.run_a, args.run_b)
    print(report(c))
    return 0 if c.same else 1


COMMAND = Command(
    help="compare two run directories: the same run to the bit, or where they part",
    description="Compare two run directories written by mjcbf run.",
    configure=_configure, handler=_handle)
