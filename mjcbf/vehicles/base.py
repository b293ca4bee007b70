"""The vehicle interface: what a new vehicle must provide.

A vehicle is one Python class (subclass of :class:`Vehicle`, registered with
:data:`mjcbf.vehicles.VEHICLES`) plus one MJCF file in ``models/``.
One instance drives a *group* of agents of that kind, so every method works on
arrays with a leading agent axis ``k``; ``X`` is always the state of the whole
group (passive agents included, in group order), and controllers select the
rows they control from the results:

1. **MJCF** (:meth:`Vehicle.build_mjcf`): a fresh ``mjcf.RootElement`` per agent
   (dm_control attaches a model once), with the agent's true collision geoms
   named in :attr:`Vehicle.collision_geoms`, its actuators, radius and colour.
2. **State from MjData** (:meth:`Vehicle.read_state`): ``X`` of shape (k, nx).
3. **Control-affine form** (:meth:`Vehicle.f_g`): the paper's ``f(x)``, ``g(x)``,
   and, what the barrier rows need, the dynamics of the *reference point*
   (:meth:`Vehicle.point_dynamics`): its position ``p`` (k, 2), velocity ``v``
   (k, 2) and ``dv/dt = a + B u`` with ``a`` (k, 2) and ``B`` (k, 2, nu). Every
   CBF-VO row is linear in ``u`` through ``B``.
4. **Input bounds** (:meth:`Vehicle.input_rows`): linear rows ``G u <= h``,
   shapes (k, r, nu) and (k, r), that stay hard in every QP (input set), and
   speed rows that the fallback QP may relax.
5. **Commands to ctrl** (:meth:`Vehicle.write_ctrl`), a reference law
   (:meth:`Vehicle.reference`) and a braking input for the last-resort
   fallback (:meth:`Vehicle.brake`).
"""

from __future__ import annotations

import abc
from importlib import resources
from pathlib import Path
from typing import ClassVar, Sequence

import mujoco
import numpy as np
from dm_control import mjcf

from ..params import Params
from ..spec import AgentSpec


def model_path(filename: str) -> Path:
    """Path of an MJCF file shipped in ``models/``.

    An installed package has them as ``mjcbf.models`` (``pyproject.toml`` maps
    the top-level ``models/`` there); a source checkout run without
    installing (``python -m mjcbf`` in the repository) reads ``models/``
    beside the package.
    """
    try:
        return Path(str(resources.files("mjcbf.models").joinpath(filename)))
    except ModuleNotFoundError:
        return Path(__file__).resolve().parents[2] / "models" / filename


class Vehicle(abc.ABC):
    """A vehicle model driving a group of ``k`` agents of one kind.

    Class attributes:
        name: Registry name used in scene files (``dynamics = "..."``).
        nx: State dimension.
        nu: Input dimension.
        model_file: MJCF file in ``models/``.
        collision_geoms: Names (inside the agent's namescope) of the geoms
            that count for collisions.
        needs_gravity: The scene gets gravity (0, 0, -9.81) when any of its
            vehicles needs it (wheeled vehicles do: tyre friction needs a
            normal force). Planar vehicles on slide joints are unaffected.

    Args:
        model: The compiled world model.
        prefixes: Namescope of each agent of the group, e.g. ``["agent3/"]``.
        params: One :class:`Params` per agent (k).
    """

    name: ClassVar[str]
    nx: ClassVar[int]
    nu: ClassVar[int]
    model_file: ClassVar[str]
    collision_geoms: ClassVar[tuple[str, ...]] = ("collision",)
    needs_gravity: ClassVar[bool] = False

    def __init__(self, model: mujoco.MjModel, prefixes: Sequence[str],
                 params: Sequence[Params]):
        self.model = model
        self.prefixes = list(prefixes)
        self.params = list(params)
        self.k = len(self.prefixes)

    # -- building -------------------------------------------------------------------

    @classmethod
    def default_params(cls) -> Params:
        """Parameters this vehicle runs with unless a scene overrides them."""
        return Params()

    @classmethod
    @abc.abstractmethod
    def build_mjcf(cls, spec: AgentSpec, params: Params, *, rgba: Sequence[float],
                   z: float) -> mjcf.RootElement:
        """A fresh MJCF model of one agent (true radius, colour, actuators).

        Args:
            spec: The agent.
            params: Its parameters (input bounds set ``ctrlrange``).
            rgba: Colour (4,).
            z: Height of the collision geometry's centre, in [m]; all agents and
                obstacles share it so 3D distances equal planar ones.
        """

    # -- helpers for subclasses ---------------------------------------------------

    def _ids(self, objtype: mujoco.mjtObj, name: str) -> np.ndarray:
        ids = [mujoco.mj_name2id(self.model, objtype, p + name) for p in self.prefixes]
        if min(ids, default=0) < 0:
            raise KeyError(f"{self.name}: model has no {objtype.name} named {name!r}")
        return np.asarray(ids, dtype=np.int64)

    def joint_qpos(self, name: str) -> np.ndarray:
        return self.model.jnt_qposadr[self._ids(mujoco.mjtObj.mjOBJ_JOINT, name)]

    def joint_qvel(self, name: str) -> np.ndarray:
        return self.model.jnt_dofadr[self._ids(mujoco.mjtObj.mjOBJ_JOINT, name)]

    def actuator(self, name: str) -> np.ndarray:
        return self._ids(mujoco.mjtObj.mjOBJ_ACTUATOR, name)

    def geom_ids(self) -> list[np.ndarray]:
        """Collision geom ids of each agent of the group (list of k arrays)."""
        per_name = [self._ids(mujoco.mjtObj.mjOBJ_GEOM, g) for g in self.collision_geoms]
        return [np.array([ids[i] for ids in per_name]) for i in range(self.k)]

    # -- state and dynamics -------------------------------------------------------

    @abc.abstractmethod
    def set_initial_state(self, data: mujoco.MjData, specs: Sequence[AgentSpec]) -> None:
        """Write the agents' start positions, headings and velocities into ``data``."""

    @abc.abstractmethod
    def read_state(self, data: mujoco.MjData) -> np.ndarray:
        """State of every agent of the group, shape (k, nx)."""

    @abc.abstractmethod
    def f_g(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Control-affine form ``xdot = f(x) + g(x) u``: f (k, nx), g (k, nx, nu)."""

    @abc.abstractmethod
    def point_dynamics(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                      np.ndarray]:
        """Reference point of each agent: ``p`` (k, 2) in [m], ``v`` (k, 2) in
        [m/s], and ``dv/dt = a + B u`` with ``a`` (k, 2), ``B`` (k, 2, nu)."""

    @abc.abstractmethod
    def input_rows(self, X: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray,
                                                           np.ndarray, np.ndarray]:
        """Linear input rows ``G u <= h`` per agent.

        Returns:
            ``(G_in, h_in, G_spd, h_spd)``: the input set (always hard), shapes
            (k, r1, nu) and (k, r1); the speed limit on the next-step velocity
            (hard in the QP, relaxed by the fallback), (k, r2, nu) and (k, r2).
        """

    def input_vertices(self, X: np.ndarray) -> np.ndarray | None:
        """Vertices (k, nv, nu) of each agent's input set, or ``None``.

        Used only to drop rows that no admissible input can violate (an exact
        simplification: the QP's solution does not change).
        """
        return None

    @abc.abstractmethod
    def reference(self, X: np.ndarray, goals: np.ndarray, dt: float) -> np.ndarray:
        """Reference input ``u_ref`` (k, nu) steering each agent to its goal (k, 2).

        May keep memory between calls (e.g. the previous error of a PD law);
        call once per control step.
        """

    @abc.abstractmethod
    def brake(self, X: np.ndarray) -> np.ndarray:
        """Last-resort input (k, nu): strongest deceleration inside the input set."""

    @abc.abstractmethod
    def write_ctrl(self, data: mujoco.MjData, U: np.ndarray, rows: np.ndarray | None = None
                   ) -> None:
        """Turn inputs ``U`` (k', nu) into ``data.ctrl`` for the agents ``rows``
        of the group (all when ``None``)."""


def polygon_rows(n_sides: int, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Rows ``N x <= b`` of the regular n-gon inscribed in the disc ``|x| <= radius``.

    Returns:
        ``N`` (n_sides, 2) unit outward normals and ``b`` (n_sides,) offsets
        ``radius * cos(pi / n_sides)``; vertices lie on the circle.
    """
    ang = (np.arange(n_sides) + 0.5) * (2.0 * np.pi / n_sides)
    normals = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    return normals, np.full(n_sides, radius * np.cos(np.pi / n_sides))
