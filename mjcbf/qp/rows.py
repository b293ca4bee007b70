"""Linear rows ``G u <= h`` of a vehicle group, as one owner-sorted block type.

Every row mjcbf builds (braking, guard, VO, speed limit, input set) belongs
to one agent of a group. A :class:`RowBlock` holds the rows of all agents of
the group, sorted by agent, so that one agent's rows are the slice
``block.range(n)`` and a whole step's checks run in one compiled loop.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_EMPTY_W = np.zeros(0)
_EMPTY_I = np.zeros(0, dtype=np.int64)
_NO_EXEMPT = np.zeros(0, dtype=np.bool_)
_OWNERS: dict[tuple[int, int], np.ndarray] = {}
"""Owner arrays of unmasked per-agent blocks, by (k, r) (never written to)."""


class RowBlock:
    """Rows ``G[t] u <= h[t]`` owned by agent ``owner[t]`` (sorted); treat as
    immutable (a plain slotted class: one is built per block and step).

    Attributes:
        G: (Q, nu). h: (Q,). owner: (Q,) int64, non-decreasing.
        w: Slack weight of each row (Q,) for soft rows; for the pairwise hard
            rows the share of each (2 against a controlled neighbour, 1
            otherwise), which orders what the fallback relaxes first.
        k: Number of agents of the group.
        obj: For the pairwise hard rows, the object of each row (Q,) int64
            (agents first, as the controller indexes objects), which the
            joint resolution of conflicts (:mod:`mjcbf.controllers.cbfvo.joint`)
            reads; empty for other blocks.
    """

    __slots__ = ("G", "h", "owner", "k", "w", "obj", "_off")

    def __init__(self, G: np.ndarray, h: np.ndarray, owner: np.ndarray, k: int,
                 w: np.ndarray = _EMPTY_W, obj: np.ndarray = _EMPTY_I):
        self.G = G
        self.h = h
        self.owner = owner
        self.k = k
        self.w = w
        self.obj = obj
        self._off: list[int] | None = None

    def _offsets(self) -> list[int]:
        off = self._off
        if off is None:  # computed on first use: most steps never need one agent's rows
            off = self._off = np.searchsorted(self.owner, np.arange(self.k + 1)).tolist()
        return off

    def __len__(self) -> int:
        return int(self.h.shape[0])

    @staticmethod
    def empty(nu: int, k: int) -> "RowBlock":
        return RowBlock(np.zeros((0, nu)), np.zeros(0), np.zeros(0, dtype=np.int64), k)

    @staticmethod
    def per_agent(G: np.ndarray, h: np.ndarray, keep: np.ndarray | None = None) -> "RowBlock":
        """A block from rows given per agent: ``G`` (k, r, nu), ``h`` (k, r)
        (C-contiguous), ``keep`` (k, r) (rows to keep; all by default)."""
        k, r, nu = G.shape
        if keep is None:
            owner = _OWNERS.get((k, r))
            if owner is None:
                owner = _OWNERS[(k, r)] = np.repeat(np.arange(k, dtype=np.int64), r)
            block = RowBlock(G.reshape(k * r, nu), h.reshape(k * r), owner, k)
            block._off = list(range(0, k * r + 1, r)) if r else [0] * (k + 1)
            return block
        G2, h2, owner, off = _compact(G, h, keep)
        block = RowBlock(G2, h2, owner, k)
        block._off = off.tolist()
        return block

    def offsets_array(self) -> np.ndarray:
        """Row offsets (k + 1,) int64: agent ``n``'s rows are ``[off[n], off[n + 1])``."""
        return np.asarray(self._offsets(), dtype=np.int64)

    def range(self, n: int) -> tuple[int, int]:
        """Row range ``[t0, t1)`` of agent ``n``."""
        off = self._offsets()
        return off[n], off[n + 1]

    def rows_of(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(G, h, w)`` of agent ``n`` (C-contiguous; ``w`` empty for hard rows)."""
        t0, t1 = self.range(n)
        w = self.w[t0:t1] if self.w.shape[0] else _EMPTY_W
        return (np.ascontiguousarray(self.G[t0:t1]), np.ascontiguousarray(self.h[t0:t1]),
                np.ascontiguousarray(w))

    def violation(self, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Worst violation ``max_t (G_t u_n - h_t)^+`` of each agent's rows by
        ``U`` (k, nu), and ``max_t |h_t|`` over them; both (k,)."""
        return violation(self.owner, self.G, self.h, U, self.k)

    def violators(self, U: np.ndarray, tol: float, exempt: np.ndarray | None = None) -> int:
        """Agents whose input ``U`` (k, nu) violates one of their rows by more
        than ``tol * (1 + max |h|)``, not counting those of ``exempt`` (k,)."""
        return violators(self.owner, self.G, self.h, U, self.k, tol,
                         _NO_EXEMPT if exempt is None else exempt)

    def violated(self, U: np.ndarray) -> np.ndarray:
        """(k,) true where ``U[n]`` violates one of agent ``n``'s rows
        (``violation(U)[0] > 0``, in one compiled pass)."""
        return violated(self.owner, self.G, self.h, U, self.k)


class LazyRowBlock(RowBlock):
    """A :class:`RowBlock` whose arrays ``G, h, owner, w`` are made on first
    use, as ``load(*args)`` returns them (views of a compiled step's packed
    results: most steps never read a group's rows from Python); ``obj`` as
    ``load(*args[:-1], obj)`` returns it if ``obj`` is given (the last
    argument names the block), else empty."""

    __slots__ = ("_src", "_obj")

    def __init__(self, k: int, load, *args, obj=None):
        self.k = k
        self._off = None
        self._src = (load, args)
        self._obj = obj

    def __getattr__(self, name: str):
        # (Called only while a slot is unset: after the first load, never.)
        load, args = self._src
        if name == "obj":
            self.obj = _EMPTY_I if self._obj is None else load(*args[:-1], self._obj)
            return self.obj
        if name not in ("G", "h", "owner", "w"):
            raise AttributeError(name)
        self.G, self.h, self.owner, self.w = load(*args)
        return getattr(self, name)


@numba.njit(cache=True)
def violators(owner, G, h, U, k, tol, exempt):
    """:meth:`RowBlock.violators` on plain arrays (compiled): the agents (of
    ``k``) whose rows ``U`` violates by more than ``tol * (1 + max |h|)``,
    not those of ``exempt`` (k,) bool (empty: none exempt)."""
    viol, hmax = violation(owner, G, h, U, k)
    count = 0
    for n in range(k):
        if viol[n] > tol * (1.0 + hmax[n]) and not (exempt.shape[0] and exempt[n]):
            count += 1
    return count


@numba.njit(cache=True)
def violation(owner, G, h, U, k):
    """:meth:`RowBlock.violation` on plain arrays (compiled)."""
    viol = np.zeros(k)
    hmax = np.zeros(k)
    nu = U.shape[1]
    for t in range(owner.shape[0]):
        n = owner[t]
        s = 0.0
        for c in range(nu):
            s += G[t, c] * U[n, c]
        e = s - h[t]  # > 0 exactly when s > h[t]
        if e > viol[n]:
            viol[n] = e
        ab = abs(h[t])
        if ab > hmax[n]:
            hmax[n] = ab
    return viol, hmax


@numba.njit(cache=True)
def violated(owner, G, h, U, k):
    """:meth:`RowBlock.violated` on plain arrays (compiled): ``s > h`` exactly
    where :func:`violation` reports ``s - h > 0``."""
    out = np.zeros(k, dtype=np.bool_)
    nu = U.shape[1]
    for t in range(owner.shape[0]):
        n = owner[t]
        s = 0.0
        for c in range(nu):
            s += G[t, c] * U[n, c]
        if s > h[t]:
            out[n] = True
    return out


@numba.njit(cache=True)
def _compact(G, h, keep):
    """The kept rows of per-agent rows (k, r, nu), (k, r) as an owner-sorted
    block ``(G (Q, nu), h (Q,), owner (Q,), offsets (k + 1,))``."""
    k, r, nu = G.shape
    Q = 0
    for n in range(k):
        for t in range(r):
            if keep[n, t]:
                Q += 1
    G2 = np.empty((Q, nu))
    h2 = np.empty(Q)
    owner = np.empty(Q, dtype=np.int64)
    off = np.empty(k + 1, dtype=np.int64)
    q = 0
    for n in range(k):
        off[n] = q
        for t in range(r):
            if keep[n, t]:
                for c in range(nu):
                    G2[q, c] = G[n, t, c]
                h2[q] = h[n, t]
                owner[q] = n
                q += 1
    off[k] = q
    return G2, h2, owner, off


@numba.njit(cache=True)
def offsets(owner, k):
    """Row offsets (k + 1,) of an owner-sorted block (``np.searchsorted(owner,
    np.arange(k + 1))``)."""
    off = np.empty(k + 1, dtype=np.int64)
    t = 0
    Q = owner.shape[0]
    for n in range(k + 1):
        while t < Q and owner[t] < n:
            t += 1
        off[n] = t
    return off


@numba.njit(cache=True)
def _per_agent(G, h):
    """Per-agent rows (k, r, nu), (k, r) as a block ``(G (k r, nu), h, owner,
    offsets)`` (all rows kept)."""
    k, r, nu = G.shape
    owner = np.empty(k * r, dtype=np.int64)
    off = np.empty(k + 1, dtype=np.int64)
    for n in range(k):
        off[n] = n * r
        for t in range(r):
            owner[n * r + t] = n
    off[k] = k * r
    return G.reshape(k * r, nu), h.reshape(k * r), owner, off


@numba.njit(cache=True)
def gather_blocks(n, Gb, hb, wb, offb):
    """Agent ``n``'s rows ``(G (m, nu), h, w)`` of owner-sorted blocks given
    as tuples (``G`` (Q_b, nu), ``h``, ``w`` (Q_b,), offsets ``offb`` (k + 1,)
    per block), stacked in block order."""
    m = 0
    for off in offb:
        m += off[n + 1] - off[n]
    nu = Gb[0].shape[1]
    G = np.empty((m, nu))
    h = np.empty(m)
    w = np.empty(m)
    t = 0
    for bl in range(len(offb)):
        off, Gq, hq, wq = offb[bl], Gb[bl], hb[bl], wb[bl]
        for q in range(off[n], off[n + 1]):
            for c in range(nu):
                G[t, c] = Gq[q, c]
            h[t] = hq[q]
            w[t] = wq[q]
            t += 1
    return G, h, w


@numba.njit(cache=True)
def scatter_blocks(lam, la, n, hard_off, hard_h):
    """Write agent ``n``'s multipliers ``la`` (its stacked hard rows) into
    ``lam``, the multipliers of every row of the hard blocks stacked."""
    t = 0
    base = 0
    for bl in range(len(hard_off)):
        off = hard_off[bl]
        for q in range(off[n], off[n + 1]):
            lam[base + q] = la[t]
            t += 1
        base += hard_h[bl].shape[0]


@numba.njit(cache=True)
def polygon_best(G, verts):
    """``max_v G[n, t] . verts[n, v]`` (k, r) of rows ``G`` (k, r, nu) over the
    vertices (k, nv, nu) of each agent's input polygon (``-inf`` without
    vertices): what :func:`polygon_keep` compares with ``h``. It does not
    depend on ``h``, so a caller whose ``G`` and vertices do not change
    computes it once."""
    k, r, nu = G.shape
    out = np.empty((k, r))
    for n in range(k):
        for t in range(r):
            best = -math.inf
            for v in range(verts.shape[1]):
                s = 0.0
                for c in range(nu):
                    s += G[n, t, c] * verts[n, v, c]
                if s > best:
                    best = s
            out[n, t] = best
    return out


@numba.njit(cache=True)
def keep_rows(best, h, tol):
    """The rows (k, r) of :func:`polygon_keep` from :func:`polygon_best`'s
    ``best`` (k, r) and the offsets ``h`` (k, r)."""
    k, r = best.shape
    keep = np.empty((k, r), dtype=np.bool_)
    for n in range(k):
        for t in range(r):
            keep[n, t] = best[n, t] > h[n, t] - tol
    return keep


@numba.njit(cache=True)
def polygon_keep(G, h, verts, tol):
    """Rows (k, r) of ``G u <= h`` (G (k, r, nu)) that some vertex of the
    agent's input polygon (k, nv, nu) violates by more than ``-tol``: the
    others hold on the whole input set and can never bind."""
    return keep_rows(polygon_best(G, verts), h, tol)


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernels of this module."""
    X2 = np.zeros((1, 2))
    verts = np.array([[[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]])
    violation(np.zeros(1, dtype=np.int64), np.ones((1, 2)), np.ones(1), X2, 1)
    violated(np.zeros(1, dtype=np.int64), np.ones((1, 2)), np.ones(1), X2, 1)
    violators(np.zeros(1, dtype=np.int64), np.ones((1, 2)), np.ones(1), X2, 1, 1e-6, _NO_EXEMPT)
    keep = polygon_keep(np.ones((1, 4, 2)), np.ones((1, 4)), verts, 1e-6)
    keep_rows(polygon_best(np.ones((1, 4, 2)), verts), np.ones((1, 4)), 1e-6)
    _compact(np.ones((1, 4, 2)), np.ones((1, 4)), keep)
