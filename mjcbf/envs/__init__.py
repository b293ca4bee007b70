"""Reinforcement-learning environments of mjcbf scenes, with the CBF-VO
safety filter optionally between the policy and MuJoCo.

* :func:`parallel_env` (:mod:`.pettingzoo_env`): a PettingZoo ``ParallelEnv``,
  one agent per controlled scene agent; :mod:`.swap_v0` is the same under
  PettingZoo's module conventions (``swap_v0.parallel_env``, ``swap_v0.env``).
* :class:`SwapEnv` (:mod:`.gym_env`): a Gymnasium ``Env`` for centralised
  control, registered as ``mjcbf/CircleSwap-v0`` when this package is imported.
* :class:`EnvCore` (:mod:`.core`): the world, step, observations and rewards
  both share; it needs neither PettingZoo nor Gymnasium.

PettingZoo and Gymnasium are the optional extra ``mjcbf[envs]``; they are
imported only when an environment class is first used (``import mjcbf``
never imports this package).
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

from .registration import CIRCLE_SWAP_ID, register_envs

_LAZY = {
    "parallel_env": "pettingzoo_env", "SwapParallelEnv": "pettingzoo_env",
    "SwapEnv": "gym_env",
    "EnvCore": "core", "RewardWeights": "core", "StepOutcome": "core",
    "ObservationLayout": "observations",
}


def __getattr__(name: str) -> Any:
    if name == "swap_v0":   # (PettingZoo's module convention: mjcbf.envs.swap_v0.env())
        return import_module(f"{__name__}.swap_v0")
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(import_module(f"{__name__}.{module}"), name)


register_envs()

__all__ = ["parallel_env", "SwapParallelEnv", "SwapEnv", "EnvCore", "RewardWeights",
           "StepOutcome", "ObservationLayout", "CIRCLE_SWAP_ID", "register_envs"]
