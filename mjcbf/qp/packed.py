"""The packed results of a compiled group step (:func:`mjcbf.qp.step_kernel.group_step`).

Boxing a returned array costs ~0.35 us, so the step returns its row blocks
and the PIQP problems of the agents it leaves to Python (:func:`problems`)
as two arrays (:func:`pack`; :func:`unpack`, :func:`problems_of` and
:func:`packed_problem` give views of them). :func:`audit` counts hard-row
violations on the packed blocks without unpacking them in Python.
"""

from __future__ import annotations

import numba
import numpy as np

from . import jitcache
from .problem import agent_arrays
from .rows import offsets, violators


@numba.njit(cache=True)
def pack(floats, ints):
    """The arrays of ``floats`` and of ``ints`` (tuples of 1-D arrays) each
    concatenated into one: a returned array costs ~0.35 us to box, so
    :func:`mjcbf.qp.step_kernel.group_step` returns two (:func:`unpack` has the layout)."""
    n = 0
    for x in floats:
        n += x.shape[0]
    fb = np.empty(n)
    t = 0
    for x in floats:
        fb[t:t + x.shape[0]] = x
        t += x.shape[0]
    n = 0
    for x in ints:
        n += x.shape[0]
    ib = np.empty(n, dtype=np.int64)
    t = 0
    for x in ints:
        ib[t:t + x.shape[0]] = x
        t += x.shape[0]
    return fb, ib


def unpack(fb: np.ndarray, ib: np.ndarray, k: int, Qc: int, Qv: int, Qs: int, Qi: int,
           block: int) -> tuple[np.ndarray, ...]:
    """Views of :func:`group_step`'s packed results ``fb``, ``ib`` for ``k``
    agents and ``Qc``, ``Qv``, ``Qs``, ``Qi`` hard, VO, speed and input-set
    rows: ``block`` 0 ``(hmin_a, answer, status)``; 1, 2, 3, 4 the hard, VO,
    speed, input-set rows ``(G, h, owner, w)`` (``w``: the hard rows'
    shares, the VO rows' weights; empty for the others); 5 the hard rows'
    objects (Qc,)."""
    if block == 0:
        return fb[:k], ib[:k], ib[k:2 * k]
    if block == 5:
        i = 2 * k + Qc + Qv + Qs + Qi
        return ib[i:i + Qc]
    f, i = k, 2 * k
    for Q, w in ((Qc, 1), (Qv, 1), (Qs, 0), (Qi, 0))[:block - 1]:
        f, i = f + (3 + w) * Q, i + Q
    Q, w = (Qc, Qv, Qs, Qi)[block - 1], block < 3
    return (fb[f:f + 2 * Q].reshape(Q, 2), fb[f + 2 * Q:f + 3 * Q], ib[i:i + Q],
            fb[f + 3 * Q:f + 4 * Q] if w else np.zeros(0))


@numba.njit(cache=True)
def problems(U_ref, k_u, answer, status, left, Gv, bv, wv, nv, Gc, bc, nc, Gs, hs, off_s, Gi,
              hi, off_i):
    """The PIQP problems of the agents left to PIQP (``answer`` -1 and not
    certified infeasible, ``status`` != 1), as the controller's ``_solve``
    builds them (:func:`mjcbf.qp.problem.agent_arrays`, the same call),
    packed: ``qb`` holds each problem's ``P`` (n, n) and ``G`` (r, n) in
    column-major order, then ``c`` (n,) and ``h`` (r,); ``qi`` (4 per
    agent) its offset in ``qb``, ``n``, ``r`` and slack count ``m``
    (:func:`packed_problem`). Empty when ``left`` is 0."""
    k = answer.shape[0]
    todo = np.zeros(k, dtype=np.bool_)
    if left > 0:
        for n in range(k):
            todo[n] = answer[n] == -1 and status[n] != 1
    off_v, off_c = offsets(nv, k), offsets(nc, k)
    E2 = np.zeros((0, 2))
    E1 = np.zeros(0)
    size = 0
    for n in range(k):
        if todo[n]:
            m = off_v[n + 1] - off_v[n]
            r = m + off_c[n + 1] - off_c[n] + off_s[n + 1] - off_s[n] + off_i[n + 1] - off_i[n]
            size += (2 + m) * (2 + m) + (2 + m) * r + 2 + m + r
    qb = np.empty(size)
    qi = np.full(4 * k, -1, dtype=np.int64)
    t = 0
    for n in range(k):
        if not todo[n]:
            continue
        P, c, G, h = agent_arrays(U_ref[n], k_u[n], False, Gv, bv, wv, off_v[n], off_v[n + 1],
                                  E2, E1, E1, Gc, bc, off_c[n], off_c[n + 1], E2, E1, Gs, hs,
                                  off_s[n], off_s[n + 1], Gi, hi, off_i[n], off_i[n + 1])
        nn, r = c.shape[0], h.shape[0]
        qi[4 * n] = t
        qi[4 * n + 1] = nn
        qi[4 * n + 2] = r
        qi[4 * n + 3] = off_v[n + 1] - off_v[n]
        for j in range(nn):          # (column-major, as P and G are)
            for i in range(nn):
                qb[t] = P[i, j]
                t += 1
        for j in range(nn):
            for i in range(r):
                qb[t] = G[i, j]
                t += 1
        for i in range(nn):
            qb[t] = c[i]
            t += 1
        for i in range(r):
            qb[t] = h[i]
            t += 1
    return qb, qi


@numba.njit(cache=True)
def audit(fb, ib, k, Qc, U, tol, exempt):
    """Agents whose inputs ``U`` (k, 2) violate one of their hard rows (of
    :func:`group_step`'s packed results ``fb``, ``ib`` with ``Qc`` hard rows)
    by more than ``tol * (1 + max |h|)``, not counting those of ``exempt``
    (k,) bool (or empty): :meth:`mjcbf.qp.rows.RowBlock.violators` of the
    hard block, without unpacking it in Python."""
    return violators(ib[2 * k:2 * k + Qc], fb[k:k + 2 * Qc].reshape((Qc, 2)),
                     fb[k + 2 * Qc:k + 3 * Qc], U, k, tol, exempt)


def problems_of(fb: np.ndarray, ib: np.ndarray, k: int, Qc: int, Qv: int, Qs: int,
                Qi: int) -> tuple[np.ndarray, np.ndarray]:
    """Views ``(qb, qi)`` of the packed PIQP problems (:func:`problems`) that
    :func:`~mjcbf.qp.step_kernel.group_step` puts after its row blocks in
    ``fb``, ``ib`` (``k`` agents; ``Qc``, ``Qv``, ``Qs``, ``Qi`` rows as in
    :func:`unpack`), for :func:`packed_problem`."""
    return fb[k + 4 * (Qc + Qv) + 3 * (Qs + Qi):], ib[2 * k + 2 * Qc + Qv + Qs + Qi:]


def packed_problem(qb: np.ndarray, qi: np.ndarray, n: int) -> tuple | None:
    """Agent ``n``'s problem ``(P, c, G, h, m)`` of :func:`group_step`'s packed
    PIQP problems ``qb`` and ``qi`` (views; ``P``, ``G`` Fortran-ordered, as
    PIQP takes them), or ``None`` if none was packed for it."""
    # (Only this agent's entries become Python ints: qi has 4 per agent of
    # the group, and a list of all of them each step feeds the garbage collector.)
    t, nn, r, m = qi[4 * n:4 * n + 4].tolist()
    if t < 0:
        return None
    P = qb[t:t + nn * nn].reshape((nn, nn), order="F")
    t += nn * nn
    G = qb[t:t + r * nn].reshape((r, nn), order="F")
    t += r * nn
    return P, qb[t:t + nn], G, qb[t + nn:t + nn + r], m


_DEPENDS = ("packed", "problem", "rows")
"""Modules whose kernels this module's compile in, relative to this package."""

jitcache.refresh("packed", jitcache.kernels(globals()), _DEPENDS, __file__)
