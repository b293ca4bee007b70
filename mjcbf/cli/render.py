"""``mjcbf render``: a video of a saved run directory."""

from __future__ import annotations

import argparse

from .common import Command


def _configure(p: argparse.ArgumentParser) -> None:
    from ..render import configure_render

    configure_render(p)


def _handle(args: argparse.Namespace) -> int:
    from ..render import handle_render

    return handle_render(args)


COMMAND = Command(
    help="render an mp4 of a saved run directory",
    description="Replay RUN_DIR's trajectory in its rebuilt world and render an H.264 mp4 "
                "off-screen (contacts in red, trails, velocity arrows).",
    configure=_configure, handler=_handle)
