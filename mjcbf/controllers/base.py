"""What every controller shares: the MuJoCo control-callback signature and run
statistics.

A controller is called as ``controller(model, data)``, like a function given to
``mujoco.set_mjcb_control``: it reads all agents' states from ``data``, computes
all commands from that one snapshot, then writes all of ``data.ctrl``. Called
twice at the same ``data.time`` (MuJoCo calls the callback from every
``mj_forward``), it rewrites its last command instead of recomputing, so
memory such as a PD law's previous error advances once per step.
"""

from __future__ import annotations

import abc
import time
from dataclasses import dataclass, field
from typing import Callable

import mujoco
import numpy as np

from ..errors import MjcbfError, ParameterError
from ..state import Snapshot
from ..world import World


@dataclass
class ControllerStats:
    """Counters and timings of one run.

    Attributes:
        steps: Control steps computed.
        agent_steps: Sum over steps of the number of controlled agents.
        qp_solves: QPs solved by PIQP (the exact problem; fallbacks not included).
        exact_solves: QPs solved by the compiled exact solver
            (``params.qp_solver = "exact"``) with a KKT certificate.
        qp_failures: Exact QPs that PIQP did not report solved.
        qp_conflicts: Those of the failures where every pair of the agent had
            ``h_c >= 0`` at that step: each row alone has an admissible input
            (by construction with ``params.barrier = "sampled"``), but the
            rows of several objects together have none.
        joint_resolved: Failures answered by a joint QP over the agent and
            its controlled neighbours (``params.joint_conflicts``), which
            keeps every pair's barrier condition.
        joint_failed: Failures for which that joint QP had no solution
            (then the fallback acts).
        joint_infeasible: Those of ``joint_failed`` whose joint rows admit
            no input of the members' input polygons, proved by a Farkas
            certificate (:mod:`mjcbf.qp.farkas`): genuine conflicts, not
            solver failures.
        fallback_relaxed: Failures answered by a relaxed QP (the agent's
            own, or its cluster's: ``joint_relaxed``).
        joint_relaxed: Those of ``fallback_relaxed`` answered by the
            cluster's relaxed QP (``params.conflict_fallback = "cluster"``).
        fallback_brake: Failures answered by maximum braking (relaxed QP
            failed too).
        hard_row_violations: Agent-steps whose applied input violates a hard
            braking row by more than the tolerance.
        min_h_c: Minimum braking-barrier value seen over all pairs and steps
            (inflated radii), in [m].
        negative_h_c_steps: Steps at which some pair had ``h_c < 0``.
        step_seconds: Wall time of each control step, in [s].
        solve_seconds: Wall time of each exact QP solve, in [s].
        infeasible_stop: Set when a method ends the run on infeasibility.
        infeasible_agents: Scene indices of the agents whose exact QP was
            infeasible at the step that ended the run.
        setup_seconds: One-off controller setup not in ``step_seconds``
            (CBF-VO: compiling or loading its numba kernels), in [s].
        stretch_steps: Steps of ``steps`` that ran in compiled stretches
            (:mod:`mjcbf.sim.stretch`; the rest ran in Python).
    """

    steps: int = 0
    agent_steps: int = 0
    qp_solves: int = 0
    exact_solves: int = 0
    qp_failures: int = 0
    qp_conflicts: int = 0
    joint_resolved: int = 0
    joint_failed: int = 0
    joint_infeasible: int = 0
    fallback_relaxed: int = 0
    joint_relaxed: int = 0
    fallback_brake: int = 0
    hard_row_violations: int = 0
    min_h_c: float = float("inf")
    negative_h_c_steps: int = 0
    step_seconds: list[float] = field(default_factory=list)
    solve_seconds: list[float] = field(default_factory=list)
    infeasible_stop: bool = False
    setup_seconds: float = 0.0
    infeasible_agents: list[int] = field(default_factory=list)
    stretch_steps: int = 0

    def per_agent_step_us(self) -> np.ndarray:
        """Controller time per agent-step of each step, in [us]."""
        if not self.step_seconds or self.agent_steps == 0:
            return np.zeros(0)
        per_step_agents = self.agent_steps / max(self.steps, 1)
        return np.asarray(self.step_seconds) * 1e6 / per_step_agents


def require_point_mass(world: World, method: str) -> None:
    """Raise a one-line error unless every agent's reference point is a
    double integrator (``dv/dt = u``), as velocity-sampling methods assume."""
    from ..errors import MjcbfError

    states, _, _ = world.read(world.data)
    for g, X in zip(world.groups, states):
        _, _, a, B = g.vehicle.point_dynamics(X)
        if not (np.allclose(a, 0.0) and np.allclose(B, np.eye(B.shape[-1]))):
            raise MjcbfError(f"method: {method!r} needs double-integrator agents (dv/dt = u); "
                             f"{g.vehicle.name!r} is not")


ObservationFilter = Callable[[list[np.ndarray], np.ndarray, np.ndarray],
                             tuple[list[np.ndarray], np.ndarray, np.ndarray]]
"""``f(states, P, V) -> (states, P, V)``: changes what the controller observes."""
ReferenceFilter = Callable[[np.ndarray, np.ndarray, float, np.ndarray], np.ndarray]
"""``f(X, goals, dt, U_ref) -> U_ref``: changes one group's reference inputs."""


class Controller(abc.ABC):
    """Base class: caching by ``data.time`` and timing around :meth:`compute`.

    Subclasses implement :meth:`compute`, which returns one input array per
    vehicle group (rows = that group's controlled agents). They read the
    state through :meth:`observe` and the reference inputs through
    :meth:`reference`, so that wrappers (perturbations, deadlock handling,
    :mod:`mjcbf.sim`) change what every controller observes and tracks
    through two explicit hooks.

    Attributes:
        observation_filters: Applied in order to each step's observation.
        reference_filters: Group index -> filter of that group's ``u_ref``.

    Class attributes:
        dims: The world dimensions (:attr:`mjcbf.world.World.dim`) the method
            handles; another one is refused with a one-line error.
    """

    name = "controller"
    dims: tuple[int, ...] = (2,)

    def __init__(self, world: World):
        if world.dim not in self.dims:
            raise ParameterError(f"method: {world.scene.method!r} works in "
                                 f"{' or '.join(f'{d}-D' for d in self.dims)}; this scene "
                                 f"is {world.dim}-D")
        self.world = world
        self.stats = ControllerStats()
        self._last_time: float | None = None
        self._last: list[np.ndarray] | None = None
        self._snapshot: Snapshot | None = None
        self.acting = False
        """True while :meth:`compute` runs inside :meth:`act` (its commands are
        then written to ``data.ctrl``; a compiled step may write them itself)."""
        self.carried_seconds = 0.0
        """Seconds of this step's work done before :meth:`act` (a compiled
        stretch's kernel, :mod:`mjcbf.sim.stretch`): added to its time once."""
        self._ctrl_rows = [np.nonzero(~world.passive[g.index])[0] for g in world.groups]
        self.n_controlled = int(len(world.controlled))
        self.observation_filters: list[ObservationFilter] = []
        self.reference_filters: dict[int, ReferenceFilter] = {}

    def observe(self, data: mujoco.MjData) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
        """``(states, P, V)`` of this step as the controller sees it: the
        snapshot :meth:`act` was given (else one read from ``data``), then
        :attr:`observation_filters`."""
        snap = self._snapshot
        if snap is None or snap.time != data.time:
            snap = self.world.snapshot(data)
        states, P, V = snap.unpack()
        for f in self.observation_filters:
            states, P, V = f(states, P, V)
        return states, P, V

    def reference(self, group: int, X: np.ndarray, goals: np.ndarray, dt: float) -> np.ndarray:
        """Reference inputs (k, nu) of group ``group`` (state ``X`` of the whole
        group, goals (k, 2)), after its reference filter if it has one."""
        U = self.world.groups[group].vehicle.reference(X, goals, dt)
        f = self.reference_filters.get(group)
        return U if f is None else f(X, goals, dt, U)

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.act(data)

    def act(self, data: mujoco.MjData, snapshot: Snapshot | None = None) -> None:
        """Compute and write this step's commands into ``data.ctrl``.

        Args:
            data: The simulation state (``ctrl`` is written).
            snapshot: The state of ``data`` read already
                (:meth:`mjcbf.world.World.snapshot`, same ``data.time``), so
                that the controller does not read it again; ``None`` reads it.
        """
        now = data.time
        if self._last is not None and now == self._last_time:
            self._write(data, self._last)
            return
        t0 = time.perf_counter()
        self._snapshot = snapshot
        self.acting = True
        try:
            commands = self.compute(data)
        finally:
            self._snapshot = None
            self.acting = False
        self._write(data, commands)
        carried, self.carried_seconds = self.carried_seconds, 0.0
        self._finish_steps((time.perf_counter() - t0 + carried,), now, commands)

    def _finish_steps(self, seconds, now: float, commands: list[np.ndarray]) -> None:
        """Count steps computed in ``seconds`` [s] each (one: :meth:`act`'s;
        several: a compiled stretch, :mod:`mjcbf.sim.stretch`), the last at
        ``data.time`` ``now`` [s], which gave ``commands``."""
        self.stats.step_seconds.extend(seconds)
        self.stats.steps += len(seconds)
        self.stats.agent_steps += self.n_controlled * len(seconds)
        self._last_time = now
        self._last = commands

    @property
    def controlled_rows(self) -> list[np.ndarray]:
        """Per vehicle group, the rows (indices into the group, int64) of its
        controlled (not passive) agents: :meth:`compute` returns one input
        per such row, in this order."""
        return self._ctrl_rows

    def _write(self, data: mujoco.MjData, commands: list[np.ndarray]) -> None:
        for gi, (g, rows, U) in enumerate(zip(self.world.groups, self._ctrl_rows, commands)):
            if len(rows):
                if np.shape(U) != (len(rows), g.vehicle.nu):
                    raise MjcbfError(
                        f"method {self.name!r}: compute returned inputs of shape "
                        f"{np.shape(U)} for group {gi} ({g.vehicle.name}); it must return "
                        f"({len(rows)}, {g.vehicle.nu}), one row per controlled agent "
                        f"(Controller.controlled_rows)")
                g.vehicle.write_ctrl(data, U, rows)

    @abc.abstractmethod
    def compute(self, data: mujoco.MjData) -> list[np.ndarray]:
        """Inputs for every group's controlled agents from the snapshot ``data``."""
