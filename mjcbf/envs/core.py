"""What the PettingZoo and Gymnasium environments share: one scene's world,
reset by seed, stepped with per-agent input commands.

One environment step:

1. the actions (n_controlled, nu) of the controlled agents (in
   ``World.controlled`` order) are clipped to each agent's input set (the
   vehicle's bounding box, then scaled towards zero into its input polygon
   ``G_in u <= h_in``); for a double integrator they are accelerations in
   [m/s^2];
2. agents that have reached their goal (terminated) are parked instead: a PD
   law holds them at the goal (point-mass vehicles) or they brake
   (:meth:`mjcbf.vehicles.base.Vehicle.brake`); they stay in the world as
   obstacles for the others;
3. with the safety filter on, :class:`mjcbf.filter.SafetyFilter` replaces
   these nominal inputs by the nearest safe ones, every physics step;
4. MuJoCo integrates ``frame_skip`` physics steps (``mj_step2`` then
   ``mj_step1``, so that the contacts read after each step are those of the
   new state), and :class:`mjcbf.sim.contacts.ContactMonitor` reads MuJoCo's
   contacts after each;
5. observations (:mod:`.observations`), rewards, terminations and the time
   limit (the scene's ``duration``) are computed.

A scene in space (3-D double integrators, quadrotors) works the same way:
positions, velocities and the observation's vectors have 3 entries
(:mod:`.observations`) and the actions are the vehicles' 3 inputs
(accelerations in [m/s^2]; a quadrotor's attitude controller flies them).

Reward of an agent for one environment step: ``progress * (d_before -
d_after) - contact * in_contact - action * |a|^2`` with ``d`` its distance to
its goal in [m] and ``a`` its (clipped) action; a parked agent gets only the
contact term.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import mujoco
import numpy as np

from ..controllers import METHODS
from ..errors import MjcbfError
from ..scenefile import load_scene
from ..sim.contacts import ContactMonitor
from ..spec import Scene
from ..world import World
from .inputs import ControlledGroup
from .observations import ObservationLayout, Observer
from .scenes import DEFAULT_SCENE, resolve_scene, scene_structure

_UNSTABLE = [int(w) for w in (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQPOS,
                              mujoco.mjtWarning.mjWARN_BADQVEL)]


def _real(v: Any) -> bool:
    """A real number (numpy's too), not a bool."""
    return not isinstance(v, bool) and isinstance(v, (int, float, np.integer, np.floating))


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the reward terms.

    Attributes:
        progress: Per [m] of distance to the goal removed in a step.
        contact: Penalty of a step in which the agent is in MuJoCo contact.
        action: Penalty per squared unit of input (|a|^2, a in the vehicle's
            input units, [m/s^2] for a double integrator).
    """

    progress: float = 1.0
    contact: float = 10.0
    action: float = 0.01

    def __post_init__(self):
        for field, arg in (("progress", "progress_weight"), ("contact", "contact_penalty"),
                           ("action", "action_penalty")):
            v = getattr(self, field)
            if not _real(v) or not math.isfinite(v):
                raise MjcbfError(f"{arg}: must be a finite number, got {v!r}")


@dataclass
class StepOutcome:
    """One environment step of all controlled agents (n = n_controlled).

    Attributes:
        obs: Observations (n, obs_size) float32.
        reward: Rewards (n,).
        terminated: At the goal at the end of this step or before (n,) bool.
        truncated: The time limit was reached (or the simulation diverged).
        contact: In MuJoCo contact during the step (n,) bool.
        distance: Distance to the goal (n,), in [m].
        correction: The filter's correction (n,) (largest over the step's
            physics steps), or ``None`` without a filter.
        diverged: MuJoCo found the state unstable (the episode is truncated).
    """

    obs: np.ndarray
    reward: np.ndarray
    terminated: np.ndarray
    truncated: bool
    contact: np.ndarray
    distance: np.ndarray
    correction: np.ndarray | None
    diverged: bool = False


class EnvCore:
    """A scene's world stepped with actions of all controlled agents.

    Args:
        scene: A path, shipped scene name, built-in formation kind, scene
            document or :class:`Scene` (see :func:`mjcbf.envs.scenes.resolve_scene`).
        safety_filter: Pass the actions through :class:`mjcbf.filter.SafetyFilter`.
        method: The filter's method.
        frame_skip: Physics steps per environment step (the action is held).
        max_neighbours: Neighbour slots of an observation.
        max_obstacles: Obstacle slots of an observation.
        sensing_radius: Neighbours farther than this are not observed, in [m].
        rewards: Reward weights.
        agents: Number of agents of the scene's formation (``formation.agents``).
        overrides: ``key=value`` scene overrides (as ``mjcbf run --set``).

    Attributes:
        world: The compiled world (rebuilt by :meth:`reset` only when a new
            seed changes more than the start states).
        scene: The scene of the current episode.
        filter: The episode's :class:`~mjcbf.filter.SafetyFilter` (``None`` when off).
        monitor: The episode's :class:`~mjcbf.sim.contacts.ContactMonitor`.
        done: Controlled agents that have reached their goal (n,) bool.
        distance: Their distances to their goals now (n,), in [m].
        P, V: All agents' positions and velocities now (N, d), in [m], [m/s]
            (``d`` = ``world.dim``, 2 or 3).
        layout: The observation layout (its ``dim`` is the world's, set when
            the world is built).
    """

    def __init__(self, scene: str | Path | Mapping[str, Any] | Scene = DEFAULT_SCENE, *,
                 safety_filter: bool = True, method: str = "cbfvo", frame_skip: int = 1,
                 max_neighbours: int = 4, max_obstacles: int = 2,
                 sensing_radius: float = math.inf, rewards: RewardWeights = RewardWeights(),
                 agents: int | None = None, overrides: Sequence[str] = ()):
        if int(frame_skip) != frame_skip or frame_skip < 1:
            raise MjcbfError(f"frame_skip: must be an integer >= 1, got {frame_skip!r}")
        if int(max_neighbours) != max_neighbours or max_neighbours < 0:
            raise MjcbfError(f"max_neighbours: must be an integer >= 0, got {max_neighbours!r}")
        if int(max_obstacles) != max_obstacles or max_obstacles < 0:
            raise MjcbfError(f"max_obstacles: must be an integer >= 0, got {max_obstacles!r}")
        if not _real(sensing_radius) or not sensing_radius > 0:
            raise MjcbfError(f"sensing_radius: must be a number > 0 (inf: every agent), "
                             f"got {sensing_radius!r}")
        if not isinstance(method, str):
            raise MjcbfError(f"method: expected a method name, got {type(method).__name__}")
        METHODS.get(method)   # (an unknown name fails here, with or without the filter)
        self._source, self._overrides, self._fixed = resolve_scene(scene, agents, overrides)
        self.safety_filter = bool(safety_filter)
        self.method = method
        self.frame_skip = int(frame_skip)
        self.layout = ObservationLayout(int(max_neighbours), int(max_obstacles))  # dim: _build
        self.sensing_radius = float(sensing_radius)
        self.rewards = rewards
        self.world: World | None = None
        self.filter = None
        self.distance = np.zeros(0)
        self.generation = 0
        self.reset()

    # -- scene and world ------------------------------------------------------------

    def _load(self, seed: int | None) -> Scene:
        if self._fixed is not None:
            return self._fixed
        return load_scene(self._source, overrides=self._overrides, seed=seed)

    def _build(self, scene: Scene) -> None:
        world = World(scene)
        ctrl = world.controlled
        if len(ctrl) == 0:
            raise MjcbfError(f"{scene.source}: agents: the environments need at least one "
                             f"controlled (not passive) agent")
        nus = {g.vehicle.nu for g in world.groups if np.any(~world.passive[g.index])}
        if len(nus) != 1:
            raise MjcbfError(f"{scene.source}: dynamics: the environments need one input size "
                             f"for all controlled agents, got {sorted(nus)}")
        self.world = world
        self.scene = scene
        self.nu = nus.pop()
        self.groups = [ControlledGroup(world, g, scene.timestep) for g in world.groups
                       if np.any(~world.passive[g.index])]
        n = self._n = int(len(ctrl))
        self.action_low = np.zeros((n, self.nu))
        self.action_high = np.zeros((n, self.nu))
        for gr in self.groups:
            self.action_low[gr.pos] = gr.low
            self.action_high[gr.pos] = gr.high
        self.goal = world.goal[ctrl]
        self.tolerance = np.asarray(world.param_array("goal_tolerance"))[ctrl]
        obstacles = scene.obstacles
        self.layout = dataclasses.replace(self.layout, dim=world.dim)
        self.observer = Observer(
            self.layout, ctrl, self.goal,
            np.array([o.position for o in obstacles], dtype=float).reshape(-1, world.dim),
            np.array([o.bounding_radius for o in obstacles], dtype=float),
            self.sensing_radius)
        self.generation += 1  # a renderer made for an older world is remade

    @property
    def at_goal(self) -> np.ndarray:
        """Controlled agents within their goal tolerance now (n,) bool (the
        environments' ``info["at_goal"]``; :attr:`done` also counts earlier)."""
        return self.distance <= self.tolerance

    @property
    def n_controlled(self) -> int:
        """Number of controlled agents."""
        return self._n

    @property
    def agent_names(self) -> list[str]:
        """Names of the controlled agents: the scene's, else ``agent_<index>``."""
        return [self.scene.agents[i].name or f"agent_{i}" for i in self.world.controlled]

    @property
    def dt(self) -> float:
        """Simulated time of one environment step, in [s]."""
        return self.scene.timestep * self.frame_skip

    @property
    def max_steps(self) -> int:
        """Environment steps until the scene's duration."""
        return int(math.ceil(self.scene.steps / self.frame_skip))

    # -- episode --------------------------------------------------------------------

    def reset(self, scene_seed: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Start an episode.

        Args:
            scene_seed: Seed of the scene's random choices (start noise); ``None``:
                the scene's own ``seed``. A :class:`Scene` given as such is
                used as it is.

        Returns:
            ``(obs, contact)``: observations (n, obs_size) float32 and the
            agents in MuJoCo contact at the start (n,) bool.
        """
        scene = self._load(scene_seed)
        if self.world is None or scene_structure(scene) != scene_structure(self.world.scene):
            self._build(scene)
        else:
            # Same compiled model: only the start states differ.
            self.world.scene = scene
            self.scene = scene
            self.world.reset()
        world = self.world
        self.filter = self._make_filter() if self.safety_filter else None
        self.monitor = ContactMonitor(world.model, world.agent_geoms, world.obstacle_geoms,
                                      clearance_every=2 ** 62, dim=world.dim)
        self.monitor.update(world.data)
        self.steps = 0
        n = self.n_controlled
        self.done = np.zeros(n, dtype=bool)
        _, P, V = world.read(world.data)
        self.distance = np.linalg.norm(P[world.controlled] - self.goal, axis=1)
        self.P, self.V = P, V
        return self.observer(P, V), self.monitor.in_contact[world.controlled].copy()

    def _make_filter(self):
        from ..filter import SafetyFilter

        return SafetyFilter(self.world, method=self.method)

    def clip(self, actions: np.ndarray) -> np.ndarray:
        """Actions (n, nu) clipped to each agent's input set."""
        U = np.empty((self.n_controlled, self.nu))
        for gr in self.groups:
            U[gr.pos] = gr.clip(actions[gr.pos])
        return U

    def step(self, actions: np.ndarray) -> StepOutcome:
        """One environment step with ``actions`` (n_controlled, nu), in the
        vehicle's input units (double integrator: [m/s^2])."""
        world = self.world
        model, data = world.model, world.data
        ctrl = world.controlled
        a = np.asarray(actions, dtype=float)
        if a.shape != (self.n_controlled, self.nu):
            raise ValueError(f"actions: expected shape ({self.n_controlled}, {self.nu}), "
                             f"got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError("actions: must be finite")
        a = self.clip(a)
        parked = self.done.copy()
        contact = np.zeros(self.n_controlled, dtype=bool)
        correction = np.zeros(self.n_controlled) if self.filter is not None else None
        diverged = False
        for _ in range(self.frame_skip):
            nominal = a
            if parked.any():
                nominal = a.copy()
                nominal[parked] = self._park()[parked]
            if self.filter is not None:
                U, _ = self.filter.filter(data, nominal, diagnostics=False)
                self.filter.apply(data, U)
                np.maximum(correction, np.linalg.norm(U - nominal, axis=1), out=correction)
            else:
                self._write(nominal)
            mujoco.mj_step2(model, data)
            mujoco.mj_step1(model, data)
            if any(data.warning[w].number > 0 for w in _UNSTABLE):
                diverged = True
                break
            self.monitor.update(data)
            contact |= self.monitor.in_contact[ctrl]
        _, P, V = world.read(data)
        self.P, self.V = P, V
        dist = np.linalg.norm(P[ctrl] - self.goal, axis=1)
        w = self.rewards
        reward = (w.progress * (self.distance - dist) - w.contact * contact
                  - w.action * np.einsum("kn,kn->k", a, a))
        reward[parked] = -w.contact * contact[parked]
        self.distance = dist
        self.done |= self.at_goal
        self.steps += 1
        truncated = bool(diverged or self.steps >= self.max_steps)
        obs = self.observer(P, V)
        if not np.all(np.isfinite(obs)):
            diverged = truncated = True
            obs = np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)
        return StepOutcome(obs, reward, self.done.copy(), truncated, contact, dist,
                           correction, diverged)

    def _write(self, U: np.ndarray) -> None:
        data = self.world.data
        for gr in self.groups:
            gr.vehicle.write_ctrl(data, U[gr.pos], gr.rows)

    def _park(self) -> np.ndarray:
        """Inputs (n, nu) that hold each agent at its goal (:meth:`ControlledGroup.park`)."""
        data = self.world.data
        U = np.zeros((self.n_controlled, self.nu))
        for gr in self.groups:
            U[gr.pos] = gr.park(gr.vehicle.read_state(data))
        return U

    @property
    def contact_all(self) -> np.ndarray:
        """Every agent's MuJoCo contact after the last physics step (N,) bool."""
        return self.monitor.in_contact

    @property
    def collisions(self) -> int:
        """Contact onsets (agent-agent plus agent-obstacle) since the reset."""
        rep = self.monitor.report
        return rep.collisions + rep.obstacle_collisions

    def state(self) -> np.ndarray:
        """Global state (N * 2 d,) float32: every agent's position (d) in [m]
        and velocity (d) in [m/s], agent by agent ((x, y, vx, vy) in the
        plane, (x, y, z, vx, vy, vz) in space)."""
        return np.concatenate([self.P, self.V], axis=1).astype(np.float32).ravel()


__all__ = ["EnvCore", "StepOutcome", "RewardWeights"]


def make_core(scene, *, safety_filter: bool, render_mode: str | None, render_modes,
              max_neighbours: int, max_obstacles: int, frame_skip: int, method: str,
              sensing_radius: float, contact_penalty: float, action_penalty: float,
              progress_weight: float, n_agents: int | None, overrides: Sequence[str]
              ) -> EnvCore:
    """The :class:`EnvCore` of an environment's constructor arguments (the
    PettingZoo and Gymnasium environments share them), after checking
    ``render_mode`` against ``render_modes``."""
    if render_mode is not None and render_mode not in render_modes:
        raise ValueError(f"render_mode: must be None or 'rgb_array', got {render_mode!r}")
    return EnvCore(scene, safety_filter=safety_filter, method=method, frame_skip=frame_skip,
                   max_neighbours=max_neighbours, max_obstacles=max_obstacles,
                   sensing_radius=sensing_radius,
                   rewards=RewardWeights(progress_weight, contact_penalty, action_penalty),
                   agents=n_agents, overrides=overrides)
