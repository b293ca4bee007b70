"""The swap environment under PettingZoo's module conventions::

    from mjcbf.envs import swap_v0
    env = swap_v0.parallel_env(scene="scenes/circle12.toml")   # ParallelEnv
    aec = swap_v0.env()                                        # AEC, via parallel_to_aec

Arguments are those of :func:`mjcbf.envs.pettingzoo_env.parallel_env`.
"""

from __future__ import annotations

from typing import Any

from pettingzoo.utils.conversions import parallel_to_aec

from .pettingzoo_env import SwapParallelEnv, parallel_env


def raw_env(**kwargs: Any):
    """The AEC form of :func:`parallel_env` (no wrappers)."""
    return parallel_to_aec(parallel_env(**kwargs))


def env(**kwargs: Any):
    """The AEC form of :func:`parallel_env`, as PettingZoo's ``<name>_v<k>.env()``."""
    return raw_env(**kwargs)


__all__ = ["parallel_env", "env", "raw_env", "SwapParallelEnv"]
