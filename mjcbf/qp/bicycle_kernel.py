"""The sampled-data braking rows of kinematic-bicycle groups in one compiled
pass (numba).

:func:`mjcbf.barriers.bicycle.bicycle_brake_row` is the specification (and
``docs/safety.md`` the derivation); this kernel evaluates the same
expressions for every candidate pair of a group (``tests/test_bicycle_barrier.py``
checks the two agree). It takes the pairs and objects exactly as
:func:`mjcbf.qp.pair_kernel.group_rows` does (closest points of boxes and
capsules merged in by :func:`mjcbf.qp.static_kernel.merge`, ``kappa >= 0``
marks them) and returns an owner-sorted hard block: one row ``a <= a_hi``
per pair where it can bind on the input box (``a_hi < u_max``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

_EPS = 1e-12  # = mjcbf.barriers._EPS
H_TOL = 1e-9  # = mjcbf.barriers.bicycle.H_TOL


@numba.njit(cache=True, inline="always")
def _sigma(v, cap, dt):
    return v * v / (2.0 * cap) + 0.5 * dt * v


@numba.njit(cache=True, inline="always")
def _upper_root(cb, beta, v, cap, dt, rhs):
    """:func:`mjcbf.barriers.bicycle._upper_root`."""
    a2 = beta + 2.0 / (cap * dt * dt)
    a1 = (cb - 1.0) + 2.0 * v / (cap * dt)
    C = v * dt - rhs
    disc = a1 * a1 + 4.0 * a2 * C
    if disc < 0.0:
        s_hi = a1 / (2.0 * a2)
    elif a1 >= 0.0:
        s_hi = (a1 + math.sqrt(disc)) / (2.0 * a2)
    else:
        s_hi = 2.0 * C / (math.sqrt(disc) - a1)
    return 2.0 * (s_hi - v * dt) / (dt * dt)


@numba.njit(cache=True)
def bicycle_rows(n_, j_, kappa, idx, P_all, V_all, R, share, cap, brakes, lin, p_i, theta, speed,
                 U_ref, cap_i, u_max, a_top, kmax, alpha_c, dt, tol):
    """Sampled-data braking rows of every candidate pair of a bicycle group.

    Args:
        n_, j_, kappa: Pairs (Q,) as :func:`mjcbf.qp.pair_kernel.group_rows`
            (``kappa`` empty, or ``>= 0`` for a closest point of a box or capsule).
        idx: Global index of each local agent (k,).
        P_all, V_all: Object positions and velocities (M, 2), [m], [m/s].
        R, share, cap: Per object (M,): inflated radius [m], share (2 for a
            controlled agent), braking deceleration [m/s^2] (used where ``brakes``).
        brakes: Per object (<= M,): a controlled car with this barrier, or a
            disc that shares it (:mod:`mjcbf.barriers.mixed`) (objects past
            its end never brake).
        lin: Per object (as ``brakes``): the coefficient of ``dt |v_j|`` in
            its stopping distance (0.5 a car's ``sigma``, 0 a disc's).
        p_i, theta, speed: Agents' reference point (k, 2), heading (k,) [rad],
            speed (k,) >= 0 [m/s]. U_ref: Reference inputs (k, 2).
        cap_i, u_max, a_top, kmax, alpha_c: Per local agent (k,): braking
            deceleration, input bound of ``a``, largest admissible ``a``
            [m/s^2], largest curvature [1/m], gain [1/s].
        dt: Control period [s]. tol: Tolerance of the "can bind" test.

    Returns:
        ``(hmin, G, b, owner, shares, bad, hmin_a)``: the smallest ``h`` over
        pairs but closest points; rows (Qc, 2), (Qc,), their local agents and
        shares (Qc,); agents whose ``u_ref`` violates a row (k,); the
        smallest ``h`` of each agent's pairs (k,).
    """
    Q = n_.shape[0]
    k = idx.shape[0]
    nb = brakes.shape[0]
    have_kappa = kappa.shape[0] == Q and Q > 0
    b = np.empty(Q)
    owner = np.empty(Q, dtype=np.int64)
    shares = np.empty(Q)
    bad = np.zeros(k, dtype=np.bool_)
    hmin = math.inf
    hmin_a = np.full(k, math.inf)
    t = 0
    for q in range(Q):
        n = n_[q]
        j = j_[q]
        i = idx[n]
        px = P_all[j, 0] - p_i[n, 0]
        py = P_all[j, 1] - p_i[n, 1]
        d = math.sqrt(px * px + py * py)
        ds = max(d, _EPS)
        hx, hy = px / ds, py / ds
        vjx, vjy = V_all[j, 0], V_all[j, 1]
        rec = j < nb and brakes[j]
        v = speed[n]
        h = d - (R[j] + R[i]) - _sigma(v, cap_i[n], dt)
        if rec:
            sj = math.sqrt(vjx * vjx + vjy * vjy)
            h -= sj * sj / (2.0 * cap[j]) + lin[j] * dt * sj
        static = have_kappa and kappa[q] >= 0.0
        if h < hmin and not static:
            hmin = h
        if h < hmin_a[n]:
            hmin_a[n] = h
        if not d > _EPS:
            continue
        g = min(1.0, alpha_c[n] * dt)
        if rec:
            rhs = -0.5 * g * h
        else:
            rhs = -g * h - dt * (hx * vjx + hy * vjy)
        ct, st = math.cos(theta[n]), math.sin(theta[n])
        c = -(hx * ct + hy * st)
        c_perp = abs(-hx * st + hy * ct)
        km = kmax[n]
        s_max = max(v * dt + 0.5 * a_top[n] * dt * dt, 0.0)
        beta = c_perp * km / 2.0 + (c if c > 0.0 else 0.0) * km * km * s_max / 6.0
        a_hi = max(_upper_root(c, beta, v, cap_i[n], dt, rhs),
                   _upper_root(-1.0, 0.0, v, cap_i[n], dt, rhs))
        if h >= -H_TOL and (rec or (vjx == 0.0 and vjy == 0.0)):
            a_hi = max(a_hi, -min(cap_i[n], v / dt))  # the brake (barriers.bicycle.H_TOL)
        if not u_max[n] > a_hi - tol:
            continue  # holds on the whole input box
        b[t] = a_hi
        owner[t] = n
        shares[t] = share[j]
        if U_ref[n, 1] > a_hi:
            bad[n] = True
        t += 1
    G = np.zeros((t, 2))
    for r in range(t):
        G[r, 1] = 1.0
    return hmin, G, b[:t].copy(), owner[:t].copy(), shares[:t].copy(), bad, hmin_a


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernel with the controller's types."""
    one_i = np.zeros(1, dtype=np.int64)
    P = np.array([[0.0, 0.0], [3.0, 0.0]])
    one, two = np.ones(1), np.ones(2)
    bicycle_rows(one_i, one_i + 1, one.copy(), one_i.copy(), P, P.copy(), two, two.copy(),
                 two.copy(), np.ones(2, dtype=np.bool_), np.full(2, 0.5), np.zeros((1, 2)), one.copy(),
                 one.copy(), np.zeros((1, 2)), one.copy(), one.copy(), one.copy(), one.copy(),
                 one.copy(), 0.05, 1e-6)
