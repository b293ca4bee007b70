"""Perturbations of a run: what the controller sees, when its commands act, and
what the bodies really are.

A scene selects them with a ``[perturbation]`` table; every level defaults to
"off"::

    [perturbation]
    position_noise = 0.05     # std of Gaussian noise on observed positions, in [m]
    velocity_noise = 0.05     # std of Gaussian noise on observed velocities, in [m/s]
    delay_steps = 2           # commands act this many control steps late
    disturbance_force = 0.5   # std of a random force on each agent body, per axis, in [N]
    mass_scale = 1.3          # true mass / the mass the controller assumes
    seed = 7                  # default: the scene's seed

They work with any controller (:func:`apply` wraps it in :class:`Perturbed`):

* **Observation noise**: positions: around the controller's computation, the
  ``qpos`` entries of every agent's slide joints (the planar position of a
  disc agent or a bicycle; passive agents included, since the controller
  observes them too) get fresh white Gaussian noise, restored right after, so
  the physics never sees it (the wheeled car's x, y and z slides get it too;
  its z is not observed, and its attitude, a ball joint, gets none).
  In a 3-D scene every agent's x, y and z slides get it (the sphere agent,
  and the quadrotor's centre of mass; its attitude gets none).
  Velocities: every agent's observed reference-point velocity gets noise
  ``dv`` (N, d) (``d`` = :attr:`mjcbf.world.World.dim`, 2 or 3) through the
  controller's observation hook and
  :meth:`mjcbf.vehicles.base.Vehicle.with_velocity_noise`, so it reaches
  every vehicle (a bicycle's speed and heading follow ``v + dv``).
* **Control delay**: the command computed at step ``t`` is applied at step
  ``t + k``; the first ``k`` steps apply zero (the agents coast). The delay
  acts on ``ctrl``, so for the quadrotor it delays the rotor thrusts (its
  attitude loop included), and its first ``k`` steps have the rotors off.
* **Disturbance force**: each step, every controlled agent's root body gets a
  fresh random force through ``data.xfrc_applied`` (set in the control
  callback, which MuJoCo calls before it accumulates applied forces, so it
  acts in the same ``mj_step`` in both loop modes): planar (x, y) in a
  planar scene, (x, y, z) in a 3-D one (the quadrotor's free body, applied at
  its centre of mass, in the world frame).
* **Mass scaling**: every agent body's mass and inertia are multiplied by
  ``mass_scale`` after the world is compiled; the actuators keep their
  nominal gear, so a commanded acceleration ``u`` gives ``u / mass_scale``
  (the quadrotor's controller keeps its nominal mass: its thrusts lift
  ``1 / mass_scale`` of the weight they were computed for).

In a 3-D scene an agent that has no slide joint cannot take position noise,
and one without a collision geom cannot take the disturbance force: the run
is refused with a one-line error naming the field
(``perturbation.position_noise`` / ``perturbation.disturbance_force``).
Planar scenes keep their behaviour (such agents get none, silently).

All randomness comes from one generator seeded with ``seed``.
"""

from __future__ import annotations

import collections

import mujoco
import numpy as np

from ..errors import ParameterError
from ..spec import Scene
from ..tables.perturbation import Perturbation


def from_scene(scene: Scene) -> Perturbation:
    """The scene's perturbation (all off when it has no ``[perturbation]`` table)."""
    return scene.table("perturbation")  # type: ignore[return-value]


# ---------------------------------------------------------------------------
# Where each perturbation acts in the compiled model.


def _agents_with_slides(model: mujoco.MjModel, bodies: list[np.ndarray]) -> np.ndarray:
    """Mask (N,) of agents with at least one slide joint in their bodies."""
    slide = mujoco.mjtJoint.mjJNT_SLIDE
    owner = {int(b): i for i, ids in enumerate(bodies) for b in ids}
    out = np.zeros(len(bodies), dtype=bool)
    for j in range(model.njnt):
        i = owner.get(int(model.jnt_bodyid[j]))
        if i is not None and model.jnt_type[j] == slide:
            out[i] = True
    return out


def _check_3d(world, perturbation: Perturbation) -> None:
    """One-line :class:`ParameterError` naming the field of a perturbation that
    some agent of a 3-D scene cannot take (planar scenes are not checked)."""
    if world.dim != 3:
        return
    names = [a.name or f"agent {i}" for i, a in enumerate(world.scene.agents)]
    if perturbation.position_noise > 0:
        bad = np.nonzero(~_agents_with_slides(world.model, world.agent_bodies()))[0]
        if len(bad):
            raise ParameterError(f"perturbation.position_noise: {names[bad[0]]} "
                                 f"({world.scene.agents[bad[0]].dynamics}) has no slide "
                                 "joint to offset")
    if perturbation.disturbance_force > 0:
        bad = [i for i in world.controlled if not len(world.agent_geoms[i])]
        if bad:
            raise ParameterError(f"perturbation.disturbance_force: {names[bad[0]]} "
                                 f"({world.scene.agents[bad[0]].dynamics}) has no "
                                 "collision geom whose body could be pushed")


def _slide_dofs(model: mujoco.MjModel, bodies: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """``qpos`` and ``qvel`` addresses of every slide joint of the agents' bodies."""
    body_set = set(int(b) for ids in bodies for b in ids)
    slide = mujoco.mjtJoint.mjJNT_SLIDE
    qpos, qvel = [], []
    for j in range(model.njnt):
        if model.jnt_type[j] == slide and int(model.jnt_bodyid[j]) in body_set:
            qpos.append(int(model.jnt_qposadr[j]))
            qvel.append(int(model.jnt_dofadr[j]))
    return np.array(qpos, dtype=np.int64), np.array(qvel, dtype=np.int64)


def scale_masses(world, scale: float) -> None:
    """Multiply every agent body's mass and inertia by ``scale`` (once per world;
    :meth:`mjcbf.world.World.scale_agent_masses`)."""
    world.scale_agent_masses(scale)


class Perturbed:
    """Any controller with observation noise, delay and disturbance forces.

    Callable as ``controller(model, data)`` like the controller it wraps
    (:attr:`controller`), and shares its ``stats``. Like :class:`~mjcbf.controllers.base.Controller`, a
    second call at the same ``data.time`` rewrites the last command without
    recomputing (and without drawing new noise).

    Args:
        inner: The controller to perturb.
        world: The compiled world.
        perturbation: The levels.
        seed: Seed of the random generator.
    """

    def __init__(self, inner, world, perturbation: Perturbation, seed: int):
        self.controller = inner
        self.world = world
        self.p = perturbation
        _check_3d(world, perturbation)
        # Planar scenes draw and push in (x, y) only, as before 3-D scenes existed.
        self.dim = int(world.dim)
        self.rng = np.random.default_rng([int(seed), 0x9E57])
        bodies = world.agent_bodies()
        self._qpos, self._qvel = _slide_dofs(world.model, bodies)
        # The body carrying each controlled agent's (first) collision geom takes
        # the disturbance force: it is the body that moves.
        self._push = np.array([int(world.model.geom_bodyid[world.agent_geoms[i][0]])
                               for i in world.controlled if len(world.agent_geoms[i])],
                              dtype=np.int64)
        self._queue: collections.deque[np.ndarray] = collections.deque()
        self._last_time: float | None = None
        self._applied: np.ndarray | None = None
        self._force: np.ndarray | None = None
        self._dv: np.ndarray | None = None
        if perturbation.velocity_noise > 0:
            inner.observation_filters.append(self._noisy_velocities)

    @property
    def stats(self):
        return self.controller.stats

    def _noisy_velocities(self, states, P, V):
        """Observation filter: this step's velocity noise, through each vehicle."""
        if self._dv is None:
            return states, P, V
        P, V = P.copy(), V.copy()
        out = []
        for g, X in zip(self.world.groups, states):
            X = g.vehicle.with_velocity_noise(X, self._dv[g.index])
            p, v, _, _ = g.vehicle.point_dynamics(X)
            P[g.index], V[g.index] = p, v
            out.append(X)
        return out, P, V

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.act(data)

    def act(self, data: mujoco.MjData, snapshot=None) -> None:
        """As :meth:`mjcbf.controllers.Controller.act`. With position noise
        the wrapped controller reads the noisy ``data`` itself (``snapshot``
        is the true state)."""
        if self._applied is not None and data.time == self._last_time:
            data.ctrl[:] = self._applied
            if self._force is not None:
                data.xfrc_applied[self._push, :self.dim] = self._force
            return
        p = self.p
        inner = self.controller
        n = self.world.n
        noisy = p.position_noise > 0 and len(self._qpos)
        dq = self.rng.normal(0.0, p.position_noise, len(self._qpos)) if noisy else None
        self._dv = self.rng.normal(0.0, p.velocity_noise, (n, self.dim)) \
            if p.velocity_noise > 0 else None
        if noisy:
            true_qpos = data.qpos[self._qpos].copy()
            data.qpos[self._qpos] = true_qpos + dq
            try:
                inner.act(data)
            finally:
                data.qpos[self._qpos] = true_qpos
        else:
            inner.act(data, snapshot)
        command = data.ctrl.copy()
        if p.delay_steps > 0:
            self._queue.append(command)
            if len(self._queue) > p.delay_steps:
                command = self._queue.popleft()
            else:
                command = np.zeros_like(command)
            data.ctrl[:] = command
        if p.disturbance_force > 0 and len(self._push):
            self._force = self.rng.normal(0.0, p.disturbance_force,
                                          (len(self._push), self.dim))
            data.xfrc_applied[self._push, :self.dim] = self._force
        self._applied = command
        self._last_time = data.time


def apply(scene: Scene, world, controller):
    """Apply the scene's ``[perturbation]`` to a run; returns the controller to use.

    Scales the agents' masses in ``world.model`` (once per world) and wraps
    ``controller`` when observation noise, delay or disturbance forces are on.
    Without a ``[perturbation]`` table it returns ``controller`` unchanged.
    """
    p = from_scene(scene)
    if not p.active:
        return controller
    scale_masses(world, p.mass_scale)
    if p.position_noise or p.velocity_noise or p.delay_steps or p.disturbance_force:
        seed = scene.seed if p.seed is None else p.seed
        return Perturbed(controller, world, p, seed)
    return controller


__all__ = ["Perturbation", "Perturbed", "apply", "from_scene", "scale_masses"]
