"""What one step of the CBF-VO controller works on and produces, per
vehicle group."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ...qp.packed import unpack
from ...qp.rows import LazyRowBlock, RowBlock


class GroupStep(NamedTuple):
    """The rows and answers of one vehicle group at the last step (diagnostics).

    Attributes:
        index: Scene indices of the group's controlled agents (k,).
        u_ref: Reference inputs (k, nu). u: Applied inputs (k, nu).
        soft: VO rows with their slack weights. hard: Braking and guard rows.
        speed: Kept speed rows. inputs: Input-set rows.
        answer: Per agent (k,): 0 ``u_ref``, 1 slack-eliminated minimiser,
            2 PIQP, 3 relaxed fallback, 4 braking fallback, 5 the exact solver,
            6 a joint QP with the controlled neighbours (:mod:`.joint`),
            7 the relaxed QP of such a cluster (``params.conflict_fallback``).
    """

    index: np.ndarray
    u_ref: np.ndarray
    u: np.ndarray
    soft: RowBlock
    hard: RowBlock
    speed: RowBlock
    inputs: RowBlock
    answer: np.ndarray


class GroupInputs(NamedTuple):
    """One group's inputs to its rows, computed for every group before any
    group's rows (the uneven split needs every agent's static barriers).

    Attributes:
        index: Scene indices of the controlled agents (k,).
        p_i, v_i, a, B: Reference points (k, d), [m], [m/s]; drift (k, d),
            [m/s^2]; input maps (k, d, nu).
        verts: Input polygon vertices (k, nv, nu), or ``None``.
        U_ref: Reference inputs (k, nu).
        static: Closest points of the nearby boxes and capsules
            (:meth:`.static.StaticRows.closest`), or ``None`` (none in the scene).
        static_h: Smallest braking barrier against those per agent (k,), in
            [m] (``inf`` if none).
    """

    index: np.ndarray
    p_i: np.ndarray
    v_i: np.ndarray
    a: np.ndarray
    B: np.ndarray
    verts: np.ndarray | None
    U_ref: np.ndarray
    static: tuple | None
    static_h: np.ndarray


def plain(a: np.ndarray) -> bool:
    """C-contiguous float64, as a concatenation would return it."""
    return a.dtype == np.float64 and a.flags.c_contiguous


def packed_blocks(k: int, fb: np.ndarray, ib: np.ndarray, sizes) -> tuple[LazyRowBlock, ...]:
    """The hard, VO (soft), speed and input-set row blocks of a fused step's
    packed results (:func:`mjcbf.qp.packed.unpack`; ``k`` agents): their
    arrays are views of ``fb``, ``ib``, made when first read."""
    return (LazyRowBlock(k, unpack, fb, ib, k, *sizes, 1, obj=5),
            LazyRowBlock(k, unpack, fb, ib, k, *sizes, 2),
            LazyRowBlock(k, unpack, fb, ib, k, *sizes, 3),
            LazyRowBlock(k, unpack, fb, ib, k, *sizes, 4))


def packed_step(idx, U_ref, U, fb, ib, sizes) -> GroupStep:
    """The :class:`GroupStep` of a fused step from its packed results (scene
    indices ``idx`` (k,), ``U_ref``, ``U`` (k, 2): the final inputs; the
    answers are ``ib``'s first ``k``, which the agents left to Python update
    in place)."""
    k = len(idx)
    hard, soft, speed, inputs = packed_blocks(k, fb, ib, sizes)
    return GroupStep(idx, U_ref, U, soft, hard, speed, inputs, ib[:k])
