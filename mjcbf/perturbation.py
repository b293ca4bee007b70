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

They work with any controller (:func:`apply` wraps it):

* **Observation noise**: around the inner controller's computation, the
  ``qpos``/``qvel`` entries of every agent's slide joints (positions and
  velocities of the reference point of a disc agent; passive agents included,
  since the controller observes them too) get fresh white Gaussian noise, and
  are restored right after, so the physics never sees it.
* **Control delay**: the command computed at step ``t`` is applied at step
  ``t + k``; the first ``k`` steps apply zero (the agents coast).
* **Disturbance force**: each step, every controlled agent's root body gets a
  fresh random planar force through ``data.xfrc_applied`` (set in the control
  callback, which MuJoCo calls before it accumulates applied forces, so it
  acts in the same ``mj_step`` in both loop modes).
* **Mass scaling**: every agent body's mass and inertia are multiplied by
  ``mass_scale`` after the world is compiled; the actuators keep their
  nominal gear, so a commanded acceleration ``u`` gives ``u / mass_scale``.

All randomness comes from one generator seeded with ``seed``.
"""

from __future__ import annotations

import collections

import mujoco
import numpy as np

from .spec import Scene
from .tables.perturbation import Perturbation


def from_scene(scene: Scene) -> Perturbation:
    """The scene's perturbation (all off when it has no ``[perturbation]`` table)."""
    return scene.table("perturbation")  # type: ignore[return-value]


# ---------------------------------------------------------------------------
# Where each perturbation acts in the compiled model.


def _agent_bodies(model: mujoco.MjModel, n: int) -> list[np.ndarray]:
    """Body ids of each agent (namescope ``agent<i>/``), list of N arrays."""
    out: list[list[int]] = [[] for _ in range(n)]
    for b in range(model.nbody):
        name = model.body(b).name
        if name.startswith("agent") and "/" in name:
            head = name.split("/", 1)[0][5:]
            if head.isdigit() and int(head) < n:
                out[int(head)].append(b)
    return [np.array(ids, dtype=np.int64) for ids in out]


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
    """Multiply every agent body's mass and inertia by ``scale`` (once per world)."""
    if scale == 1.0 or getattr(world, "_mass_scaled", False):
        return
    model = world.model
    for ids in _agent_bodies(model, world.n):
        model.body_mass[ids] *= scale
        model.body_inertia[ids] *= scale
    world._mass_scaled = True  # a world reused for a second run must not scale twice
    # Derived constants (subtree masses, inverse weights) follow the new masses;
    # a scratch MjData keeps the world's state untouched.
    mujoco.mj_setConst(model, mujoco.MjData(model))


class PerturbedController:
    """Wraps any controller with observation noise, delay and disturbance forces.

    Callable as ``controller(model, data)`` like the controller it wraps, and
    shares its ``stats``. Like :class:`~mjcbf.controllers.base.Controller`, a
    second call at the same ``data.time`` rewrites the last command without
    recomputing (and without drawing new noise).

    Args:
        inner: The controller to perturb.
        world: The compiled world.
        perturbation: The levels.
        seed: Seed of the random generator.
    """

    def __init__(self, inner, world, perturbation: Perturbation, seed: int):
        self.inner = inner
        self.world = world
        self.p = perturbation
        self.rng = np.random.default_rng([int(seed), 0x9E57])
        bodies = _agent_bodies(world.model, world.n)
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

    @property
    def stats(self):
        return self.inner.stats

    @property
    def name(self) -> str:
        return getattr(self.inner, "name", "controller")

    def __getattr__(self, item: str):
        # Anything else (e.g. a method's own counters) comes from the inner controller.
        if item == "inner":
            raise AttributeError(item)
        return getattr(self.inner, item)

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        if self._applied is not None and data.time == self._last_time:
            data.ctrl[:] = self._applied
            if self._force is not None:
                data.xfrc_applied[self._push, :2] = self._force
            return
        p = self.p
        noisy = (p.position_noise > 0 or p.velocity_noise > 0) and len(self._qpos)
        if noisy:
            true_qpos = data.qpos[self._qpos].copy()
            true_qvel = data.qvel[self._qvel].copy()
            dq = self.rng.normal(0.0, p.position_noise, len(self._qpos)) \
                if p.position_noise > 0 else 0.0
            dv = self.rng.normal(0.0, p.velocity_noise, len(self._qvel)) \
                if p.velocity_noise > 0 else 0.0
            data.qpos[self._qpos] = true_qpos + dq
            data.qvel[self._qvel] = true_qvel + dv
            try:
                self.inner(model, data)
            finally:
                data.qpos[self._qpos] = true_qpos
                data.qvel[self._qvel] = true_qvel
        else:
            self.inner(model, data)
        command = data.ctrl.copy()
        if p.delay_steps > 0:
            self._queue.append(command)
            if len(self._queue) > p.delay_steps:
                command = self._queue.popleft()
            else:
                command = np.zeros_like(command)
            data.ctrl[:] = command
        if p.disturbance_force > 0 and len(self._push):
            self._force = self.rng.normal(0.0, p.disturbance_force, (len(self._push), 2))
            data.xfrc_applied[self._push, :2] = self._force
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
        return PerturbedController(controller, world, p, seed)
    return controller


__all__ = ["Perturbation", "PerturbedController", "apply", "from_scene", "scale_masses"]
