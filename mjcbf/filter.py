"""CBF-VO as a safety filter of any nominal policy.

:class:`SafetyFilter` runs the CBF-VO controller of a method of the family
(``cbfvo``, ``cbf``, ``hvo``) with the nominal commands in place of its
reference law: every row, shortcut, QP and fallback is the controller's own
(:class:`mjcbf.controllers.cbfvo.CbfVoController.compute`), so filtering the
vehicles' PD reference gives exactly the commands ``mjcbf run`` applies::

    f = SafetyFilter(world, method="cbfvo")
    U, diag = f.filter(data, nominal)      # nominal (n_controlled, nu)
    f.apply(data, U)                       # data.ctrl through each vehicle
    mujoco.mj_step(world.model, data)

Commands are in ``world.controlled`` order, in each vehicle's input units
(double integrators: accelerations in [m/s^2]).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import mujoco
import numpy as np

from . import barriers
from .controllers import METHODS
from .controllers.cbfvo import CbfVoConfig, CbfVoController
from .errors import MjcbfError
from .vehicles.double_integrator import DoubleIntegrator
from .world import World

ACTIVE_TOL = 1e-7
"""A hard row counts as active at ``U`` when ``G u >= h - ACTIVE_TOL``."""

ANSWERS = ("nominal", "slack-eliminated minimiser", "PIQP", "relaxed fallback",
           "brake fallback", "exact solver", "joint QP", "joint relaxed QP")
"""Meaning of :attr:`FilterDiagnostics.answer` codes 0..7 (``ANSWERS[code]``;
the codes of :class:`mjcbf.controllers.cbfvo.step.GroupStep`)."""


@dataclass(frozen=True)
class FilterDiagnostics:
    """What one :meth:`SafetyFilter.filter` call did, per controlled agent
    (arrays of length ``n_controlled``, in ``world.controlled`` order).

    Attributes:
        answer: (n_c,) int64: 0 nominal kept, 1 slack-eliminated minimiser,
            2 PIQP, 3 relaxed fallback, 4 brake fallback, 5 the exact solver
            (``params.qp_solver = "exact"``), 6 a joint QP with the agent's
            controlled neighbours, 7 that cluster's relaxed QP
            (:data:`ANSWERS`).
        correction: (n_c,) ``|U - nominal|`` (Euclidean, input units).
        slack: (n_c,) sum of the VO slacks ``max(0, G u - h)`` at ``U`` over
            the agent's soft rows (pairwise and static), in the rows' units.
        active_hard: (n_c,) int64 number of hard safety rows (braking and
            guard, pairwise and static) with ``G u >= h - 1e-7`` at ``U``
            (active, or violated after a fallback).
        min_h_c: (n_c,) smallest braking barrier ``h_c`` of the agent's
            candidate pairs (other agents, obstacles; inflated radii), in
            [m]; ``inf`` when it has none.
        qp_failures: Exact QPs that PIQP did not solve in this call.
        fallbacks: Relaxed and brake fallbacks in this call.
        infeasible: An hVO QP was infeasible in this call (``mjcbf run``
            would end the episode; the filter returns the relaxed answer).
        joint_resolved: Of ``qp_failures``, those answered by one QP over the
            agent and its controlled neighbours (``params.joint_conflicts``,
            on by default), so no fallback acted and every hard row holds.
    """

    answer: np.ndarray
    correction: np.ndarray
    slack: np.ndarray
    active_hard: np.ndarray
    min_h_c: np.ndarray
    qp_failures: int
    fallbacks: int
    infeasible: bool = False
    joint_resolved: int = 0


class FilterController(CbfVoController):
    """A CBF-VO controller whose reference inputs are given commands.

    :meth:`reference` returns :attr:`nominal` (the group's commands, then its
    reference filter if it has one) and never calls the vehicle's reference
    law, so a PD law's memory advances only where the caller evaluates it.
    :meth:`observe` can be given the states directly (:attr:`given`).
    """

    name = "filter"

    def __init__(self, world: World, config: CbfVoConfig):
        super().__init__(world, config)
        self.nominal: list[np.ndarray] = []
        self.given: tuple[list[np.ndarray], np.ndarray, np.ndarray] | None = None
        self.seen: tuple[list[np.ndarray], np.ndarray, np.ndarray] | None = None

    def observe(self, data):
        if self.given is None:
            states, P, V = super().observe(data)
            # (a NaN state would give NaN commands or a normal-looking answer)
            _finite(P, "data: positions", self.world)
            _finite(V, "data: velocities", self.world)
        else:
            states, P, V = self.given
            for f in self.observation_filters:
                states, P, V = f(states, P, V)
        self.seen = (states, P, V)
        return states, P, V

    def reference(self, group: int, X: np.ndarray, goals: np.ndarray, dt: float) -> np.ndarray:
        U = self.nominal[group]
        f = self.reference_filters.get(group)
        return U if f is None else f(X, goals, dt, U)


class SafetyFilter:
    """CBF-VO (or a variant) as a filter of nominal commands.

    Args:
        world: A compiled world (:class:`mjcbf.World`, or one from
            :func:`mjcbf.attach`).
        method: A CBF-VO family method name (``cbfvo``, ``cbf``, ``hvo``, or a
            registered method whose controller is a ``CbfVoController``), or a
            :class:`~mjcbf.controllers.cbfvo.CbfVoConfig`.

    Attributes:
        world: The world. controller: The :class:`FilterController`.
        n_controlled: Number of controlled agents. nu: Input size.
    """

    def __init__(self, world: World, method: str | CbfVoConfig = "cbfvo"):
        if not isinstance(world, World):
            raise MjcbfError(f"world: expected an mjcbf.World (mjcbf.World(scene) or "
                             f"mjcbf.attach(model)), got {type(world).__name__}")
        if isinstance(method, CbfVoConfig):
            config = method
        else:
            probe = METHODS.get(method)(world)
            if not isinstance(probe, CbfVoController):
                raise MjcbfError(f"method: {method!r} is not a CBF-VO family method "
                                 f"(cbfvo, cbf, hvo); a safety filter needs one")
            config = probe.config
        nus = {g.vehicle.nu for g, r in zip(world.groups, self._rows(world)) if len(r)}
        if len(nus) > 1:
            raise MjcbfError(f"world: controlled vehicles have different input sizes "
                             f"{sorted(nus)}; a safety filter needs one")
        self.world = world
        self.method = method if isinstance(method, str) else "config"
        self.controller = FilterController(world, config)
        self.n_controlled = len(world.controlled)
        self.nu = nus.pop() if nus else 2
        # Rows of each group's controlled agents in world.controlled order.
        self._ctrl_rows = self.controller._ctrl_rows
        self._order = [np.searchsorted(world.controlled, g.index[r])
                       for g, r in zip(world.groups, self._ctrl_rows)]

    @staticmethod
    def _rows(world) -> list[np.ndarray]:
        return [np.nonzero(~world.passive[g.index])[0] for g in world.groups]

    # -- nominal policies -------------------------------------------------------------

    def reference(self, data: mujoco.MjData) -> np.ndarray:
        """The vehicles' own reference law at ``data``, (n_controlled, nu).

        Advances the law's memory (a PD law's previous error): call it once
        per control step, as ``mjcbf run`` does.
        """
        states, _, _ = self.world.read(data)
        dt = self.controller.dt
        out = np.zeros((self.n_controlled, self.nu))
        for g, X, rows, pos in zip(self.world.groups, states, self._ctrl_rows, self._order):
            if len(rows):
                out[pos] = g.vehicle.reference(X, self.world.goal[g.index], dt)[rows]
        return out

    # -- filtering --------------------------------------------------------------------

    def filter(self, data: mujoco.MjData, nominal: np.ndarray, *, diagnostics: bool = True
               ) -> tuple[np.ndarray, FilterDiagnostics | None]:
        """Filtered commands (n_controlled, nu) for the snapshot ``data`` and
        the nominal commands ``nominal`` (n_controlled, nu), and diagnostics
        (``None`` with ``diagnostics=False``, which saves their cost in a
        training loop).

        Computes on every call (no caching by ``data.time``); ``data`` is only read.
        """
        return self._run(data, nominal, None, diagnostics)

    def filter_arrays(self, positions: np.ndarray, velocities: np.ndarray,
                      nominal: np.ndarray) -> tuple[np.ndarray, FilterDiagnostics]:
        """:meth:`filter` for double-integrator worlds with the state given as
        arrays: positions (N, 2) in [m] and velocities (N, 2) in [m/s] of all
        N agents (passive ones included, scene order).

        Static obstacles other than discs are queried through MuJoCo at the
        given positions, as in :meth:`filter`.
        """
        w = self.world
        for g in w.groups:
            if not isinstance(g.vehicle, DoubleIntegrator):
                raise MjcbfError(f"filter_arrays: needs double-integrator agents; "
                                 f"{g.vehicle.name!r} is not (use filter(data, ...))")
        P = np.asarray(positions, dtype=float)
        V = np.asarray(velocities, dtype=float)
        for name, a in (("positions", P), ("velocities", V)):
            if a.shape != (w.n, 2):
                raise MjcbfError(f"{name}: expected shape ({w.n}, 2), got {a.shape}")
            _finite(a, name, w)
        states = [np.concatenate([P[g.index], V[g.index]], axis=1) for g in w.groups]
        return self._run(w.data, nominal, (states, P.copy(), V.copy()))

    def apply(self, data: mujoco.MjData, U: np.ndarray) -> None:
        """Write commands ``U`` (n_controlled, nu) into ``data`` through each
        vehicle's ``write_ctrl`` (``data.ctrl``, or forces for free bodies)."""
        U = self._check(U, "U")
        for g, rows, pos in zip(self.world.groups, self._ctrl_rows, self._order):
            if len(rows):
                g.vehicle.write_ctrl(data, U[pos], rows)

    def _check(self, U: np.ndarray, name: str) -> np.ndarray:
        if np.iscomplexobj(U):
            raise MjcbfError(f"{name}: must be real, got complex values")
        U = np.asarray(U, dtype=float)
        if U.shape != (self.n_controlled, self.nu):
            raise MjcbfError(f"{name}: expected shape ({self.n_controlled}, {self.nu}), "
                             f"got {U.shape}")
        if not np.all(np.isfinite(U)):
            raise MjcbfError(f"{name}: must be finite")
        return U

    def _run(self, data, nominal, given, diagnostics: bool = True
             ) -> tuple[np.ndarray, FilterDiagnostics | None]:
        nominal = self._check(nominal, "nominal")
        _check_data(self.world, data)
        c = self.controller
        st = c.stats
        before = (st.qp_failures, st.fallback_relaxed + st.fallback_brake,
                  len(st.infeasible_agents), st.joint_resolved)
        c.nominal = []
        for g, rows, pos in zip(self.world.groups, self._ctrl_rows, self._order):
            full = np.zeros((len(g.index), g.vehicle.nu))
            full[rows] = nominal[pos]
            c.nominal.append(full)
        c.given = given
        t0 = time.perf_counter()
        try:
            commands = c.compute(data)
        finally:
            c.given = None
        st.step_seconds.append(time.perf_counter() - t0)
        st.steps += 1
        st.agent_steps += self.n_controlled
        U = np.zeros((self.n_controlled, self.nu))
        for cmd, rows, pos in zip(commands, self._ctrl_rows, self._order):
            if len(rows):
                U[pos] = cmd
        return U, (self._diagnostics(U, nominal, before) if diagnostics else None)

    # -- diagnostics ------------------------------------------------------------------

    def _diagnostics(self, U, nominal, before) -> FilterDiagnostics:
        c = self.controller
        n_c = self.n_controlled
        answer = np.zeros(n_c, dtype=np.int64)
        slack = np.zeros(n_c)
        active = np.zeros(n_c, dtype=np.int64)
        min_h = np.full(n_c, math.inf)
        for step in c.last:
            pos = np.searchsorted(self.world.controlled, step.index)
            answer[pos] = step.answer
            Uk = step.u
            if len(step.soft):
                e = np.einsum("ti,ti->t", step.soft.G, Uk[step.soft.owner]) - step.soft.h
                np.add.at(slack, pos[step.soft.owner], np.maximum(e, 0.0))
            if len(step.hard):
                e = np.einsum("ti,ti->t", step.hard.G, Uk[step.hard.owner]) - step.hard.h
                np.add.at(active, pos[step.hard.owner], (e >= -ACTIVE_TOL).astype(np.int64))
            min_h[pos] = self._min_h(step.index)
        st = c.stats
        return FilterDiagnostics(
            answer=answer, correction=np.linalg.norm(U - nominal, axis=1), slack=slack,
            active_hard=active, min_h_c=min_h, qp_failures=st.qp_failures - before[0],
            fallbacks=st.fallback_relaxed + st.fallback_brake - before[1],
            infeasible=len(st.infeasible_agents) > before[2],
            joint_resolved=st.joint_resolved - before[3])

    def _min_h(self, idx: np.ndarray) -> np.ndarray:
        """Smallest braking barrier (k,) of agents ``idx`` over the controller's
        candidate pairs of this step, and their non-disc obstacles, in [m]."""
        c = self.controller
        states, P, V = c.seen
        w = self.world
        gi = next(n for n, g in enumerate(w.groups) if idx[0] in g.index)
        g = w.groups[gi]
        rows = np.searchsorted(g.index, idx)
        X = states[gi]
        p_i, v_i, a, B = (q[rows] for q in g.vehicle.point_dynamics(X))
        verts = g.vehicle.input_vertices(X)
        verts = None if verts is None else verts[rows]
        allP = np.concatenate([P, c.obs_pos], axis=0)
        allV = np.concatenate([V, np.zeros_like(c.obs_pos)], axis=0)
        nb = c.neighbours
        n_, j_, _ = nb.pairs(idx, p_i, allP, nb.query_radius(idx, v_i, a, B, verts))
        out = np.full(len(idx), math.inf)
        if len(n_):
            h, _, _, _ = barriers.h_brake(allP[j_] - p_i[n_], allV[j_] - v_i[n_],
                                          c.R[j_] + c.R[idx[n_]], c.u_max[idx[n_]])
            np.minimum.at(out, n_, h)
        if c.static.active and c.config.use_brake:
            st = c.static
            speed = np.linalg.norm(v_i, axis=1)
            for n, i in enumerate(idx.tolist()):
                con = st.nearby(i, p_i[n], float(speed[n]))
                if len(con.k):
                    delta = w.radius[i] * (1.0 + w.param_array("inflation")[i])
                    h, _, _, _ = barriers.h_brake(con.p, np.broadcast_to(-v_i[n], con.p.shape),
                                                  delta, c.u_max[i], con.kappa)
                    out[n] = min(out[n], float(h.min()))
        return out


def _finite(a: np.ndarray, name: str, world: World) -> None:
    """Raise if ``a`` (N, d) has a non-finite entry, naming the first agent."""
    if not np.isfinite(a).all():
        n = int(np.nonzero(~np.isfinite(a).all(axis=1))[0][0])
        who = world.scene.agents[n].name or f"agent_{n}"
        raise MjcbfError(f"{name}: must be finite (agent {who!r} is not)")


def _check_data(world: World, data) -> None:
    """Raise unless ``data`` is an ``MjData`` of ``world``'s model (by sizes)."""
    m = world.model
    for field, n in (("qpos", m.nq), ("qvel", m.nv), ("ctrl", m.nu)):
        got = getattr(data, field, None)
        if got is None or got.shape != (n,):
            raise MjcbfError(f"data: not an MjData of this world's model ({field} has "
                             f"{None if got is None else got.shape[0]} entries, the model {n})")


__all__ = ["ACTIVE_TOL", "ANSWERS", "FilterController", "FilterDiagnostics", "SafetyFilter"]
