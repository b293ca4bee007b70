"""A Gymnasium ``Env`` for centralised control of every controlled agent of a
scene: one action (n_controlled * nu) and one observation (n_controlled *
obs_size), the per-agent ones of :mod:`mjcbf.envs.core` concatenated in
``World.controlled`` order.

::

    import gymnasium
    import mjcbf.envs  # registers mjcbf/CircleSwap-v0
    env = gymnasium.make("mjcbf/CircleSwap-v0", safety_filter=True)
    obs, info = env.reset(seed=0)

The reward is the sum of the agents' rewards; the episode terminates when
every agent has reached its goal (each is parked there when it arrives) and
is truncated at the scene's duration.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

try:
    import gymnasium
except ImportError as exc:  # pragma: no cover - the envs extra is missing
    raise ImportError(f"mjcbf.envs.gym_env needs gymnasium ({exc}); "
                      f"pip install 'mjcbf[envs]'") from exc

from ..errors import MjcbfError
from ..spec import Scene
from .core import make_core
from .scenes import DEFAULT_SCENE, SEED_RANGE, check_seed


class SwapEnv(gymnasium.Env):
    """All controlled agents of a scene under one policy.

    Args:
        scene: A path, shipped scene name, built-in formation kind, scene
            document or :class:`mjcbf.Scene`.
        safety_filter: Pass every action through the CBF-VO safety filter.
        render_mode: ``None`` or ``"rgb_array"``.
        max_neighbours, max_obstacles, frame_skip, method, sensing_radius,
        contact_penalty, action_penalty, progress_weight, n_agents, overrides,
        render_size: As :func:`mjcbf.envs.parallel_env`.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, scene: str | Path | Mapping[str, Any] | Scene = DEFAULT_SCENE,
                 safety_filter: bool = True, render_mode: str | None = None,
                 max_neighbours: int = 4, max_obstacles: int = 2, frame_skip: int = 1,
                 method: str = "cbfvo", sensing_radius: float = math.inf,
                 contact_penalty: float = 10.0, action_penalty: float = 0.01,
                 progress_weight: float = 1.0, n_agents: int | None = None,
                 overrides: Sequence[str] = (), render_size: tuple[int, int] = (640, 480)):
        self.core = make_core(scene, safety_filter=safety_filter, render_mode=render_mode,
                              render_modes=self.metadata["render_modes"],
                              max_neighbours=max_neighbours, max_obstacles=max_obstacles,
                              frame_skip=frame_skip, method=method,
                              sensing_radius=sensing_radius, contact_penalty=contact_penalty,
                              action_penalty=action_penalty, progress_weight=progress_weight,
                              n_agents=n_agents, overrides=overrides)
        core = self.core
        self.render_mode = render_mode
        self.render_size = tuple(render_size)
        self.metadata = dict(self.metadata, render_fps=1.0 / core.dt)
        self.agent_names = list(core.agent_names)
        n = core.n_controlled
        low, high = core.layout.bounds()
        self.observation_space = gymnasium.spaces.Box(np.tile(low, n), np.tile(high, n),
                                                      dtype=np.float32)
        self.action_space = gymnasium.spaces.Box(core.action_low.ravel().astype(np.float32),
                                                 core.action_high.ravel().astype(np.float32),
                                                 dtype=np.float32)
        self._renderer = None
        self._reset_once = False

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode. ``seed`` seeds the scene (start noise) and
        ``self.np_random``; without one, the first reset uses the scene's own
        seed and later ones draw a seed from ``self.np_random``. ``options``
        is accepted and unused."""
        # (not self._np_random: reading env.np_random before the first reset makes one)
        first = not self._reset_once
        self._reset_once = True
        if seed is not None:
            check_seed(seed)
        if seed is None and first:
            super().reset(seed=self.core.scene.seed)
            scene_seed = None
        else:
            super().reset(seed=seed)
            scene_seed = int(seed) if seed is not None else \
                int(self.np_random.integers(SEED_RANGE))
        obs, contact = self.core.reset(scene_seed)
        if self._renderer is not None:
            self._renderer.restart()
        core = self.core
        n = core.n_controlled
        info = self._info(contact, core.distance.copy(), core.at_goal,
                          core.done.copy(), np.zeros(n) if core.filter is not None else None,
                          False)
        return obs.ravel(), info

    def step(self, action: np.ndarray):
        core = self.core
        A = np.asarray(action, dtype=float)
        if A.size != core.n_controlled * core.nu:
            raise MjcbfError(f"action: expected {core.n_controlled * core.nu} values "
                             f"({core.n_controlled} agents x {core.nu}), got shape {A.shape}")
        out = core.step(A.reshape(core.n_controlled, core.nu))
        if self._renderer is not None:
            self._renderer.record()
        terminated = bool(np.all(out.terminated))
        truncated = bool(out.truncated) and not terminated
        info = self._info(out.contact, out.distance, core.at_goal,
                          out.terminated, out.correction, out.diverged)
        return out.obs.ravel(), float(out.reward.sum()), terminated, truncated, info

    def _info(self, contact: np.ndarray, distance: np.ndarray, at_goal: np.ndarray,
              reached: np.ndarray, correction: np.ndarray | None, diverged: bool
              ) -> dict[str, Any]:
        """``contact``, ``distance`` [m], ``at_goal`` (within the goal
        tolerance now, as the PettingZoo environment's), ``reached`` (at the
        goal now or before: the episode terminates when every agent has)
        (n,) arrays per agent, ``collisions`` (contact onsets so far),
        ``filter_correction`` (n,) with the filter, ``diverged`` when MuJoCo
        found the state unstable."""
        info: dict[str, Any] = {"contact": np.asarray(contact, dtype=bool).copy(),
                                "distance": np.asarray(distance, dtype=float).copy(),
                                "at_goal": np.asarray(at_goal, dtype=bool).copy(),
                                "reached": np.asarray(reached, dtype=bool).copy(),
                                "collisions": int(self.core.collisions)}
        if correction is not None:
            info["filter_correction"] = np.asarray(correction, dtype=float).copy()
        if diverged:
            info["diverged"] = True
        return info

    def render(self) -> np.ndarray | None:
        """The current frame (H, W, 3) uint8 with ``render_mode="rgb_array"``."""
        if self.render_mode is None:
            gymnasium.logger.warn("render: called without a render_mode "
                                  "(gymnasium.make(..., render_mode='rgb_array'))")
            return None
        if self._renderer is None:
            from .rendering import EnvRenderer

            self._renderer = EnvRenderer(self.core, self.render_size)
            self._renderer.restart()
        return self._renderer.frame()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


__all__ = ["SwapEnv"]
