"""Which braking row each vehicle group of a world gets, and its capacity.

``params.barrier = "sampled"`` (the default) gives the sampled-data braking
row (:func:`mjcbf.barriers.sampled_brake_row`) to groups whose vehicle has
``zoh_exact`` (the double integrator), with the braking capacity of its
input polygon (:func:`mjcbf.barriers.brake_capacity`); every other group
keeps the continuous row with ``u_max`` (``docs/safety.md``), except the
kinematic-bicycle cars (vehicles with ``bicycle_barrier``): their
``"sampled"`` is the bicycle's own sampled-data row
(:mod:`mjcbf.barriers.bicycle`, mode ``"bicycle"``, built by
:class:`BicycleRows`).
"""

from __future__ import annotations

import numpy as np

from ... import barriers
from ...barriers import bicycle
from ...errors import ParameterError
from ...qp import bicycle_kernel
from ...world import World


def barrier_of_groups(world: World) -> tuple[list[str], np.ndarray]:
    """Per group, the braking row it gets: ``"sampled"`` (``params.barrier =
    "sampled"`` and a vehicle with ``zoh_exact``), ``"bicycle"``
    (``"sampled"`` on a vehicle with ``bicycle_barrier``), ``"stopping"``
    (``params.barrier = "stopping"``) or ``"continuous"`` (the rest, including
    ``"sampled"`` on a vehicle without ``zoh_exact``). And each agent's braking
    capacity (N,), in [m/s^2]: the input polygon's (sampled), ``u_max``
    (bicycle, stopping), ``inf`` for passive agents and continuous groups.

    Raises:
        ParameterError: Mixed barriers in one group.
    """
    cap = np.full(world.n, np.inf)
    modes = []
    for g in world.groups:
        kinds = {world.params[i].barrier for i in g.index}
        if len(kinds) > 1:
            raise ParameterError(f"params.barrier: one barrier per vehicle kind, got {sorted(kinds)}")
        veh = g.vehicle
        kind = kinds.pop() if kinds else "continuous"
        # The sampled row is exact only where one control step moves the
        # reference point as the double integrator; other vehicles keep the
        # continuous row (docs/safety.md).
        if kind == "sampled" and not veh.zoh_exact:
            kind = "bicycle" if veh.bicycle_barrier else "continuous"
        modes.append(kind)
        ctrl = ~world.passive[g.index]
        if kind == "sampled":
            verts = veh.input_vertices(veh.read_state(world.data))
            if verts is None:
                raise ParameterError(f"params.barrier: 'sampled' needs an input polygon; "
                                     f"{veh.name} has none")
            c = barriers.brake_capacity(verts)
            cap[g.index[ctrl]] = c[ctrl]
        elif kind in ("stopping", "bicycle"):
            u_max = np.array([world.params[i].u_max for i in g.index], dtype=float)
            cap[g.index[ctrl]] = u_max[ctrl]
    return modes, cap


def split_by_group(world: World, modes: list[str], share: np.ndarray, cap: np.ndarray
                   ) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per group, the objects' shares and braking capacities (M,) its rows
    see: a controlled agent of a group with *another* braking row counts as
    an object that does not brake (share 1, capacity ``inf``), since the
    split of a pair's row in halves holds only if both agents keep the same
    barrier; a disc's sampled row and a car's bicycle row are not halves of
    one condition. Groups whose other groups all share their row get
    ``share``, ``cap`` themselves (the same arrays: nothing changes where
    every group has one row)."""
    out = []
    for gi in range(len(world.groups)):
        other = np.zeros(len(share), dtype=bool)
        for h, m in zip(world.groups, modes):
            if m != modes[gi]:
                other[h.index] = ~world.passive[h.index]
        if not other.any():
            out.append((share, cap))
            continue
        s, c = share.copy(), cap.copy()
        s[other], c[other] = 1.0, np.inf
        out.append((s, c))
    return out


class BicycleRows:
    """The sampled-data braking rows of a world's ``"bicycle"`` groups
    (:func:`mjcbf.barriers.bicycle.bicycle_brake_row`, compiled:
    :func:`mjcbf.qp.bicycle_kernel.bicycle_rows`).

    Args:
        world: The compiled world.
        modes: Each group's mode (:func:`barrier_of_groups`).
        n_objects: Number of objects ``M`` (agents, then disc obstacles).
    """

    def __init__(self, world: World, modes: list[str], n_objects: int):
        # An object brakes with this barrier: a controlled agent of a bicycle group.
        self.brakes = np.zeros(n_objects, dtype=bool)
        for g, m in zip(world.groups, modes):
            if m == "bicycle":
                self.brakes[g.index] = ~world.passive[g.index]
        self.u_max = world.param_array("u_max").copy()
        self.v_max = world.param_array("v_max").copy()
        self.alpha_c = world.param_array("alpha_c").copy()
        self.dt = float(world.scene.timestep)
        bicycle_kernel.warm_up()

    def radius(self, idx: np.ndarray, delta: float, speed_max: float) -> float:
        """Centre distance (m) beyond which no row of agents ``idx`` can bind
        (:func:`mjcbf.barriers.bicycle.bicycle_brake_radius`, plus 1 % and
        1 mm for the row tolerance); ``delta``: largest sum of inflated radii,
        ``speed_max``: largest object speed of the step, in [m/s]."""
        u = float(self.u_max[idx].max())
        gamma = min(1.0, float(self.alpha_c[idx].min()) * self.dt)
        r = bicycle.bicycle_brake_radius(delta, speed_max, u, float(self.u_max[idx].min()),
                                         gamma, self.dt)
        return 1.01 * r + 1e-3

    def rows(self, veh, X: np.ndarray, rows: np.ndarray, idx: np.ndarray, pairs: tuple,
             objects: tuple, p_i: np.ndarray, U_ref: np.ndarray, cap: np.ndarray,
             tol: float) -> tuple:
        """Rows of the controlled agents ``idx`` (k,): rows ``rows`` (k,) of the
        group of vehicle ``veh`` (whose ``steer_max`` and wheelbase ``L`` give
        the largest curvature), states ``X`` (k, 4); ``pairs = (n_, j_,
        kappa)`` and ``objects = (P, V, R, share, cap)`` as the pair kernel
        gets them; ``cap``: the agents' braking decelerations (k,). Returns
        :func:`~mjcbf.qp.bicycle_kernel.bicycle_rows`' ``(hmin, G, b, owner,
        shares, bad, hmin_a)``."""
        dt = self.dt
        speed = np.maximum(X[:, 3], 0.0)  # (a wheeled car may roll back slightly)
        u_max, v_max = self.u_max[idx], self.v_max[idx]
        a_top = np.maximum(np.minimum(u_max, (v_max - speed) / dt), bicycle.brake(speed, cap, dt))
        kmax = veh.steer_max[rows] / veh.L[rows]
        c_ = np.ascontiguousarray
        return bicycle_kernel.bicycle_rows(
            *pairs, idx, *(c_(o) for o in objects), self.brakes, c_(p_i), c_(X[:, 2]),
            c_(speed), c_(U_ref), c_(cap), c_(u_max), c_(a_top), c_(kmax),
            c_(self.alpha_c[idx]), dt, tol)
