"""``mjcbf plot``: trajectory figures of saved run directories."""

from __future__ import annotations

import argparse

from .common import Command


def _configure(p: argparse.ArgumentParser) -> None:
    from ..plot import configure_plot

    configure_plot(p)


def _handle(args: argparse.Namespace) -> int:
    from ..plot import handle_plot

    return handle_plot(args)


COMMAND = Command(
    help="draw trajectory figures of run directories (png, pdf, svg)",
    description="Draw the paths of one or more run directories, one panel each.",
    configure=_configure, handler=_handle)
