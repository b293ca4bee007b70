"""``mjcbf sweep``: methods x agent counts x seeds, cached, with tables."""

from __future__ import annotations

import argparse

from .common import Command


def _configure(p: argparse.ArgumentParser) -> None:
    from ..sweep import configure_sweep

    configure_sweep(p)


def _handle(args: argparse.Namespace) -> int:
    from ..sweep import handle_sweep

    return handle_sweep(args)


COMMAND = Command(
    help="run a grid of methods, agent counts and seeds in parallel; write tables",
    description="Run every (method, agent count, seed) of a grid on a local process pool or "
                "a Dask cluster, reuse cached runs, and write the Table II-style summary.",
    configure=_configure, handler=_handle)
