"""The terms of one candidate pair's rows, inlined into
:func:`mjcbf.qp.pair_kernel.group_rows` (numba): dot products summed from the
first term (so the 2-D results are bit-identical to the unrolled x/y form),
the sampled-data braking row, the support of the input polygon, and the bound
that leaves out the sampled row of a far pair without building it.

:mod:`mjcbf.qp.pair_kernel` keys its numba cache on this file too.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_EPS = 1e-12  # = mjcbf.barriers._EPS


@numba.njit(cache=True, inline="always")
def _dot(G, q, V, v, nu):
    s = 0.0
    for c in range(nu):
        s += G[q, c] * V[v, c]
    return s


@numba.njit(cache=True, inline="always")
def _vdot(x, y, dim):
    """``x . y`` of two vectors (dim,), summed from the first term."""
    s = x[0] * y[0]
    for e in range(1, dim):
        s += x[e] * y[e]
    return s


@numba.njit(cache=True, inline="always")
def _bdot(x, B, n, c, dim):
    """``x . B[n, :, c]``, summed from the first term."""
    s = x[0] * B[n, 0, c]
    for e in range(1, dim):
        s += x[e] * B[n, e, c]
    return s


@numba.njit(cache=True, inline="always")
def _adot(x, a, n, dim):
    """``x . a[n]``, summed from the first term."""
    s = x[0] * a[n, 0]
    for e in range(1, dim):
        s += x[e] * a[n, e]
    return s


@numba.njit(cache=True, inline="always")
def _sampled_row(G, b, q, ph, proj, d, r, h, um, g, cc, a, B, n, nu, dim, dt):
    """The sampled-data braking row (:func:`mjcbf.barriers.sampled_brake_row`)
    into ``G[q], b[q]``, with capacity ``um`` and ``cc = share dt``; returns
    ``s*``."""
    rest = d - r - (1.0 - g) * h
    if rest >= 0.0:
        sstar = -um * (math.sqrt(dt * dt + 2.0 * max(rest, 0.0) / um) - dt)
    else:
        sstar = -rest / dt
    for c in range(nu):
        G[q, c] = cc * _bdot(ph, B, n, c, dim)
    b[q] = proj - cc * _adot(ph, a, n, dim) - sstar
    return sstar


@numba.njit(cache=True)
def _vertex_norm(verts, uniform):
    """Largest vertex norm of each agent's input polygon (k,), or of the
    first one's (1,) if ``uniform``: ``max_v g . v <= |g| r_out``."""
    kk = min(1, verts.shape[0]) if uniform else verts.shape[0]
    out = np.zeros(kk)
    for m in range(kk):
        for v in range(verts.shape[1]):
            s = 0.0
            for c in range(verts.shape[2]):
                s += verts[m, v, c] * verts[m, v, c]
            out[m] = max(out[m], math.sqrt(s))
    return out


@numba.njit(cache=True, inline="always")
def _far(ph, proj, d, r, h, um, g, cc, a, B, n, nu, dim, dt, tol, r_out, shifted):
    """Can the sampled row of a pair be left out without building it: is it
    certain, from a bound with margins far above round-off, that the row's
    support test (``max_v G . v > b - tol``) fails? Bounds ``max_v G . v <=
    |G|_1 r_out`` and, with ``rest >= 0``, ``-s* = um (sqrt(dt^2 + 2 rest /
    um) - dt) >= T`` iff ``dt^2 + 2 rest / um >= (dt + T / um)^2``: no square
    root, where most pairs of a large swarm are far apart and never bind.
    ``shifted``: the uneven split moves this row (not decided here)."""
    if shifted or not d > _EPS or not (um > 0.0 and um < math.inf):
        return False
    rest = d - r - (1.0 - g) * h
    if not rest >= 0.0:
        return False
    gl1 = 0.0
    for c in range(nu):
        gl1 += abs(cc * _bdot(ph, B, n, c, dim))
    # b - tol > support <= gl1 r_out holds if -s* >= T:
    T = (gl1 * r_out * (1.0 + 1e-9) + tol - proj + cc * _adot(ph, a, n, dim)
         + 1e-12 * (1.0 + abs(proj) + gl1 * r_out + um * dt))
    if T <= 0.0:
        return True
    y = dt * dt + 2.0 * max(rest, 0.0) / um
    z = dt + T / um
    return y > z * z * (1.0 + 1e-9)


@numba.njit(cache=True)
def _support(G, q, verts, m, nu):
    """``max_v G_q . verts[m, v]``."""
    best = -math.inf
    for v in range(verts.shape[1]):
        s = 0.0
        for c in range(nu):
            s += G[q, c] * verts[m, v, c]
        if s > best:
            best = s
    return best
