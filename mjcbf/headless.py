"""Import MuJoCo headless by default: ``MUJOCO_GL=egl`` unless the user set
another backend, and an unusable backend does not stop simulation.

An unknown or unloadable ``MUJOCO_GL`` fails inside ``import mujoco``; then
mujoco is imported again with rendering disabled, and :data:`GL_ERROR` keeps
what failed so that a video request can report it in one line
(:func:`mjcbf.viz.render.backend.check_backend`). The package imports this
module before anything else imports mujoco.
"""

from __future__ import annotations

import os
import sys

os.environ.setdefault("MUJOCO_GL", "egl")

GL_ERROR: tuple[str, str] | None = None
"""``(MUJOCO_GL value, one-line error)`` if importing mujoco with it failed."""

try:
    import mujoco  # noqa: F401  (reads MUJOCO_GL once, here)
except (RuntimeError, AttributeError, ImportError, OSError) as _exc:
    GL_ERROR = (os.environ.get("MUJOCO_GL", ""),
                f"{type(_exc).__name__}: {(str(_exc).splitlines() or [''])[0]}")
    for _m in [m for m in sys.modules if m.split(".")[0] in ("mujoco", "OpenGL")]:
        del sys.modules[_m]
    os.environ["MUJOCO_GL"] = "disable"
    import mujoco  # noqa: F401
