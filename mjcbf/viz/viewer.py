"""``mjcbf view SCENE``: the interactive MuJoCo viewer with the controller live.

The controller is installed with ``mujoco.set_mjcb_control``, so the viewer's
own physics loop calls it at every step. Needs a display (GLFW); headless
machines get a one-line error.
"""

from __future__ import annotations

import os

from ..errors import MjcbfError


def view(scene) -> int:
    """Open the interactive viewer on ``scene`` with its controller installed."""
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        raise MjcbfError("view: no display (DISPLAY is not set); the interactive viewer needs "
                         "one; use 'mjcbf run SCENE --video out.mp4' on headless machines")
    import mujoco
    import mujoco.viewer

    from ..controllers import make_controller
    from ..world import World

    world = World(scene)
    controller = make_controller(scene.method, world)
    mujoco.set_mjcb_control(controller)
    try:
        mujoco.viewer.launch(world.model, world.data)
    finally:
        mujoco.set_mjcb_control(None)
    return 0

