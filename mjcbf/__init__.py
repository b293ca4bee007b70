"""mjcbf: CBF-VO multi-agent collision avoidance, simulated and contact-checked in MuJoCo.

Quick use::

    import mjcbf
    scene = mjcbf.load_scene("scenes/circle12.toml")
    result = mjcbf.run(scene)
    print(result.metrics["collisions"], result.metrics["episode_time"])
"""

from __future__ import annotations

import os

# Headless by default; a user's own MUJOCO_GL wins. Must precede importing mujoco.
os.environ.setdefault("MUJOCO_GL", "egl")

_mujoco_gl_error: tuple[str, str] | None = None
try:
    import mujoco  # noqa: F401,E402  (reads MUJOCO_GL once, here)
except (RuntimeError, AttributeError, ImportError, OSError) as _exc:
    # An unknown or unloadable MUJOCO_GL fails inside `import mujoco`. Simulate
    # without rendering; mjcbf.render reports it in one line if a video is asked for.
    import sys as _sys

    _mujoco_gl_error = (os.environ.get("MUJOCO_GL", ""),
                        f"{type(_exc).__name__}: {(str(_exc).splitlines() or [''])[0]}")
    for _m in [m for m in _sys.modules if m.split(".")[0] in ("mujoco", "OpenGL")]:
        del _sys.modules[_m]
    os.environ["MUJOCO_GL"] = "disable"
    import mujoco  # noqa: F401,E402

from .errors import MjcbfError, ParameterError, RenderError, SceneError  # noqa: E402
from .params import Params  # noqa: E402
from .scene import AgentSpec, ObstacleSpec, Scene, load_scene  # noqa: E402
from .world import World, build_world  # noqa: E402
from .sim import RunResult, run, write_run  # noqa: E402
from . import plugins  # noqa: E402,F401

from .version import __version__  # noqa: E402

__all__ = ["MjcbfError", "ParameterError", "RenderError", "SceneError", "Params", "AgentSpec",
           "ObstacleSpec", "Scene", "load_scene", "World", "build_world", "RunResult", "run",
           "write_run", "__version__"]
