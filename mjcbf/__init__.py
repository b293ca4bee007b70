"""mjcbf: CBF-VO multi-agent collision avoidance, simulated and contact-checked in MuJoCo.

Quick use::

    import mjcbf
    scene = mjcbf.load_scene("scenes/circle12.toml")
    result = mjcbf.run(scene)
    print(result.metrics["collisions"], result.metrics["episode_time"])
"""

from __future__ import annotations

from . import headless  # noqa: F401  (MUJOCO_GL=egl by default; before anything imports mujoco)
from . import numerics as _numerics

_numerics.select_piqp_build()   # (MJCBF_NUMERICS=portable: before anything imports piqp)
from .errors import MjcbfError, ParameterError, RenderError, SceneError
from .params import Params
from .spec import AgentSpec, ObstacleSpec, Scene
from .scenefile import load_scene
from .world import World, build_world
from .byom import attach
from .filter import SafetyFilter
from .sim import RunResult, run, write_run
from .version import __version__

__all__ = ["MjcbfError", "ParameterError", "RenderError", "SceneError", "Params", "AgentSpec",
           "ObstacleSpec", "Scene", "load_scene", "World", "build_world", "RunResult", "run",
           "write_run", "SafetyFilter", "attach", "__version__"]
