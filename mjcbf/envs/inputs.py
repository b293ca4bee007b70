"""The controlled agents of one vehicle group as the environments see them:
where their actions go, each agent's input bounds, and the law that parks
an agent at its goal."""

from __future__ import annotations

import numba
import numpy as np

from ..world import Group, World

PARK_KP = 1.0   # [1/s^2]: with PARK_KD critically damped (double pole at -1 /s)
PARK_KD = 2.0   # [1/s]


class ControlledGroup:
    """One vehicle group's controlled agents.

    Attributes:
        vehicle: The group's vehicle.
        rows: Their positions in the group (k',), as ``Vehicle.write_ctrl`` takes.
        pos: Their positions in ``World.controlled`` order (k',).
        low, high: Bounding box of each agent's input set (k', nu), in the
            vehicle's input units.
        G, h: Each agent's input set ``G u <= h``, (k', r, nu) and (k', r),
            at the start state (every shipped vehicle's is constant).
        point_mass: Every agent's reference point is a double integrator
            (``dv/dt = u``, ``u`` of the point's dimension: 2, or 3 in space).
    """

    def __init__(self, world: World, g: Group, dt: float):
        ctrl = world.controlled
        self.vehicle = g.vehicle
        self.rows = np.nonzero(~world.passive[g.index])[0]
        self.pos = np.searchsorted(ctrl, g.index[self.rows])
        self.goal = world.goal[g.index[self.rows]]
        X = g.vehicle.read_state(world.data)
        _, _, a, B = g.vehicle.point_dynamics(X)
        square = B.shape[1] == B.shape[2]
        self.point_mass = bool(square and np.allclose(a, 0.0)
                               and np.allclose(B, np.eye(B.shape[1])))
        verts = g.vehicle.input_vertices(X)
        if verts is not None:
            self.low = np.ascontiguousarray(np.asarray(verts, dtype=float).min(axis=1)[self.rows])
            self.high = np.ascontiguousarray(np.asarray(verts, dtype=float).max(axis=1)[self.rows])
        else:
            u_max = world.param_array("u_max")[g.index[self.rows]]
            self.high = np.repeat(u_max[:, None], g.vehicle.nu, axis=1)
            self.low = -self.high
        rows_in = g.vehicle.input_rows(X, dt)
        self.G = np.ascontiguousarray(np.asarray(rows_in.G_in, dtype=float)[self.rows])
        self.h = np.ascontiguousarray(np.asarray(rows_in.h_in, dtype=float)[self.rows])
        # Scaling towards zero lands in the input set only where 0 is inside it.
        self.scalable = np.all(self.h > 0.0, axis=1)

    def clip(self, U: np.ndarray) -> np.ndarray:
        """``U`` (k', nu) clipped to the box, then scaled towards zero into
        ``G u <= h`` (direction kept)."""
        out = np.empty((len(self.rows), self.G.shape[2]))
        _clip(np.ascontiguousarray(U, dtype=float), self.low, self.high, self.G, self.h,
              self.scalable, out)
        return out

    def park(self, X: np.ndarray) -> np.ndarray:
        """Inputs (k', nu) holding each agent at its goal, for the group's
        state ``X``: a critically damped PD law on the reference point
        (point-mass vehicles), else the vehicle's braking input; clipped."""
        if self.point_mass:
            p, v, _, _ = self.vehicle.point_dynamics(X)
            U = PARK_KP * (self.goal - p[self.rows]) - PARK_KD * v[self.rows]
        else:
            U = self.vehicle.brake(X)[self.rows]
        return self.clip(U)


@numba.njit(cache=True)
def _clip(U, low, high, G, h, scalable, out):
    """:meth:`ControlledGroup.clip` into ``out`` (k', nu)."""
    k, nu = U.shape
    for n in range(k):
        for c in range(nu):
            out[n, c] = min(max(U[n, c], low[n, c]), high[n, c])
        if not scalable[n]:
            continue
        ratio = 1.0
        for r in range(G.shape[1]):
            s = 0.0
            for c in range(nu):
                s += G[n, r, c] * out[n, c]
            if s > h[n, r]:
                ratio = min(ratio, h[n, r] / s)
        if ratio < 1.0:
            for c in range(nu):
                out[n, c] *= max(ratio, 0.0)


__all__ = ["ControlledGroup", "PARK_KP", "PARK_KD"]
