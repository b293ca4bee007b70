"""``mjcbf view``: the interactive MuJoCo viewer with the controller live."""

from __future__ import annotations

import argparse

from .common import Command, add_scene_arguments, load_cli_scene


def _handle(args: argparse.Namespace) -> int:
    from ..viz.viewer import view

    return view(load_cli_scene(args))


COMMAND = Command(
    help="open the interactive viewer with the controller running (needs a display)",
    description="Open MuJoCo's interactive viewer on a scene with its controller running at "
                "real time: a top-down view of a planar scene (an oblique one of a scene in "
                "space), goal markers and trails. "
                "Stepping ends with the scene's duration; the space bar pauses and resumes; "
                "close the window or press Ctrl-C to quit.",
    configure=add_scene_arguments, handler=_handle)
