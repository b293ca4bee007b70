"""Parked agents give way to blocked ones (``[deadlock] yield_distance``).

An agent that has reached its goal holds it: its reference law pulls it back
to the goal, and the VO rows move it aside only a little. In a crowd of
unequal discs (``scenes/hard/random20.toml``) an agent can find the way to
its goal walled in by neighbours parked at theirs, with gaps narrower than
its own (inflated) diameter; rotating its own reference (the symmetry
breaker) or detouring to its right (the right-hand rule) then only walks it
around the wall. This is the classic "robots at their goals must still
yield" situation of reciprocal avoidance (ORCA gives a parked robot a
preferred velocity of zero and half the avoidance, so it moves aside).

Here a parked agent ``j`` (within its goal tolerance) yields to a *blocked*
agent ``i`` (outside its goal tolerance, less than ``stall_progress`` of
progress toward its goal over the last ``stall_time``) when ``i`` is within
``yield_distance`` and ``j`` is close to ``i``'s straight path to its goal:
``j`` then tracks a temporary goal moved away from that path,

    g_j' = g_j + (c_ij - e_ij) n_ij,   c_ij = (R_i + R_j) + yield_margin,

with ``e_ij`` the distance of ``j``'s goal from ``i``'s path segment, ``n_ij``
the unit normal from the path to ``g_j`` (the side ``j`` is on; its left
for a ``j`` exactly on the path) and ``R`` the controller's inflated radii.
A parked agent that only crowds ``i``'s path (``R_i + R_j <= e_ij``: its
inflated disc is clear of the path, but within ``yield_margin``) yields
only where there is room (``yield_room``, on by default): no other agent's
inflated disc, where it stands now, overlaps ``j``'s at ``g_j'``. One that
blocks the path (``e_ij < R_i + R_j``) yields regardless, pushing its
neighbours if it must (a crowd of unequal discs, ``random20``, needs that).
Where the neighbours are packed as tightly as the goals
(``scenes/hard/circle16_r3.toml``: goals 1.17 m apart, inflated diameter
1.1 m) an arriving agent's path ends within the margin of its neighbours'
goals, and without the check a parked neighbour's small step aside pushed
the next one off its goal, which then yielded or was pushed in turn.

``j`` keeps yielding to ``i`` until ``i`` has passed it (``j`` no longer ahead
of ``i`` on its path), reached its goal, moved farther than twice
``yield_distance`` away, or ``waypoint_timeout`` has passed; then it returns
to its goal.

With ``yield_moving = true`` two *blocked* agents can settle it the same
way: when ``j`` (the higher index) is within ``yield_distance`` of ``i``,
ahead of ``i`` and near its path, and ``i`` near ``j``'s path, ``j`` steps
off ``i``'s path from where it stands (``g_j`` above replaced by ``j``'s
position, so the temporary goal moves with it until it is clear) under the
same end rules; a yielding agent is never yielded to in turn. This is a
fixed priority by index, as in prioritised planning (Erdmann and
Lozano-Perez, "On multiple moving objects", Algorithmica 2, 1987): a strict
order between the two, so they cannot both give way.

Like every scheme this changes only reference inputs (``u_ref``) through the
vehicle's own reference law (:class:`~mjcbf.sim.deadlock_common.RedirectedReference`);
every hard row is built from the true state as before, so safety is
untouched. It acts within one vehicle group (a filter sees its group only).
"""

from __future__ import annotations

import collections

import numpy as np

from .deadlock_common import RedirectedReference, SchemeFilter


class Yielding:
    """A group's scheme filter, plus parked agents yielding to blocked ones.

    Args:
        inner: The group's scheme filter (symmetry breaker, right-hand rule).
        radius: Inflated radius of each agent of the group (k,), in [m].
        goal_tolerance: Each agent's goal tolerance (k,), in [m].
        config: The ``[deadlock]`` option.

    Attributes:
        yields: Number of (parked agent, blocked agent) yields started.
        yield_steps: Agent-steps a parked agent tracked a temporary goal.
    """

    def __init__(self, inner: SchemeFilter, radius: np.ndarray, goal_tolerance: np.ndarray,
                 config):
        self.inner = inner
        self.R = np.asarray(radius, dtype=float)
        self.tol = np.asarray(goal_tolerance, dtype=float)
        self.config = config
        k = len(self.R)
        self._hist: collections.deque[np.ndarray] | None = None  # distances, last stall_time
        self.for_agent = np.full(k, -1)      # whom each parked agent yields to
        self.moving = np.zeros(k, dtype=bool)  # ... yielding from where it stands
        self.time_left = np.zeros(k)
        self.redirect = RedirectedReference(inner.vehicle)
        self.yields = 0
        self.yield_steps = 0

    @property
    def triggers(self) -> int:
        """The wrapped scheme's :attr:`~.deadlock_common.SchemeFilter.triggers`."""
        return self.inner.triggers

    @property
    def active_steps(self) -> int:
        """The wrapped scheme's :attr:`~.deadlock_common.SchemeFilter.active_steps`."""
        return self.inner.active_steps

    def _blocked(self, dist: np.ndarray, away: np.ndarray, dt: float) -> np.ndarray:
        """Agents (k,) whose distance to goal fell by less than ``stall_progress``
        over the last ``stall_time``."""
        if self._hist is None:
            n = max(1, int(round(self.config.stall_time / dt)))
            self._hist = collections.deque(maxlen=n + 1)
        self._hist.append(dist.copy())
        if len(self._hist) < self._hist.maxlen:
            return np.zeros(len(dist), dtype=bool)
        return away & (self._hist[0] - dist < self.config.stall_progress)

    def __call__(self, X: np.ndarray, goals: np.ndarray, dt: float, U: np.ndarray
                 ) -> np.ndarray:
        U = self.inner(X, goals, dt, U)
        if X.shape[0] != len(self.R):
            return U  # (a call with the controlled rows only: the scheme alone)
        cfg = self.config
        p, _, _, _ = self.inner.vehicle.point_dynamics(X)
        p, g = p[:, :2], np.asarray(goals, dtype=float)[:, :2]
        dist = np.linalg.norm(g - p, axis=1)
        away = dist > self.tol
        blocked = self._blocked(dist, away, dt)
        controlled = np.zeros(len(away), dtype=bool)
        controlled[self.inner.controlled] = True
        parked = ~away & controlled
        # End yields that are no longer needed.
        on = self.for_agent >= 0
        if np.any(on):
            j = np.nonzero(on)[0]
            i = self.for_agent[j]
            lam, _, _ = _on_path(p[i], g[i], self._anchor(p, g, j))
            end = (~away[i]) | (lam <= 0.0) | (self.time_left[j] <= 0) \
                | (np.linalg.norm(p[i] - p[j], axis=1) > 2.0 * cfg.yield_distance)
            self.for_agent[j[end]] = -1
        # Start yields for blocked agents.
        for i in np.nonzero(blocked)[0]:
            near = parked & (self.for_agent < 0) & \
                (np.linalg.norm(p - p[i], axis=1) <= cfg.yield_distance)
            near[i] = False
            for j in np.nonzero(near)[0]:
                lam, e, n = _on_path(p[i:i + 1], g[i:i + 1], g[j:j + 1])
                reach = self.R[i] + self.R[j]   # (e below it: j's disc blocks the path)
                if 0.0 < lam[0] and e[0] < reach + cfg.yield_margin and \
                        (not cfg.yield_room or e[0] < reach
                         or self._free(p, i, j, self._aside([i], [j], g[j:j + 1], e, n)[0])):
                    self._start(j, i, False)
        if cfg.yield_moving:
            self._mutual(p, g, blocked & controlled)
        on = self.for_agent >= 0
        if not np.any(on):
            self.redirect.idle()
            return U
        j = np.nonzero(on)[0]
        i = self.for_agent[j]
        a = self._anchor(p, g, j)
        _, e, n = _on_path(p[i], g[i], a)
        temp = np.array(goals, dtype=float)
        temp[j, :2] = self._aside(i, j, a, e, n)
        self.time_left[j] -= dt
        self.yield_steps += len(j)
        U = U.copy()
        U[on] = self.redirect(X, temp, dt, on)[on]
        return U

    def _start(self, j: int, i: int, moving: bool) -> None:
        self.for_agent[j] = i
        self.moving[j] = moving
        self.time_left[j] = self.config.waypoint_timeout
        self.yields += 1

    def _aside(self, i, j, anchor: np.ndarray, e: np.ndarray, n: np.ndarray) -> np.ndarray:
        """The temporary goals ``g_j'`` (m, 2) of agents ``j`` yielding to
        agents ``i`` (m,): ``anchor`` (m, 2) moved along ``n`` (m, 2) until
        it is ``R_i + R_j + yield_margin`` from ``i``'s path (``e`` (m,):
        the anchor's distance from it now, in [m]; :func:`_on_path`)."""
        shift = np.maximum(self.R[i] + self.R[j] + self.config.yield_margin - e, 0.0)
        return anchor + shift[:, None] * n

    def _free(self, p: np.ndarray, i: int, j: int, q: np.ndarray) -> bool:
        """Is the point ``q`` (2,) free for agent ``j`` yielding to ``i``: no
        agent but ``i`` and ``j``, where it stands (``p`` (k, 2)), with its
        inflated disc overlapping ``j``'s at ``q``?"""
        gap = np.linalg.norm(p - q, axis=1) - self.R - self.R[j]
        gap[[i, j]] = np.inf
        return bool(np.all(gap >= 0.0))

    def _anchor(self, p: np.ndarray, g: np.ndarray, j: np.ndarray) -> np.ndarray:
        """Where each yielding agent ``j`` steps aside from (m, 2): its goal
        if parked, else its position."""
        return np.where(self.moving[j][:, None], p[j], g[j])

    def _mutual(self, p: np.ndarray, g: np.ndarray, free: np.ndarray) -> None:
        """Start the yields of the blocked controlled agents ``free`` (k,)
        that block each other (``yield_moving``): the higher index gives way."""
        cfg = self.config
        for i in np.nonzero(free)[0]:
            if self.for_agent[i] >= 0:
                continue   # (yielding itself: not yielded to)
            near = free & (self.for_agent < 0) & (np.arange(len(free)) > i) & \
                (np.linalg.norm(p - p[i], axis=1) <= cfg.yield_distance)
            for j in np.nonzero(near)[0]:
                c = self.R[i] + self.R[j] + cfg.yield_margin
                lam, e, _ = _on_path(p[i:i + 1], g[i:i + 1], p[j:j + 1])
                back, f, _ = _on_path(p[j:j + 1], g[j:j + 1], p[i:i + 1])
                if 0.0 < lam[0] and e[0] < c and 0.0 < back[0] and f[0] < c:
                    self._start(j, i, True)


def _on_path(a: np.ndarray, b: np.ndarray, q: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where points ``q`` (m, 2) lie relative to segments ``a -> b`` (m, 2):
    the projection parameter ``lam`` (m,) (0 at ``a``, 1 at ``b``, unclipped),
    the distance ``e`` (m,) to the segment, in [m], and the unit normal ``n``
    (m, 2) from the segment's nearest point toward ``q`` (the segment's left
    where ``q`` lies on it)."""
    d = b - a
    L2 = np.maximum(np.einsum("mi,mi->m", d, d), 1e-12)
    lam = np.einsum("mi,mi->m", q - a, d) / L2
    near = a + np.clip(lam, 0.0, 1.0)[:, None] * d
    w = q - near
    e = np.linalg.norm(w, axis=1)
    left = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.sqrt(L2)[:, None]
    n = np.where((e > 1e-9)[:, None], w / np.maximum(e, 1e-12)[:, None], left)
    return lam, e, n


__all__ = ["Yielding"]
