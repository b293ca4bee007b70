"""The disc's rows of the barrier a double-integrator disc and a
kinematic-bicycle car share, in one compiled pass (numba).

:mod:`mjcbf.barriers.mixed` is the specification (the barrier, the disc's
bracket and why its linear under-estimate is a valid row); the car's side is
its own bicycle row (:mod:`mjcbf.qp.bicycle_kernel`, the disc counted as an
object that brakes). ``tests/test_mixed_barrier.py`` checks the rows against
the specification.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_EPS = 1e-12  # = mjcbf.barriers._EPS


@numba.njit(cache=True, inline="always")
def _sigma(v, cap, dt):
    return v * v / (2.0 * cap) + 0.5 * dt * v


@numba.njit(cache=True)
def disc_row(px, py, vx, vy, ax, ay, B, n, rho2, speed_c, r, cap, cap_c, g, dt):
    """The disc's row of one disc-car pair (:mod:`mjcbf.barriers.mixed`).

    Args:
        px, py: ``p_c - p_d``, car minus disc, [m]. vx, vy: Disc velocity [m/s].
        ax, ay, B, n: Disc drift and input map ``B[n]`` (2, 2).
        rho2: ``max |B u|^2`` over the disc's input polygon, [m^2/s^4].
        speed_c: Car speed [m/s]. r: Sum of inflated radii [m].
        cap, cap_c: Braking decelerations of the disc and the car [m/s^2].
        g: ``min(1, alpha_c dt)``. dt: Control period [s].

    Returns:
        ``(h, Gx, Gy, b)``: the pair's barrier [m] and the row
        ``Gx ux + Gy uy <= b`` (``Gx = Gy = 0``, ``b = 0`` if the centres coincide).
    """
    d = math.sqrt(px * px + py * py)
    sig0 = (vx * vx + vy * vy) / (2.0 * cap)
    h = d - r - _sigma(speed_c, cap_c, dt) - sig0
    if not d > _EPS:
        return h, 0.0, 0.0, 0.0
    nx, ny = -px / d, -py / d
    wx, wy = vx + dt * ax, vy + dt * ay
    # L(u) = dt n . v+ - (|w|^2 + 2 dt w . Bu + dt^2 rho2) / (2 cap) + sig0: the
    # bracket with |Bu|^2 replaced by its maximum rho2 over the polygon.
    cx = dt * dt * nx - dt * wx / cap
    cy = dt * dt * ny - dt * wy / cap
    gx = cx * B[n, 0, 0] + cy * B[n, 1, 0]
    gy = cx * B[n, 0, 1] + cy * B[n, 1, 1]
    c0 = dt * (nx * wx + ny * wy) - (wx * wx + wy * wy + dt * dt * rho2) / (2.0 * cap) + sig0
    # L(u) >= -(g / 2) h  <=>  -g . u <= c0 + (g / 2) h
    return h, -gx, -gy, c0 + 0.5 * g * h


@numba.njit(cache=True)
def mixed_rows(n_, j_, idx, P_all, V_all, R, share, cap, p_i, v_i, a, B, verts, uniform, U_ref,
               alpha_c, dt, tol):
    """The disc rows of every candidate pair whose object has share 0 (a
    car that keeps the shared barrier,
    :func:`mjcbf.controllers.cbfvo.barrier.split_by_group`).

    Args:
        n_, j_: Pairs (Q,): local agent (sorted) and object index.
        idx: Global index of each local agent (k,).
        P_all, V_all: Object positions and velocities (M, 2), [m], [m/s].
        R, share, cap: Per object (M,): inflated radius [m], share (0 marks
            the cars), braking deceleration [m/s^2] (a car's ``u_max``).
        p_i, v_i, a: Discs' positions, velocities, drifts (k, 2); ``B`` (k, 2, 2).
        verts: Input polygons (k, K, 2); ``uniform``: every disc has ``verts[0]``.
        U_ref: Reference inputs (k, 2). alpha_c: Gains (k,), [1/s]. dt: [s].
        tol: Tolerance of the "can bind" test (as the pair kernel's).

    Returns:
        ``(hmin, G, b, owner, obj, bad, hmin_a)``: the smallest barrier of
        these pairs; the rows that can bind on the polygon (Qm, 2), (Qm,),
        their local agents and objects (Qm,), owner-sorted; agents whose
        ``u_ref`` violates one (k,); each agent's smallest barrier of these
        pairs (k,).
    """
    Q = n_.shape[0]
    k = idx.shape[0]
    K = verts.shape[1]
    G = np.empty((Q, 2))
    b = np.empty(Q)
    owner = np.empty(Q, dtype=np.int64)
    obj = np.empty(Q, dtype=np.int64)
    bad = np.zeros(k, dtype=np.bool_)
    hmin = math.inf
    hmin_a = np.full(k, math.inf)
    # max |B u|^2 over each disc's polygon (a vertex's), once per disc
    rho2 = np.zeros(k)
    for n in range(k):
        m = 0 if uniform else n
        for e in range(K):
            bx = B[n, 0, 0] * verts[m, e, 0] + B[n, 0, 1] * verts[m, e, 1]
            by = B[n, 1, 0] * verts[m, e, 0] + B[n, 1, 1] * verts[m, e, 1]
            rho2[n] = max(rho2[n], bx * bx + by * by)
    t = 0
    for q in range(Q):
        j = j_[q]
        if share[j] != 0.0:
            continue
        n = n_[q]
        i = idx[n]
        m = 0 if uniform else n
        h, gx, gy, bq = disc_row(
            P_all[j, 0] - p_i[n, 0], P_all[j, 1] - p_i[n, 1], v_i[n, 0], v_i[n, 1], a[n, 0],
            a[n, 1], B, n, rho2[n], math.sqrt(V_all[j, 0] ** 2 + V_all[j, 1] ** 2), R[i] + R[j],
            cap[i], cap[j], min(1.0, alpha_c[n] * dt), dt)
        hmin = min(hmin, h)
        hmin_a[n] = min(hmin_a[n], h)
        best = -math.inf
        for e in range(K):
            best = max(best, gx * verts[m, e, 0] + gy * verts[m, e, 1])
        if not best > bq - tol:
            continue   # (holds on the whole polygon)
        G[t, 0], G[t, 1], b[t] = gx, gy, bq
        owner[t], obj[t] = n, j
        if gx * U_ref[n, 0] + gy * U_ref[n, 1] > bq:
            bad[n] = True
        t += 1
    return hmin, G[:t].copy(), b[:t].copy(), owner[:t].copy(), obj[:t].copy(), bad, hmin_a


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernel with the controller's types."""
    one_i = np.zeros(1, dtype=np.int64)
    P = np.array([[0.0, 0.0], [3.0, 0.0]])
    two = np.ones(2)
    verts = np.array([[[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]]])
    mixed_rows(one_i, one_i + 1, one_i.copy(), P, P.copy(), two, np.zeros(2), two.copy(),
               np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 2)), np.eye(2)[None].copy(),
               verts, True, np.zeros((1, 2)), np.ones(1), 0.05, 1e-6)
