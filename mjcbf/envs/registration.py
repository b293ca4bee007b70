"""Gymnasium registration of the environments (ids only: nothing heavy is
imported until ``gymnasium.make``)."""

from __future__ import annotations

CIRCLE_SWAP_ID = "mjcbf/CircleSwap-v0"
"""Gymnasium id of :class:`mjcbf.envs.gym_env.SwapEnv` (default scene: circle12)."""


def register_envs() -> bool:
    """Register :data:`CIRCLE_SWAP_ID` with Gymnasium (once; again is a no-op).

    Returns:
        Whether Gymnasium is installed (without it there is nothing to register).
    """
    try:
        import gymnasium
    except ImportError:
        return False
    if CIRCLE_SWAP_ID not in gymnasium.registry:
        gymnasium.register(id=CIRCLE_SWAP_ID, entry_point="mjcbf.envs.gym_env:SwapEnv")
    return True


__all__ = ["CIRCLE_SWAP_ID", "register_envs"]
