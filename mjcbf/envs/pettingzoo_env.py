"""A PettingZoo ``ParallelEnv``: every controlled agent of a scene is one
PettingZoo agent, optionally behind the CBF-VO safety filter.

::

    from mjcbf.envs import parallel_env
    env = parallel_env(scene="scenes/circle12.toml", safety_filter=True)
    obs, infos = env.reset(seed=0)
    while env.agents:
        actions = {a: env.action_space(a).sample() for a in env.agents}
        obs, rewards, terminations, truncations, infos = env.step(actions)

Spaces, rewards and the step are those of :mod:`mjcbf.envs.core`. An agent
leaves ``env.agents`` when it reaches its goal (terminated; it stays in the
world, parked at its goal) or at the scene's duration (truncated).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

try:
    import gymnasium
    from pettingzoo import ParallelEnv
except ImportError as exc:  # pragma: no cover - the envs extra is missing
    raise ImportError(f"mjcbf.envs needs pettingzoo and gymnasium ({exc}); "
                      f"pip install 'mjcbf[envs]'") from exc

from ..errors import MjcbfError
from ..spec import Scene
from .core import make_core
from .scenes import DEFAULT_SCENE, next_scene_seed


class SwapParallelEnv(ParallelEnv):
    """The scene as a PettingZoo parallel environment (see :func:`parallel_env`)."""

    metadata = {"render_modes": ["rgb_array"], "name": "mjcbf_swap_v0",
                "is_parallelizable": True, "render_fps": 20}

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
        self.possible_agents = list(core.agent_names)
        self.agents = list(self.possible_agents)
        self._slot = {a: i for i, a in enumerate(self.possible_agents)}
        low, high = core.layout.bounds()
        self.observation_spaces = {a: gymnasium.spaces.Box(low, high, dtype=np.float32)
                                   for a in self.possible_agents}
        self.action_spaces = {
            a: gymnasium.spaces.Box(core.action_low[i].astype(np.float32),
                                    core.action_high[i].astype(np.float32), dtype=np.float32)
            for i, a in enumerate(self.possible_agents)}
        n = core.world.n
        self.state_space = gymnasium.spaces.Box(-np.inf, np.inf, (2 * core.world.dim * n,),
                                                dtype=np.float32)
        self._rng: np.random.Generator | None = None
        self._default_seed = core.scene.seed
        self._renderer = None

    def observation_space(self, agent: str) -> gymnasium.spaces.Box:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> gymnasium.spaces.Box:
        return self.action_spaces[agent]

    @property
    def world(self):
        """The :class:`mjcbf.World` being simulated."""
        return self.core.world

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        """Start an episode; ``seed`` seeds the scene (start noise), see
        :func:`next_scene_seed`. ``options`` is accepted and unused."""
        self._rng, scene_seed = next_scene_seed(self._rng, seed, self._default_seed)
        obs, contact = self.core.reset(scene_seed)
        if self.core.agent_names != self.possible_agents:
            raise ValueError("scene: a reseeded scene changed the agents' names")
        self.agents = list(self.possible_agents)
        if self._renderer is not None:
            self._renderer.restart()
        dist = self.core.distance
        at_goal = self.core.at_goal
        infos = {a: self._info(bool(contact[i]), float(dist[i]), bool(at_goal[i]), False,
                               0.0 if self.core.filter is not None else None)
                 for i, a in enumerate(self.agents)}
        return {a: obs[i] for i, a in enumerate(self.agents)}, infos

    def step(self, actions: dict[str, Any]):
        """Step every live agent; missing live agents' actions are zero,
        actions of agents that are gone are ignored."""
        if not self.agents:
            return {}, {}, {}, {}, {}
        core = self.core
        if not isinstance(actions, Mapping):
            raise MjcbfError(f"actions: expected a dict of agent name -> action, got "
                             f"{type(actions).__name__}")
        A = np.zeros((core.n_controlled, core.nu))
        for name, act in actions.items():
            i = self._slot.get(name)
            if i is None:
                raise ValueError(f"actions: unknown agent {name!r}")
            a = np.asarray(act, dtype=float)
            if a.size != core.nu:
                raise MjcbfError(f"actions[{name!r}]: expected {core.nu} values, got shape "
                                 f"{a.shape}")
            A[i] = a.reshape(core.nu)
        out = core.step(A)
        if self._renderer is not None:
            self._renderer.record()
        obs, rewards, terms, truncs, infos = {}, {}, {}, {}, {}
        reward, term = out.reward.tolist(), out.terminated.tolist()
        contact, dist = out.contact.tolist(), out.distance.tolist()
        at_goal = core.at_goal.tolist()
        corr = None if out.correction is None else out.correction.tolist()
        for a in self.agents:
            i = self._slot[a]
            obs[a] = out.obs[i]
            rewards[a] = reward[i]
            terms[a] = term[i]
            truncs[a] = out.truncated and not term[i]
            infos[a] = self._info(contact[i], dist[i], at_goal[i], out.diverged,
                                  None if corr is None else corr[i])
        self.agents = [a for a in self.agents if not (terms[a] or truncs[a])]
        return obs, rewards, terms, truncs, infos

    @staticmethod
    def _info(contact: bool, distance: float, at_goal: bool, diverged: bool,
              correction: float | None) -> dict[str, Any]:
        info: dict[str, Any] = {"contact": contact, "distance": distance, "at_goal": at_goal}
        if correction is not None:
            info["filter_correction"] = correction
        if diverged:
            info["diverged"] = True
        return info

    def state(self) -> np.ndarray:
        """Every agent's position and velocity (4 N,) float32 (see
        :meth:`mjcbf.envs.core.EnvCore.state`)."""
        return self.core.state()

    def render(self) -> np.ndarray | None:
        """The current frame (H, W, 3) uint8 with ``render_mode="rgb_array"``."""
        if self.render_mode is None:
            gymnasium.logger.warn("render: called without a render_mode "
                                  "(parallel_env(render_mode='rgb_array'))")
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


def parallel_env(scene: str | Path | Mapping[str, Any] | Scene = DEFAULT_SCENE,
                 safety_filter: bool = True, render_mode: str | None = None,
                 max_neighbours: int = 4, **kwargs: Any) -> SwapParallelEnv:
    """The scene as a PettingZoo ``ParallelEnv``.

    Args:
        scene: A path, shipped scene name (``"circle12"``), built-in formation
            kind, scene document or :class:`mjcbf.Scene`.
        safety_filter: Pass every action through the CBF-VO safety filter.
        render_mode: ``None`` or ``"rgb_array"``.
        max_neighbours: Neighbour slots of an observation.
        **kwargs: ``max_obstacles`` (2), ``frame_skip`` (1), ``method``
            (``"cbfvo"``), ``sensing_radius`` (inf, [m]), ``contact_penalty``
            (10), ``action_penalty`` (0.01), ``progress_weight`` (1),
            ``n_agents`` (the formation's agent count), ``overrides``
            (``key=value`` scene overrides), ``render_size`` ((640, 480) px).
    """
    return SwapParallelEnv(scene, safety_filter=safety_filter, render_mode=render_mode,
                           max_neighbours=max_neighbours, **kwargs)


__all__ = ["SwapParallelEnv", "parallel_env"]
