"""Barrier functions of CBF-VO and the linear rows they give, as pure functions.

Conventions (all functions broadcast over leading axes ``...``):

* ``p = p_j - p_i`` (..., d) relative position and ``v = v_j - v_i`` (..., d)
  relative velocity of object ``j`` seen from agent ``i``, in [m] and [m/s],
  in any dimension ``d`` (2: discs in the plane, 3: spheres); ``r`` (...) the
  sum of the (inflated) radii, in [m]. Every function here is written for
  any ``d`` except where it says otherwise.
* **Derivative convention**: time derivatives are taken along the *relative*
  state with ``j`` at constant velocity, so ``dp/dt = v`` and
  ``dv/dt = -(a_i + B_i u_i)`` where ``dv_i/dt = a_i + B_i u_i`` is agent i's
  reference-point dynamics. The authors' MATLAB code differentiates with
  respect to agent i's state only (it drops ``dp_j/dt = v_j``); the relative
  form is the consistent one (reference notes, section 3).
* Each barrier returns ``h`` and its gradients ``dh/dp``, ``dh/dv``; a row
  ``dh/dt + alpha h >= -slack`` then reads
  ``(dh/dv . B_i) u_i - slack <= dh/dp . v - dh/dv . a_i + alpha h``
  (:func:`cbf_row`).
"""

from __future__ import annotations

import numpy as np

from .bicycle import bicycle_brake_row
from .capacity import brake_capacity, polytope_capacity
from .stopping import stopping_row

__all__ = ["bicycle_brake_row", "brake_capacity", "cbf_row", "guard_row", "h_brake", "h_dot",
           "h_vo",
           "polytope_capacity", "sampled_brake_radius", "sampled_brake_row", "stopping_row",
           "time_to_collision"]

_EPS = 1e-12


def time_to_collision(p: np.ndarray, v: np.ndarray, r: np.ndarray | float,
                      t_overlap: float = 1e-3) -> np.ndarray:
    """Smallest positive ``t`` with ``|p + t v| = r`` (constant velocities).

    Args:
        p: Relative position (..., d), in [m].
        v: Relative velocity (..., d), in [m/s].
        r: Sum of radii (...), in [m].
        t_overlap: Value returned where the discs already overlap
            (``|p| <= r``), in [s].

    Returns:
        Time to collision (...), in [s]; ``inf`` where no collision is
        predicted (zero relative velocity, moving apart, or passing by).
    """
    p = np.asarray(p, dtype=float)
    v = np.asarray(v, dtype=float)
    r = np.asarray(r, dtype=float)
    a = np.einsum("...i,...i->...", v, v)
    b = 2.0 * np.einsum("...i,...i->...", p, v)
    c = np.einsum("...i,...i->...", p, p) - r * r
    disc = b * b - 4.0 * a * c
    ok = (a > _EPS) & (disc >= 0.0) & (b < 0.0)
    safe_a = np.where(ok, a, 1.0)
    root = (-b - np.sqrt(np.where(ok, disc, 0.0))) / (2.0 * safe_a)
    t = np.where(ok & (root > 0.0), root, np.inf)
    return np.where(c <= 0.0, t_overlap, t)


def h_vo(p: np.ndarray, v: np.ndarray, r: np.ndarray | float
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Velocity-obstacle barrier ``h_vo = p.v + |p| |v| cos(gamma)``.

    With ``cos(gamma) = s / |p|`` and ``s = sqrt(|p|^2 - r^2)`` this is
    ``h_vo = p.v + |v| s``; ``h_vo >= 0`` iff the relative velocity is outside
    the collision cone.

    Returns:
        ``(h, dh_dp, dh_dv, valid)``: ``h`` (...), gradients (..., d), and
        ``valid`` (...) false where the barrier is undefined (discs overlap,
        ``|p| <= r``) or its ``v``-gradient is (``v = 0``; there ``v_hat := 0``).
        ``dh/dp = v + |v| p / s`` and ``dh/dv = p + s v_hat``.
    """
    p = np.asarray(p, dtype=float)
    v = np.asarray(v, dtype=float)
    r = np.asarray(r, dtype=float)
    d2 = np.einsum("...i,...i->...", p, p)
    s2 = d2 - r * r
    speed = np.sqrt(np.einsum("...i,...i->...", v, v))
    valid = (s2 > _EPS) & (speed > _EPS)
    s = np.sqrt(np.maximum(s2, _EPS))
    v_hat = v / np.where(speed > _EPS, speed, 1.0)[..., None]
    v_hat = np.where((speed > _EPS)[..., None], v_hat, 0.0)
    h = np.einsum("...i,...i->...", p, v) + speed * s
    dh_dp = v + (speed / s)[..., None] * p
    dh_dv = p + s[..., None] * v_hat
    return h, dh_dp, dh_dv, valid


def h_brake(p: np.ndarray, v: np.ndarray, delta: np.ndarray | float, u_max: np.ndarray | float,
            kappa: np.ndarray | float | None = None
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Braking-distance CBF ``h_c = d - delta - nu^2 / (2 u_max)``.

    ``d = |p|`` is the centre distance, ``nu = min(0, v . p_hat)`` the
    approach speed; ``h_c >= 0`` means agent i can still stop the approach at
    deceleration ``u_max`` before the distance falls to ``delta``.

    Args:
        p: Relative position (..., d), in [m].
        v: Relative velocity (..., d), in [m/s].
        delta: Safety distance (...), in [m]: the sum of inflated radii.
        u_max: Braking deceleration (...), in [m/s^2].
        kappa: How fast ``p_hat`` turns as ``p`` moves sideways, in [1/m]:
            ``1 / |p|`` (the default) for a disc; for a convex obstacle with
            boundary curvature radius ``rho`` at the closest point it is
            ``1 / (|p| + rho)`` (see :mod:`mjcbf.obstacles`).

    Returns:
        ``(h, dh_dp, dh_dv, approaching)``; ``approaching`` (...) is
        ``v . p_hat < 0``. Where not approaching, ``nu = 0`` and
        ``dh/dv = 0`` (the row does not depend on the input).
    """
    p = np.asarray(p, dtype=float)
    v = np.asarray(v, dtype=float)
    d = np.sqrt(np.einsum("...i,...i->...", p, p))
    d_safe = np.maximum(d, _EPS)
    p_hat = p / d_safe[..., None]
    proj = np.einsum("...i,...i->...", v, p_hat)
    approaching = proj < 0.0
    nu = np.minimum(proj, 0.0)
    u_max = np.asarray(u_max, dtype=float)
    h = d - delta - nu * nu / (2.0 * u_max)
    k = (nu / u_max)[..., None]
    if kappa is None:  # disc: p_hat turns at 1/|p|
        dnu_dp = (v - proj[..., None] * p_hat) / d_safe[..., None]
    else:
        dnu_dp = (v - proj[..., None] * p_hat) * np.asarray(kappa, dtype=float)[..., None]
    dh_dp = p_hat - k * dnu_dp
    dh_dv = -k * p_hat
    return h, dh_dp, dh_dv, approaching


def cbf_row(h: np.ndarray, dh_dp: np.ndarray, dh_dv: np.ndarray, v: np.ndarray,
            a_i: np.ndarray, B_i: np.ndarray, alpha: float | np.ndarray
            ) -> tuple[np.ndarray, np.ndarray]:
    """Linear row ``G u_i <= b`` of ``dh/dt + alpha h >= 0``.

    Args:
        h, dh_dp, dh_dv, v: Barrier value (...), gradients (..., d) and
            relative velocity (..., d).
        a_i: Drift of agent i's reference-point acceleration (..., d).
        B_i: Input map of agent i's reference-point acceleration (..., d, nu).
        alpha: Linear class-K gain, in [1/s].

    Returns:
        ``G`` (..., nu) and ``b`` (...). The row is satisfied iff
        ``dh/dt + alpha h >= 0`` with ``dv/dt = -(a_i + B_i u_i)``.
    """
    G = np.einsum("...i,...ij->...j", dh_dv, B_i)
    b = (np.einsum("...i,...i->...", dh_dp, v) - np.einsum("...i,...i->...", dh_dv, a_i)
         + alpha * h)
    return G, b


def h_dot(dh_dp: np.ndarray, dh_dv: np.ndarray, v: np.ndarray, a_i: np.ndarray,
          B_i: np.ndarray, u_i: np.ndarray) -> np.ndarray:
    """``dh/dt`` along the relative dynamics for input ``u_i`` (...,nu)."""
    vdot = -(a_i + np.einsum("...ij,...j->...i", B_i, u_i))
    return np.einsum("...i,...i->...", dh_dp, v) + np.einsum("...i,...i->...", dh_dv, vdot)


def guard_row(p: np.ndarray, v: np.ndarray, a_i: np.ndarray, B_i: np.ndarray,
              delta_g: np.ndarray | float, share: np.ndarray | float, dt: float
              ) -> tuple[np.ndarray, np.ndarray]:
    """Discrete-time guard row ``G u_i <= b`` of a pair (the controller's
    addition to the paper, ``params.discrete_guard``).

    Over one zero-order-hold step of semi-implicit Euler (MuJoCo's
    ``Euler``), agent i's velocity becomes ``v_i + dt (a_i + B_i u_i)``, so the
    relative velocity becomes ``v - dt (a_i + B_i u_i)`` and the centre
    distance along ``p_hat`` after the step is
    ``|p| + dt p_hat . v - dt^2 p_hat . (a_i + B_i u_i)``. The row keeps it at
    least ``delta_g``, with agent i responsible for the fraction ``1 / share``
    of the approach (``share = 2`` for a controlled neighbour, which has the
    mirrored row; 1 for passive agents and obstacles)::

        share dt^2 p_hat . B_i u_i <= |p| + dt p_hat . v - delta_g - share dt^2 p_hat . a_i

    Args:
        p: Relative position ``p_j - p_i`` (..., d), in [m].
        v: Relative velocity ``v_j - v_i`` (..., d), in [m/s].
        a_i: Drift of agent i's reference-point acceleration (..., d), [m/s^2].
        B_i: Its input map (..., d, nu).
        delta_g: Distance the next step must keep (...), in [m]
            (true sum of radii + ``guard_fraction`` of the inflation margin).
        share: ``c`` above (...).
        dt: Control period, in [s].

    Returns:
        ``G`` (..., nu) and ``b`` (...).
    """
    p = np.asarray(p, dtype=float)
    d = np.sqrt(np.einsum("...i,...i->...", p, p))
    p_hat = p / np.maximum(d, _EPS)[..., None]
    c = np.asarray(share, dtype=float) * dt * dt
    G = c[..., None] * np.einsum("...i,...ij->...j", p_hat, B_i)
    b = (d + dt * np.einsum("...i,...i->...", p_hat, v) - delta_g
         - c * np.einsum("...i,...i->...", p_hat, a_i))
    return G, b


def sampled_brake_row(p: np.ndarray, v: np.ndarray, a_i: np.ndarray, B_i: np.ndarray,
                      delta: np.ndarray | float, capacity: np.ndarray | float,
                      alpha: np.ndarray | float, dt: float, share: np.ndarray | float = 1.0,
                      shift: np.ndarray | float = 0.0
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sampled-data braking row: ``h_c(t + dt) >= (1 - gamma) h_c(t)`` for
    one zero-order-hold step, as one linear row ``G u_i <= b``.

    ``h_c = d - delta - nu^2 / (2 a)`` with the capacity ``a`` of
    :func:`brake_capacity` and ``gamma = min(1, alpha dt)``. Over one
    semi-implicit Euler step (MuJoCo's ``Euler``: ``v+ = v + dt vdot``,
    ``p+ = p + dt v+``) with ``j`` at constant velocity, let
    ``s = p_hat . v+`` be the radial relative velocity after the step along
    the *current* ``p_hat``. Then ``|p+| >= p_hat . p+ = d + dt s`` and the
    new approach speed is no faster than ``min(0, s)`` (the turn of ``p_hat``
    only slows it), so

        h_c(t + dt) >= phi(s) = d + dt s - delta - min(0, s)^2 / (2 a),

    exactly, for every input (``docs/safety.md`` derives it). ``phi`` is
    increasing, so ``phi(s) >= (1 - gamma) h_c`` is the half-plane
    ``s >= s*`` in ``u``, with ``s* = phi^-1((1 - gamma) h_c)``. For two
    controlled agents (``share = 2``) each takes the row with
    ``s_i = p_hat . (v - 2 dt vdot_i)``; the pair's true ``s`` is the mean of
    the two, so both rows together give the pair's condition. Braking at
    ``a`` along ``-p_hat`` satisfies the row whenever ``h_c >= 0``: a pair
    that starts safe always has an admissible input (until several objects'
    rows conflict).

    **Uneven split** (``shift``, two controlled agents only): the pair's
    condition is ``s_i + s_j >= 2 s*``; agent ``i`` may take
    ``s_i >= s* - shift R`` if ``j`` takes ``s_j >= s* + shift R``, with the
    room ``R = max(0, proj + 2 dt a - s*)`` (how far braking at ``a`` exceeds
    ``s*``). For ``shift`` in [-1, 1] braking still satisfies each row alone
    (for zero drift, as every vehicle with this row has), and two agents
    whose shifts are opposite (``shift_ij = -shift_ji``, computed alike by
    both from the shared state) still meet the pair's condition together.

    Args:
        p: Relative position ``p_j - p_i`` (..., d), in [m].
        v: Relative velocity ``v_j - v_i`` (..., d), in [m/s].
        a_i: Drift of agent i's reference-point acceleration (..., d), [m/s^2].
        B_i: Its input map (..., d, nu).
        delta: Safety distance (...), in [m]: the sum of inflated radii.
        capacity: Braking capacity ``a`` (...), in [m/s^2].
        alpha: Braking gain (...), in [1/s]; ``gamma = min(1, alpha dt)``.
        dt: Control period = the zero-order-hold step, in [s].
        share: 2 for a controlled neighbour (reciprocal halves), 1 for a
            passive agent or an obstacle.
        shift: Uneven split (...), in [-1, 1], used where ``share == 2``:
            positive relieves agent ``i`` (see above).

    Returns:
        ``(h, G, b)``: ``h_c`` (...), and the row ``G`` (..., nu), ``b`` (...).
    """
    p = np.asarray(p, dtype=float)
    v = np.asarray(v, dtype=float)
    d = np.sqrt(np.einsum("...i,...i->...", p, p))
    p_hat = p / np.maximum(d, _EPS)[..., None]
    cap = np.asarray(capacity, dtype=float)
    proj = np.einsum("...i,...i->...", v, p_hat)
    nu = np.minimum(proj, 0.0)
    h = d - delta - nu * nu / (2.0 * cap)
    gamma = np.minimum(1.0, np.asarray(alpha, dtype=float) * dt)
    s_star = _s_star(d - delta - (1.0 - gamma) * h, cap, dt)
    c = np.asarray(share, dtype=float) * dt
    G = c[..., None] * np.einsum("...i,...ij->...j", p_hat, B_i)
    b = proj - c * np.einsum("...i,...i->...", p_hat, a_i) - s_star
    shift = np.where(np.asarray(share) == 2.0, np.asarray(shift, dtype=float), 0.0)
    if np.any(shift != 0.0):
        room = proj + c * cap - s_star
        b = b + np.where((shift != 0.0) & (room > 0.0), shift * room, 0.0)
    return h, G, b


def _s_star(rest: np.ndarray, cap: np.ndarray, dt: float) -> np.ndarray:
    """Smallest ``s`` with ``dt s - min(0, s)^2 / (2 cap) >= -rest``."""
    rest = np.asarray(rest, dtype=float)
    neg = -cap * (np.sqrt(dt * dt + 2.0 * np.maximum(rest, 0.0) / cap) - dt)
    return np.where(rest >= 0.0, neg, -rest / dt)


def sampled_brake_radius(delta: float, speed: float, accel: float, capacity: float,
                         gamma: float, dt: float, share: float = 2.0) -> float:
    """Centre distance beyond which no sampled braking row can bind, in [m].

    The row fails only if ``s_i < s*``; with approach speed ``x <= speed``,
    ``s_i >= -x - share dt accel`` and
    ``d - delta - (1 - gamma) h_c = gamma (d - delta) + (1 - gamma) x^2 / (2 a)``,
    so the row holds for every input once
    ``d - delta >= ((x + e)^2 - (1 - gamma) x^2) / (2 gamma a) + dt (x + e) / gamma``
    with ``e = share dt accel``; the bound grows with ``x`` and is taken at
    ``x = speed``.

    Args:
        delta: Largest sum of inflated radii, in [m].
        speed: Bound on the relative speed, in [m/s].
        accel: Bound on ``|a + B u|`` over the input set, in [m/s^2].
        capacity: Smallest braking capacity, in [m/s^2].
        gamma: Smallest ``min(1, alpha_c dt)``.
        dt: Control period, in [s].
        share: Largest share (2 with controlled neighbours).
    """
    e = share * dt * accel
    x = speed
    return (delta + ((x + e) ** 2 - (1.0 - gamma) * x * x) / (2.0 * gamma * capacity)
            + dt * (x + e) / gamma)

