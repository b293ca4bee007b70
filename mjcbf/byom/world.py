"""The world and vehicle of a user's model: :class:`AttachedWorld` (a
:class:`~mjcbf.world.World`) and :class:`PlanarBodies` (its one vehicle
group, :class:`~mjcbf.vehicles.double_integrator.DoubleIntegrator` on the
model's own joints and actuators)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import mujoco
import numpy as np

from ..errors import MjcbfError
from ..params import Params
from ..spec import AgentSpec, Scene
from ..vehicles.double_integrator import DoubleIntegrator
from ..world import Group, World


@dataclass(frozen=True)
class Binding:
    """How one agent of the model is read and driven.

    Attributes:
        body: Body id. name: Body name. free: Free joint (else x/y slides).
        qpos, qvel: ``qpos`` / ``qvel`` addresses of x and y (2,) each.
        offset: Body origin minus ``(qpos_x, qpos_y)`` (2,), in [m].
        mass: Effective mass of the x and y dofs (2,), in [kg].
        ctrl: ``ctrl`` addresses of the x and y actuators (2,), or -1 (forces).
        scale: ``ctrl`` per unit of acceleration (2,), in [ctrl / (m/s^2)].
        geoms: Collision geom ids of the body and its descendants.
    """

    body: int
    name: str
    free: bool
    qpos: np.ndarray
    qvel: np.ndarray
    offset: np.ndarray
    mass: np.ndarray
    ctrl: np.ndarray
    scale: np.ndarray
    geoms: np.ndarray


class PlanarBodies(DoubleIntegrator):
    """Double integrators on the bodies of a user's model (one group).

    Everything but the addresses is :class:`DoubleIntegrator`'s (rows, PD
    reference, braking); :meth:`read_state` adds each body's offset so that
    ``p`` is the body origin in the world.
    """

    name = "attached"
    model_file = ""

    def __init__(self, model: mujoco.MjModel, bindings: Sequence[Binding],
                 params: Sequence[Params]):
        self.bindings = list(bindings)
        self.offset = np.array([b.offset for b in bindings]).reshape(-1, 2)
        self._ctrl = np.array([b.ctrl for b in bindings], dtype=np.int64).reshape(-1, 2)
        self._scale = np.array([b.scale for b in bindings]).reshape(-1, 2)
        self._mass = np.array([b.mass for b in bindings]).reshape(-1, 2)
        self._body = np.array([b.body for b in bindings], dtype=np.int64)
        super().__init__(model, [b.name + "/" for b in bindings], params)

    # DoubleIntegrator.__init__ looks its addresses up through these three.
    def joint_qpos(self, name: str) -> np.ndarray:
        return np.array([b.qpos["xy".index(name)] for b in self.bindings], dtype=np.int64)

    def joint_qvel(self, name: str) -> np.ndarray:
        return np.array([b.qvel["xy".index(name)] for b in self.bindings], dtype=np.int64)

    def actuator(self, name: str) -> np.ndarray:
        return self._ctrl[:, ["ax", "ay"].index(name)].copy()

    def geom_ids(self) -> list[np.ndarray]:
        return [b.geoms for b in self.bindings]

    @classmethod
    def build_mjcf(cls, spec, params, *, rgba, z):
        raise MjcbfError("dynamics: 'attached' agents come from a user's model "
                         "(mjcbf.attach); they cannot be built from a scene")

    def read_state(self, data: mujoco.MjData) -> np.ndarray:
        X = super().read_state(data)
        X[:, 0:2] += self.offset
        return X

    def set_initial_state(self, data: mujoco.MjData, specs: Sequence[AgentSpec]) -> None:
        pos = np.array([s.position for s in specs]) - self.offset
        vel = np.array([s.velocity for s in specs])
        data.qpos[self.qx], data.qpos[self.qy] = pos[:, 0], pos[:, 1]
        data.qvel[self.dx], data.qvel[self.dy] = vel[:, 0], vel[:, 1]
        self._prev_err = None

    def write_ctrl(self, data: mujoco.MjData, U: np.ndarray, rows: np.ndarray) -> None:
        """Accelerations ``U`` (k', 2) in [m/s^2]: ``ctrl`` of actuated bodies,
        ``xfrc_applied`` (force ``m u``, world frame) of the others."""
        rows = np.asarray(rows, dtype=np.int64)
        act = self._ctrl[rows, 0] >= 0
        if act.any():
            r = rows[act]
            data.ctrl[self._ctrl[r, 0]] = U[act, 0] * self._scale[r, 0]
            data.ctrl[self._ctrl[r, 1]] = U[act, 1] * self._scale[r, 1]
        if not act.all():
            r = rows[~act]
            data.xfrc_applied[self._body[r], 0:2] = U[~act] * self._mass[r]


class AttachedWorld(World):
    """A :class:`World` over a user's compiled model (see :func:`attach`).

    Attributes as :class:`World`'s; ``scene`` holds the agents (starts read
    from ``data``), the obstacles read from the model, ``timestep`` = the
    control period, and ``mjcf_root`` is ``None``. ``bindings``: one
    :class:`Binding` per agent.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, scene: Scene,
                 bindings: Sequence[Binding], obstacle_geoms: np.ndarray,
                 keyframe: int | None = None):
        self.scene = scene
        self.params = [scene.params] * len(bindings)
        self._param_arrays: dict[str, np.ndarray] = {}
        self._agent_bodies = None
        self._mass_scaled = False
        self.mjcf_root = None
        self.model, self.data = model, data
        self.keyframe = keyframe
        self.bindings = list(bindings)
        agents = scene.agents
        self.n = len(agents)
        self.radius = np.array([a.radius for a in agents], dtype=float)
        self.goal = np.array([a.goal for a in agents], dtype=float).reshape(-1, 2)
        self.passive = np.array([a.passive for a in agents], dtype=bool)
        self.controlled = np.nonzero(~self.passive)[0]
        vehicle = PlanarBodies(model, self.bindings, self.params)
        self.groups = [Group(vehicle, np.arange(self.n))]
        self.agent_geoms = [b.geoms for b in self.bindings]
        self.obstacle_geoms = np.asarray(obstacle_geoms, dtype=np.int64)

    def reset(self) -> None:
        """The model's initial state (its keyframe if :func:`attach` was given one)."""
        if self.keyframe is None:
            mujoco.mj_resetData(self.model, self.data)
        else:
            mujoco.mj_resetDataKeyframe(self.model, self.data, self.keyframe)
        mujoco.mj_forward(self.model, self.data)

    def agent_bodies(self) -> list[np.ndarray]:
        """Body ids of each agent (its body and descendants), list of N arrays."""
        if self._agent_bodies is None:
            self._agent_bodies = [subtree(self.model, b.body) for b in self.bindings]
        return self._agent_bodies


def subtree(model: mujoco.MjModel, body: int) -> np.ndarray:
    out = [body]
    for b in range(body + 1, model.nbody):  # children come after their parent
        if model.body_parentid[b] in out:
            out.append(b)
    return np.array(out, dtype=np.int64)
