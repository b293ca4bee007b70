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

import math
import warnings

import numpy as np

from ... import barriers
from ...barriers import bicycle
from ...errors import ParameterError
from ...qp import bicycle_kernel, mixed_kernel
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
            if kind == "continuous" and world.scene.param_overrides.get("barrier") == "sampled":
                warnings.warn(f"params.barrier: 'sampled' needs a vehicle whose step is exact "
                              f"under the zero-order hold (zoh_exact); {veh.name} is not, so "
                              f"it keeps the continuous row")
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


def shared_pairs(world: World, modes: list[str]) -> np.ndarray:
    """Per agent (N,): a controlled agent of a ``"sampled"`` (disc) or a
    ``"bicycle"`` (car) group in a world with both, where every agent of
    those groups has ``params.mixed_pairs = "shared"``: its pairs with the
    other kind keep the barrier both share (:mod:`mjcbf.barriers.mixed`)."""
    out = np.zeros(world.n, dtype=bool)
    if not {"sampled", "bicycle"} <= set(modes):
        return out
    both = [g for g, m in zip(world.groups, modes) if m in ("sampled", "bicycle")]
    if any(world.params[i].mixed_pairs != "shared" for g in both for i in g.index):
        return out
    for g in both:
        out[g.index] = ~world.passive[g.index]
    return out


def split_by_group(world: World, modes: list[str], share: np.ndarray, cap: np.ndarray,
                   shared: np.ndarray | None = None) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per group, the objects' shares and braking capacities (M,) its rows
    see: a controlled agent of a group with *another* braking row counts as
    an object that does not brake (share 1, capacity ``inf``), since the
    split of a pair's row in halves holds only if both agents keep the same
    barrier; a disc's sampled row and a car's bicycle row are not halves of
    one condition. The exception are the pairs of :func:`shared_pairs`
    (``shared`` (N,)): a disc group sees those cars with share 0 (their
    rows are the shared barrier's, :mod:`mjcbf.qp.mixed_kernel`, not the
    pair kernel's) and their ``u_max``; a car group sees those discs as
    they are (share 2, the polygon's capacity: they brake). Groups whose
    other groups all share their row get ``share``, ``cap`` themselves (the
    same arrays: nothing changes where every group has one row)."""
    shared = np.zeros(world.n, dtype=bool) if shared is None else shared
    out = []
    for gi, g in enumerate(world.groups):
        other = np.zeros(len(share), dtype=bool)
        for h, m in zip(world.groups, modes):
            if m != modes[gi]:
                other[h.index] = ~world.passive[h.index]
        mine = bool(shared[g.index].any())
        zero = np.zeros(len(share), dtype=bool)
        if mine:
            zero[:world.n] = other[:world.n] & shared
            other[:world.n] &= ~shared
        if not other.any() and not zero.any():
            out.append((share, cap))
            continue
        s, c = share.copy(), cap.copy()
        s[other], c[other] = 1.0, np.inf
        if modes[gi] == "sampled":
            s[zero] = 0.0
        out.append((s, c))
    return out


def extra_radius(ctrl, gi: int, idx: np.ndarray, radius: float, bike: bool) -> float:
    """The candidate-pair radius (m) of group ``gi``'s agents ``idx`` widened
    to where the bicycle rows (``bike``) or the shared disc-car rows can bind."""
    if not math.isfinite(radius):
        return radius
    delta = float(ctrl.R[idx].max() + ctrl.R.max())
    speed = ctrl.neighbours.speed_max
    if bike:
        radius = max(radius, ctrl.bike.radius(idx, delta, speed))
    if ctrl.mixed is not None and gi in ctrl.mixed.groups:
        radius = max(radius, ctrl.mixed.radius(idx, delta, speed))
    return radius


class BicycleRows:
    """The sampled-data braking rows of a world's ``"bicycle"`` groups
    (:func:`mjcbf.barriers.bicycle.bicycle_brake_row`, compiled:
    :func:`mjcbf.qp.bicycle_kernel.bicycle_rows`).

    Args:
        world: The compiled world.
        modes: Each group's mode (:func:`barrier_of_groups`).
        n_objects: Number of objects ``M`` (agents, then disc obstacles).
    """

    def __init__(self, world: World, modes: list[str], n_objects: int,
                 shared: np.ndarray | None = None):
        # An object brakes with this barrier: a controlled agent of a bicycle
        # group, or a disc of a shared pair (shared (N,)); its stopping
        # distance has the term lin dt |v| (0.5 a car's, 0 a disc's).
        self.brakes = np.zeros(n_objects, dtype=bool)
        self.lin = np.zeros(n_objects)
        for g, m in zip(world.groups, modes):
            if m == "bicycle":
                self.brakes[g.index] = ~world.passive[g.index]
                self.lin[g.index] = 0.5
        if shared is not None:
            self.brakes[:world.n] |= shared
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
            *pairs, idx, *(c_(o) for o in objects), self.brakes, self.lin, c_(p_i), c_(X[:, 2]),
            c_(speed), c_(U_ref), c_(cap), c_(u_max), c_(a_top), c_(kmax),
            c_(self.alpha_c[idx]), dt, tol)


class MixedRows:
    """The disc rows of the barrier discs and cars share
    (:func:`shared_pairs`; :mod:`mjcbf.barriers.mixed`, compiled:
    :func:`mjcbf.qp.mixed_kernel.mixed_rows`), merged into a disc group's
    hard block.

    Args:
        world: The compiled world. modes: Each group's mode.
        shared: :func:`shared_pairs` (N,).
        cap: Braking capacity per object (M,), in [m/s^2] (``inf``: none).
    """

    def __init__(self, world: World, modes: list[str], shared: np.ndarray, cap: np.ndarray):
        self.groups = {gi for gi, (g, m) in enumerate(zip(world.groups, modes))
                       if m == "sampled" and shared[g.index].any()}
        self.cap = np.asarray(cap, dtype=float)
        # (the smallest finite braking capacity of any object: it sets s(x))
        self.cap_min = float(np.min(self.cap[np.isfinite(self.cap)], initial=np.inf))
        self.u_max = world.param_array("u_max").copy()
        self.alpha_c = world.param_array("alpha_c").copy()
        self.dt = float(world.scene.timestep)
        mixed_kernel.warm_up()

    def radius(self, idx: np.ndarray, delta: float, speed: float) -> float:
        """Centre distance (m) beyond which no row of discs ``idx`` binds:
        with ``x`` = ``speed`` bounding every speed [m/s], ``h >= d - delta -
        2 s(x)`` (``s`` the larger of the two stopping distances, at the
        smallest capacity of any object) and the row's left side is at least
        ``-W``, ``W = dt (x + u dt) + ((x + u dt)^2 - x^2 + dt^2 u^2) / (2 a)``;
        it holds on the polygon once ``(gamma / 2) h >= W``."""
        x, u, dt = float(speed), float(self.u_max[idx].max()), self.dt
        a = float(self.cap[idx].min())
        gamma = min(1.0, float(self.alpha_c[idx].min()) * dt)
        s = float(bicycle.sigma(x, min(a, self.cap_min), dt))
        W = dt * (x + u * dt) + ((x + u * dt) ** 2 - x * x + dt * dt * u * u) / (2.0 * a)
        return 1.01 * (delta + 2.0 * s + 2.0 * W / gamma) + 1e-3

    def merge(self, n_, j_, idx, objects: tuple, p_i, v_i, a, B, verts, uniform: bool,
              U_ref, tol: float, out: tuple) -> tuple:
        """The pair kernel's ``out = (hmin, Gc, bc, nc, sc, bad, hmin_a, jc)``
        with the shared pairs' rows merged in by owner (share 2: the car
        brakes too) and their barriers in the minima; ``objects = (P, V, R,
        share, cap)`` of the group's view (:func:`split_by_group`)."""
        hmin, Gc, bc, nc, sc, bad, hmin_a, jc = out
        c_ = np.ascontiguousarray
        hm, G, b, owner, obj, bad_m, hmin_m = mixed_kernel.mixed_rows(
            n_, j_, idx, *(c_(o) for o in objects), c_(p_i), c_(v_i), c_(a), c_(B), c_(verts),
            uniform, c_(U_ref), self.alpha_c[idx], self.dt, tol)
        order = np.argsort(np.concatenate([nc, owner]), kind="stable")
        return (min(hmin, hm), np.concatenate([Gc, G])[order], np.concatenate([bc, b])[order],
                np.concatenate([nc, owner])[order],
                np.concatenate([sc, np.full(len(b), 2.0)])[order], bad | bad_m,
                np.minimum(hmin_a, hmin_m), np.concatenate([jc, obj])[order])
