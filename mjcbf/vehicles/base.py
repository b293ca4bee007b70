"""The vehicle interface: what a new vehicle must provide.

A vehicle is one Python class (subclass of :class:`Vehicle`, registered with
:data:`mjcbf.vehicles.VEHICLES`) plus one MJCF file, in ``models/`` or beside
the vehicle's own module (:meth:`Vehicle.model_path`).
One instance drives a *group* of agents of that kind, so every method works on
arrays with a leading agent axis ``k``; ``X`` is always the state of the whole
group (passive agents included, in group order), and controllers select the
rows they control from the results:

1. **MJCF** (:meth:`Vehicle.build_mjcf`): a fresh ``mjcf.RootElement`` per agent
   (dm_control attaches a model once), with the agent's true collision geoms
   named in :attr:`Vehicle.collision_geoms`, its actuators, radius and colour.
2. **State from MjData** (:meth:`Vehicle.read_state`): ``X`` of shape (k, n),
   ``n`` being the vehicle's own state size.
3. **Reference-point dynamics** (:meth:`Vehicle.point_dynamics`), what the
   barrier rows need: the position ``p`` (k, d), velocity ``v`` (k, d) and
   ``dv/dt = a + B u`` with ``a`` (k, d) and ``B`` (k, d, nu) of the agent's
   reference point (``d`` = :attr:`Vehicle.dim`, 2 unless the vehicle moves in space), as a :class:`PointDynamics`. Every CBF-VO row is linear
   in ``u`` through ``B``.
4. **Input bounds** (:meth:`Vehicle.input_rows`): linear rows ``G u <= h``,
   shapes (k, r, nu) and (k, r), that stay hard in every QP (input set), and
   speed rows that the fallback QP may relax, as an :class:`InputRows`.
5. **Commands to ctrl** (:meth:`Vehicle.write_ctrl`), a reference law
   (:meth:`Vehicle.reference`) and a braking input for the last-resort
   fallback (:meth:`Vehicle.brake`).
6. **Measurement noise** (:meth:`Vehicle.with_velocity_noise`): the state whose
   reference-point velocity is offset by a given ``dv``, so that velocity
   noise means the same for every vehicle.
"""

from __future__ import annotations

import abc
import inspect
from importlib import resources
from pathlib import Path
from typing import ClassVar, NamedTuple, Sequence

import mujoco
import numpy as np
from dm_control import mjcf

from ..params import Limits, Params, Task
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


def params_array(params: Sequence[Params], name: str) -> np.ndarray:
    """The parameter ``name`` of each agent, shape (k,).

    The dtype is numpy's for the values: float64 for the float fields,
    int64 for ``input_sides``, bool for ``discrete_guard``. A fresh, writable
    array on every call.
    """
    return np.array([getattr(p, name) for p in params])


def as_f64(x) -> np.ndarray:
    """``x`` as a vehicle's compiled kernels take it: C-contiguous, writable
    float64 (a copy only where it is not; numba compiles a read-only or
    non-contiguous array type separately)."""
    a = np.ascontiguousarray(x, dtype=np.float64)
    return a if a.flags.writeable else a.copy()


def as_i64(x) -> np.ndarray:
    """``x`` as C-contiguous int64 (indices for a compiled kernel)."""
    return np.ascontiguousarray(x, dtype=np.int64)


def frozen(a: np.ndarray) -> np.ndarray:
    """``a`` as a vehicle's shared constant: C-contiguous (a copy where it is
    not, e.g. a broadcast view), then read-only."""
    a = np.ascontiguousarray(a)
    a.flags.writeable = False
    return a


class PointDynamics(NamedTuple):
    """Dynamics of each agent's reference point: ``dv/dt = a + B u``.

    Attributes:
        p: Positions (k, 2), in [m].
        v: Velocities (k, 2), in [m/s].
        a: Drift of the acceleration (k, 2), in [m/s^2].
        B: Input map of the acceleration (k, 2, nu), in [m/s^2] per unit of input.
    """

    p: np.ndarray
    v: np.ndarray
    a: np.ndarray
    B: np.ndarray


class InputRows(NamedTuple):
    """Linear input rows ``G u <= h`` of each agent.

    Attributes:
        G_in: Input set (hard in every QP) (k, r1, nu).
        h_in: Its offsets (k, r1).
        G_spd: Speed limit on the next-step velocity (hard in the QP, relaxed
            by the fallback) (k, r2, nu).
        h_spd: Its offsets (k, r2).
    """

    G_in: np.ndarray
    h_in: np.ndarray
    G_spd: np.ndarray
    h_spd: np.ndarray


class Vehicle(abc.ABC):
    """A vehicle model driving a group of ``k`` agents of one kind.

    Class attributes:
        name: Registry name used in scene files (``dynamics = "..."``).
        nu: Input dimension.
        model_file: The vehicle's MJCF file: an absolute path, or a file name
            looked up as :meth:`model_path` says.
        model_dir: Directory of ``model_file`` (``None``: beside the module
            that defines the class if the file is there, else mjcbf's
            ``models/``).
        collision_geoms: Names (inside the agent's namescope) of the geoms
            that count for collisions.
        needs_gravity: The scene gets gravity (0, 0, -9.81) when any of its
            vehicles needs it (wheeled vehicles do: tyre friction needs a
            normal force). Planar vehicles on slide joints are unaffected.
        dim: Dimension ``d`` of the reference point (2: planar, 3: in space);
            :meth:`point_dynamics` returns ``p``, ``v``, ``a`` (k, d) and ``B``
            (k, d, nu), and starts, goals and velocities of the agents have
            ``d`` entries. One scene has one dimension.
        zoh_exact: One control step of MuJoCo's ``Euler`` integrator moves
            the reference point exactly as ``v+ = v + dt (a + B u)``,
            ``p+ = p + dt v+`` (no damping, contact-free, control period =
            timestep), so ``params.barrier = "sampled"`` is exact for it.
        param_sections: The :mod:`mjcbf.params` sections this vehicle reads
            (its limits, the task, its reference law's gains); a scene that
            sets a parameter no vehicle or method of it reads is warned.
        bicycle_barrier: The reference point moves as the kinematic bicycle
            (heading, forward speed, bounded curvature), so
            ``params.barrier = "sampled"`` gives the bicycle's sampled-data
            row (:mod:`mjcbf.barriers.bicycle`).
        within_radius: Every collision geom lies inside the ball of the
            agent's ``radius`` about its reference point, whatever the
            attitude, so distances from that ball to an obstacle are lower
            bounds of the true ones (the controller's static rows then use
            the ball; a single sphere geom is such a ball already).

    Args:
        model: The compiled world model.
        prefixes: Namescope of each agent of the group, e.g. ``["agent3/"]``.
        params: One :class:`Params` per agent (k).
    """

    name: ClassVar[str]
    nu: ClassVar[int]
    model_file: ClassVar[str]
    model_dir: ClassVar[str | Path | None] = None
    collision_geoms: ClassVar[tuple[str, ...]] = ("collision",)
    needs_gravity: ClassVar[bool] = False
    dim: ClassVar[int] = 2
    zoh_exact: ClassVar[bool] = False
    within_radius: ClassVar[bool] = False
    param_sections: ClassVar[tuple[type, ...]] = (Limits, Task)
    bicycle_barrier: ClassVar[bool] = False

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
    def model_path(cls) -> Path:
        """Path of this vehicle's MJCF file.

        In this order: ``model_file`` itself when absolute; ``model_dir /
        model_file`` when ``model_dir`` is set; the file beside the module
        that defines the class, when it exists there (a vehicle from another
        package ships its own XML); else mjcbf's ``models/``
        (:func:`model_path`).
        """
        path = Path(cls.model_file)
        if path.is_absolute():
            return path
        if cls.model_dir is not None:
            return Path(cls.model_dir) / path
        try:
            beside = Path(inspect.getfile(cls)).resolve().parent / path
        except (TypeError, OSError):  # a class defined interactively has no module file
            beside = None
        if beside is not None and beside.is_file():
            return beside
        return model_path(cls.model_file)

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

    def _check_group(self, X: np.ndarray) -> None:
        """``ValueError`` (one line) unless ``X`` holds the whole group (k rows)."""
        if X.shape[0] != self.k:
            raise ValueError(f"X has {X.shape[0]} rows; the group has {self.k} agents")

    def joint_qpos(self, name: str) -> np.ndarray:
        """``qpos`` address of joint ``name`` of each agent (k,)."""
        return self.model.jnt_qposadr[self._ids(mujoco.mjtObj.mjOBJ_JOINT, name)]

    def joint_qvel(self, name: str) -> np.ndarray:
        """``qvel`` address of joint ``name`` of each agent (k,)."""
        return self.model.jnt_dofadr[self._ids(mujoco.mjtObj.mjOBJ_JOINT, name)]

    def actuator(self, name: str) -> np.ndarray:
        """Id of actuator ``name`` of each agent (k,)."""
        return self._ids(mujoco.mjtObj.mjOBJ_ACTUATOR, name)

    def geom_ids(self) -> list[np.ndarray]:
        """Collision geom ids of each agent of the group (list of k arrays)."""
        per_name = [self._ids(mujoco.mjtObj.mjOBJ_GEOM, g) for g in self.collision_geoms]
        return [np.array([ids[i] for ids in per_name]) for i in range(self.k)]

    # -- state and dynamics -------------------------------------------------------

    @abc.abstractmethod
    def set_initial_state(self, data: mujoco.MjData, specs: Sequence[AgentSpec]) -> None:
        """Write the agents' start positions, headings and velocities into
        ``data``, and forget what the vehicle remembers of earlier steps (a
        reference law's previous error): the start of an episode."""

    @abc.abstractmethod
    def read_state(self, data: mujoco.MjData) -> np.ndarray:
        """State ``X`` of every agent of the group, shape (k, n)."""

    @abc.abstractmethod
    def point_dynamics(self, X: np.ndarray) -> PointDynamics:
        """Reference point of each agent for the group's state ``X`` (k, n):
        ``p`` (k, 2) in [m], ``v`` (k, 2) in [m/s], and ``dv/dt = a + B u`` with
        ``a`` (k, 2), ``B`` (k, 2, nu). The arrays may be shared and read-only;
        copy before writing."""

    @abc.abstractmethod
    def input_rows(self, X: np.ndarray, dt: float) -> InputRows:
        """Linear input rows ``G u <= h`` per agent, for the group's state ``X``
        (k, n) and the control step ``dt`` in [s].

        Returns:
            ``(G_in, h_in, G_spd, h_spd)``: the input set (always hard), shapes
            (k, r1, nu) and (k, r1); the speed limit on the next-step velocity
            (hard in the QP, relaxed by the fallback), (k, r2, nu) and (k, r2).
        """

    @abc.abstractmethod
    def with_velocity_noise(self, X: np.ndarray, dv: np.ndarray) -> np.ndarray:
        """The state (k, n) whose reference-point velocity is ``v + dv``.

        ``v`` is :meth:`point_dynamics`'s velocity of ``X`` (k, n) and ``dv``
        (k, 2), in [m/s], the offset (measurement noise). A vehicle that cannot
        represent every velocity returns the closest state it can, and
        documents which. ``X`` is not modified; a row with ``dv == 0`` comes
        back with the same values.
        """

    def input_vertices(self, X: np.ndarray) -> np.ndarray | None:
        """Vertices (k, nv, nu) of each agent's input set for the group's state
        ``X`` (k, n), or ``None``.

        Used only to drop rows that no admissible input can violate (an exact
        simplification: the QP's solution does not change).
        """
        return None

    @abc.abstractmethod
    def reference(self, X: np.ndarray, goals: np.ndarray, dt: float) -> np.ndarray:
        """Reference input ``u_ref`` (k, nu) steering each agent of the group
        (state ``X`` (k, n)) to its goal (k, 2) in [m]; ``dt`` in [s].

        May keep memory between calls (e.g. the previous error of a PD law);
        call once per control step.
        """

    @abc.abstractmethod
    def brake(self, X: np.ndarray) -> np.ndarray:
        """Last-resort input (k, nu) for the group's state ``X`` (k, n): the
        strongest deceleration inside the input set."""

    @abc.abstractmethod
    def write_ctrl(self, data: mujoco.MjData, U: np.ndarray, rows: np.ndarray) -> None:
        """Turn inputs ``U`` (k', nu) into ``data.ctrl`` for the group's agents
        ``rows`` (k',), given as positions in the group."""


def polygon_rows(n_sides: int, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Rows ``N x <= b`` of the regular n-gon inscribed in the disc ``|x| <= radius``.

    Returns:
        ``N`` (n_sides, 2) unit outward normals and ``b`` (n_sides,) offsets
        ``radius * cos(pi / n_sides)``; vertices lie on the circle.
    """
    ang = (np.arange(n_sides) + 0.5) * (2.0 * np.pi / n_sides)
    normals = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    return normals, np.full(n_sides, radius * np.cos(np.pi / n_sides))
