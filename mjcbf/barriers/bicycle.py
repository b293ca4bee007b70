"""The sampled-data braking barrier of the kinematic bicycle (cars with
``params.barrier = "sampled"``): specification, numpy, vectorised.

One control step holds ``u = (tan phi, a)`` for ``dt``. With the speed rows
``0 <= v + a dt <= v_max`` the car's speed stays >= 0 during the step, it
travels an arc of length ``s = v dt + a dt^2 / 2 >= 0`` with constant
curvature ``k = tan(phi) / L``, ``|k| <= kappa = steer_max / L``, and its
brake is ``a_b = -min(A, v / dt)`` (``A`` its braking deceleration).

* :func:`sigma` ``= v^2 / (2 A) + v dt / 2`` bounds the path length of the
  discrete brake (``docs/safety.md``) and is convex in ``v``.
* The barrier of a pair is ``h = d - delta - sigma(v_i) - [j brakes] sigma(v_j)``.
* :func:`arc_bound`: a lower bound of ``n . dp`` over every arc of length
  ``s``, worst case over the steering, concave in ``s``.
* :func:`bicycle_brake_row`: ``h(t + dt) >= (1 - gamma) h(t)`` as one
  linear row ``a <= a_hi`` in ``u``; the brake always satisfies it when
  ``h >= 0`` (and ``j`` brakes too or is at rest).

Conventions as :mod:`mjcbf.barriers`: ``p = p_j - p_i`` (..., 2) in [m],
``p_hat = p / |p|``; everything broadcasts over leading axes ``...``. The
compiled runtime rows are :mod:`mjcbf.qp.bicycle_kernel`.
"""

from __future__ import annotations

import numpy as np

_EPS = 1e-12  # = mjcbf.barriers._EPS
H_TOL = 1e-9
"""Barrier values in ``[-H_TOL, 0)`` [m] (solver round-off on a row that is
active at ``h = 0``) still admit the brake: there the row is at least
``a <= a_b`` (for ``j`` that brakes or is at rest the brake keeps
``h(t + dt) >= h(t)``, so ``h >= -H_TOL`` is invariant)."""


def sigma(v: np.ndarray | float, cap: np.ndarray | float, dt: float) -> np.ndarray:
    """Discrete stopping distance ``v^2 / (2 A) + v dt / 2`` (...), in [m].

    Args:
        v: Speed (...) >= 0, in [m/s].
        cap: Braking deceleration ``A`` (...), in [m/s^2].
        dt: Control period, in [s].
    """
    v = np.asarray(v, dtype=float)
    return v * v / (2.0 * np.asarray(cap, dtype=float)) + 0.5 * dt * v


def brake(v: np.ndarray | float, cap: np.ndarray | float, dt: float) -> np.ndarray:
    """The brake ``a_b = -min(A, v / dt)`` (...), in [m/s^2]: the smallest
    acceleration the input box and the speed row ``v + a dt >= 0`` admit."""
    return -np.minimum(np.asarray(cap, dtype=float), np.asarray(v, dtype=float) / dt)


def arc_bound(c: np.ndarray, c_perp: np.ndarray, s: np.ndarray, kappa: np.ndarray | float,
              s_max: np.ndarray | float | None = None) -> np.ndarray:
    """Lower bound of ``n . dp`` over every arc of length ``s`` (...) >= 0
    with constant curvature ``|k| <= kappa`` (...), in [m].

    With the heading ``e``, its left normal ``e_perp``, ``c = n . e`` and
    ``c_perp = |n . e_perp|``, the arc is ``dp = int_0^s (cos(k l) e +
    sin(k l) e_perp) dl``; ``cos x >= 1 - x^2 / 2`` (for ``c > 0``),
    ``cos x <= 1`` (for ``c <= 0``) and ``|sin x| <= |x|`` give

        n . dp >= c s - c_perp kappa s^2 / 2 - [c > 0] c kappa^2 s^3 / 6,

    and always ``n . dp >= -|dp| >= -s`` (a chord is no longer than its
    arc). Returns the larger of the two. With ``s_max`` (an upper bound of
    ``s``) the cubic term is replaced by ``s_max s^2`` (smaller for
    ``s <= s_max``): the bound is then a concave quadratic in ``s``, as the
    row needs.
    """
    c = np.asarray(c, dtype=float)
    s = np.asarray(s, dtype=float)
    kappa = np.asarray(kappa, dtype=float)
    cube = s * s * s if s_max is None else np.asarray(s_max, dtype=float) * s * s
    curv = (c * s - np.asarray(c_perp, dtype=float) * kappa * s * s / 2.0
            - np.where(c > 0.0, c, 0.0) * kappa * kappa * cube / 6.0)
    return np.maximum(curv, -s)


def _upper_root(cb, beta, v, cap, dt, rhs):
    """Largest ``a`` with ``cb s - beta s^2 - [sigma(v + a dt) - sigma(v)] >= rhs``,
    ``s = v dt + a dt^2 / 2`` (the left side decreases in ``a`` for ``v + a dt >= 0``)."""
    # In s: v + a dt = 2 s / dt - v, and the left side is -a2 s^2 + a1 s + v dt.
    a2 = beta + 2.0 / (cap * dt * dt)
    a1 = (cb - 1.0) + 2.0 * v / (cap * dt)
    C = v * dt - rhs
    disc = a1 * a1 + 4.0 * a2 * C
    root = np.sqrt(np.maximum(disc, 0.0))
    den = np.where(a1 < 0.0, root - a1, 1.0)
    s_hi = np.where(a1 >= 0.0, (a1 + root) / (2.0 * a2), 2.0 * C / np.where(den > 0, den, 1.0))
    # No root: the vertex (the input that comes closest; the row is infeasible).
    s_hi = np.where(disc < 0.0, a1 / (2.0 * a2), s_hi)
    return 2.0 * (s_hi - v * dt) / (dt * dt)


def bicycle_brake_row(p: np.ndarray, theta: np.ndarray, v: np.ndarray, v_j: np.ndarray,
                      delta: np.ndarray | float, cap: np.ndarray | float,
                      cap_j: np.ndarray | float, a_top: np.ndarray | float,
                      kappa: np.ndarray | float, alpha: np.ndarray | float, dt: float,
                      brakes: np.ndarray | bool, lin_j: np.ndarray | float = 0.5
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sampled-data braking row of a kinematic bicycle ``i`` against an object ``j``.

    ``h = d - delta - sigma(v) - [brakes] sigma(|v_j|)``. Over one held
    step, ``d`` is convex in the positions, so ``d(t + dt) >= d + n . dp_i -
    n . dp_j`` with ``n = -p_hat`` (exact for a disc; for a box or capsule
    ``p`` is the vector to its closest point and ``n`` the unit normal
    there). Agent ``i`` takes ``bound(s) - [sigma(v + a dt) - sigma(v)] >=
    rhs`` with :func:`arc_bound` and

    * ``rhs = -(gamma / 2) h`` if ``j`` brakes too (a controlled car with
      this barrier: its row is the mirror, the two add up to the pair's
      ``h(t + dt) >= (1 - gamma) h``);
    * ``rhs = -gamma h - dt p_hat . v_j`` otherwise (``j`` at constant
      velocity, ``dp_j = v_j dt``: obstacles, passive agents, other vehicles),

    ``gamma = min(1, alpha dt)``. The left side is concave and
    non-increasing in ``a`` (its slope is ``dt^2 / 2 (bound' - 1) - dt v+ / A
    <= 0``), so each bound gives ``a <= a_hi``; the row takes the larger of
    the two bounds' roots (either bound alone is valid). The brake satisfies
    it whenever ``h >= 0`` and ``rhs <= 0``: with the chord bound the left
    side at the brake is ``A dt^2 / 2`` (``v >= A dt``) or ``v^2 / (2 A)``.
    Where ``j`` brakes or is at rest and ``h >= -H_TOL`` the row is never
    below the brake (:data:`H_TOL`). Steering is free (worst case).

    Args:
        p: ``p_j - p_i`` (..., 2), in [m] (to the closest point of a box or capsule).
        theta: Heading of ``i`` (...), in [rad].
        v: Speed of ``i`` (...) >= 0, in [m/s].
        v_j: Velocity of ``j`` (..., 2), in [m/s].
        delta: Safety distance (...), in [m].
        cap, cap_j: Braking decelerations ``A`` of ``i`` and ``j`` (...), in [m/s^2].
        a_top: Largest admissible ``a`` of ``i`` (...), in [m/s^2]
            (``min(u_max, (v_max - v) / dt)``): sets ``s_max``.
        kappa: Largest curvature ``steer_max / L`` of ``i`` (...), in [1/m].
        alpha: Gain (...), in [1/s]. dt: Control period, in [s].
        brakes: ``j`` is a controlled car with this barrier, or a disc that
            shares it (:mod:`mjcbf.barriers.mixed`) (...).
        lin_j: Coefficient of ``dt |v_j|`` in ``j``'s stopping distance
            (...): 0.5 a car's :func:`sigma`, 0 a disc's
            (:func:`mjcbf.barriers.mixed.sigma_disc`).

    Returns:
        ``(h, G, b)``: ``h`` (...) in [m]; the row ``G u <= b``, ``G = (0, 1)``
        (..., 2) and ``b = a_hi`` (...) in [m/s^2].
    """
    p = np.asarray(p, dtype=float)
    v = np.asarray(v, dtype=float)
    v_j = np.asarray(v_j, dtype=float)
    theta = np.asarray(theta, dtype=float)
    cap = np.asarray(cap, dtype=float)
    rec = np.asarray(brakes, dtype=bool)
    d = np.sqrt(np.einsum("...i,...i->...", p, p))
    p_hat = p / np.maximum(d, _EPS)[..., None]
    speed_j = np.sqrt(np.einsum("...i,...i->...", v_j, v_j))
    cap_j = np.asarray(cap_j, dtype=float)
    sig_j = speed_j * speed_j / (2.0 * cap_j) + np.asarray(lin_j, dtype=float) * dt * speed_j
    h = d - delta - sigma(v, cap, dt) - np.where(rec, sig_j, 0.0)
    gamma = np.minimum(1.0, np.asarray(alpha, dtype=float) * dt)
    rhs = np.where(rec, -0.5 * gamma * h,
                   -gamma * h - dt * np.einsum("...i,...i->...", p_hat, v_j))
    ct, st = np.cos(theta), np.sin(theta)
    c = -(p_hat[..., 0] * ct + p_hat[..., 1] * st)
    c_perp = np.abs(-p_hat[..., 0] * st + p_hat[..., 1] * ct)
    kappa = np.asarray(kappa, dtype=float)
    s_max = np.maximum(v * dt + 0.5 * np.asarray(a_top, dtype=float) * dt * dt, 0.0)
    beta = c_perp * kappa / 2.0 + np.where(c > 0.0, c, 0.0) * kappa * kappa * s_max / 6.0
    a_hi = np.maximum(_upper_root(c, beta, v, cap, dt, rhs),
                      _upper_root(-1.0, 0.0, v, cap, dt, rhs))
    still = rec | np.all(v_j == 0.0, axis=-1)
    a_hi = np.where((h >= -H_TOL) & still, np.maximum(a_hi, brake(v, cap, dt)), a_hi)
    G = np.zeros(np.shape(a_hi) + (2,))
    G[..., 1] = 1.0
    return h, G, a_hi


def bicycle_brake_radius(delta: float, speed: float, accel: float, capacity: float,
                         gamma: float, dt: float) -> float:
    """Centre distance beyond which no bicycle row can bind, in [m].

    For ``a <= accel`` the left side of the row is at least ``-W``,
    ``W = s_max + sigma(x + accel dt) - sigma(x)`` (chord bound,
    ``s_max = x dt + accel dt^2 / 2``), and ``h >= d - delta - 2 sigma(x)``
    for speeds ``<= x``; the row then holds for every such input once
    ``gamma h >= max(2 W, W + x dt)`` (reciprocal half; ``j`` at constant
    velocity ``<= x``).

    Args:
        delta: Largest sum of inflated radii, in [m].
        speed: Bound ``x`` on every object's speed, in [m/s].
        accel: Largest ``u_max`` of the agents, in [m/s^2].
        capacity: Smallest braking deceleration, in [m/s^2].
        gamma: Smallest ``min(1, alpha_c dt)``. dt: Control period, in [s].
    """
    x = float(speed)
    sg = float(sigma(x, capacity, dt))
    W = x * dt + 0.5 * accel * dt * dt + float(sigma(x + accel * dt, capacity, dt)) - sg
    return delta + 2.0 * sg + max(2.0 * W, W + x * dt) / gamma
