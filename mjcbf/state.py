"""One snapshot of every agent's state, read once per step and shared.

The simulation loop reads a :class:`Snapshot` after each ``mj_step`` and
hands the same object to the controller (for the next command), the
recorder and the ``on_step`` hook (the video), so every consumer of a step
sees one state. Consumers must not write into its arrays: one that wants to
change what it sees (observation noise,
:attr:`mjcbf.controllers.Controller.observation_filters`) makes its own copy
(``tests/test_snapshot.py`` checks that a run leaves every snapshot as it
was read). The arrays are not flagged read-only: numba compiles a separate
version of every kernel for read-only arrays, which would double the
first-run compilation or put it inside a timed control step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Snapshot:
    """The state of every agent at one instant.

    Attributes:
        time: ``MjData.time`` it was read at, in [s].
        states: One state array per vehicle group, (k_g, nx_g), in the
            group's own units (:meth:`mjcbf.vehicles.Vehicle.read_state`).
        P: Reference-point positions of all agents (N, d), in [m].
        V: Reference-point velocities of all agents (N, d), in [m/s].
    """

    time: float
    states: tuple[np.ndarray, ...]
    P: np.ndarray
    V: np.ndarray

    def unpack(self) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
        """``(states, P, V)`` as :meth:`mjcbf.world.World.read` returns them."""
        return list(self.states), self.P, self.V


def index_span(index: np.ndarray) -> slice | np.ndarray:
    """``index`` (k,) as the slice it equals when it is a run ``i0, i0 + 1, ...``
    (reading or writing a slice costs about half a fancy indexing), else itself."""
    k = len(index)
    if k and np.array_equal(index, np.arange(index[0], index[0] + k)):
        return slice(int(index[0]), int(index[0]) + k)
    return index
