"""The braking barrier a double-integrator disc and a kinematic-bicycle car
share (``params.barrier = "sampled"`` on both, ``params.mixed_pairs =
"shared"``): specification, numpy.

A disc brakes in any direction, a car only along its heading. Both can brake
along their own velocity, and each then travels a bounded path before it
stops. The car: at most ``sigma_c(v_c) = v_c^2 / (2 A) + v_c dt / 2``
(:func:`mjcbf.barriers.bicycle.sigma`). The disc, braking at its polygon's
capacity ``a`` along ``-v_d``: at most ``sigma_d(|v_d|) = |v_d|^2 / (2 a)``,
since MuJoCo's Euler step moves it by ``dt v+`` (``v+`` the velocity after
the step): one step of ``|v+| = |v| - a dt`` travels ``dt |v+|`` while
``sigma_d`` drops by ``dt |v| - a dt^2 / 2``, and the last step (``v+ = 0``)
travels nothing. The centre distance changes at most by the two paths, so

    h = d - delta - sigma_c(v_c) - sigma_d(|v_d|) >= 0

means both can stop before the inflated discs touch. Over one held step,
``d`` is convex in the two positions, so ``d(t + dt) >= d + n . dp_d - n .
dp_c`` (``n`` the unit vector from the car to the disc), and

    h(t + dt) - h(t) >= [-n . dp_c - (sigma_c(v_c+) - sigma_c(v_c))]
                      + [ n . dp_d - (sigma_d(|v_d+|) - sigma_d(|v_d|))].

Each bracket depends on one agent's input only. The car's is the left side
of its bicycle row (:func:`mjcbf.barriers.bicycle.bicycle_brake_row` with
``j`` braking). The disc's, :func:`disc_bracket`, with ``dp_d = dt v+`` and
``v+ = w + dt B u`` (``w = v + dt a``), is

    B(u) = dt n . v+ - (|w|^2 + 2 dt w . Bu + dt^2 |Bu|^2) / (2 a) + sigma_d(|v|):

a concave quadratic whose only nonlinear term is ``|Bu|^2``. Over the input
polygon ``|Bu|^2 <= rho^2`` (its largest value, at a vertex), so the affine
``L(u)``, the same expression with ``rho^2`` for ``|Bu|^2``, is ``<= B(u)`` on
the polygon: the disc's row ``L(u) >= -(gamma / 2) h`` is linear and every
input of the polygon that meets it meets the bracket condition. Each agent
keeps its bracket ``>= -(gamma / 2) h``; the two add up to the pair's
``h(t + dt) >= (1 - gamma) h(t)``.

*The disc's row alone is feasible at* ``h >= 0`` (double integrator:
``a = 0``, ``B = I``, the regular polygon inscribed in ``|u| <= u_max``, so
``rho = u_max`` and ``a = u_max cos(pi / n)``): moving away from the car at
the capacity, ``u = a n``, gives ``L = dt^2 (2 a^2 - u_max^2) / (2 a) > 0``
for every velocity (``n >= 3`` sides: ``2 cos^2(pi / n) > 1``), and for
``|v| >= a dt`` so does the brake (the same bound, from the two ends
``v`` along ``-n`` and along ``n``). What it costs: the disc pays
its stopping distance toward a car whatever its heading, as the car does.
``tests/test_mixed_barrier.py`` checks ``L <= B`` on the polygon, the row's
feasibility at ``h >= 0`` and the pair's invariance over one step of both
vehicles.
"""

from __future__ import annotations

import numpy as np

from .bicycle import sigma

_EPS = 1e-12  # = mjcbf.barriers._EPS


def _norm(x: np.ndarray) -> np.ndarray:
    return np.sqrt(np.einsum("...i,...i->...", x, x))


def sigma_disc(v: np.ndarray | float, cap: np.ndarray | float) -> np.ndarray:
    """The disc's discrete stopping distance ``v^2 / (2 a)`` (...), in [m]
    (speed ``v`` in [m/s], capacity ``a`` in [m/s^2])."""
    v = np.asarray(v, dtype=float)
    return v * v / (2.0 * np.asarray(cap, dtype=float))


def shared_h(p: np.ndarray, v_d: np.ndarray, v_c: np.ndarray, delta: np.ndarray | float,
             cap_d: np.ndarray | float, cap_c: np.ndarray | float, dt: float) -> np.ndarray:
    """The pair's barrier ``d - delta - sigma_c(|v_c|) - sigma_d(|v_d|)`` (...), in [m].

    Args:
        p: ``p_c - p_d`` (..., 2), car minus disc, in [m].
        v_d, v_c: Velocities of the disc and the car (..., 2), in [m/s].
        delta: Sum of inflated radii (...), in [m].
        cap_d, cap_c: Braking decelerations of the disc (its polygon's
            capacity) and the car (``u_max``) (...), in [m/s^2].
        dt: Control period, in [s].
    """
    p = np.asarray(p, dtype=float)
    return (_norm(p) - delta - sigma(_norm(np.asarray(v_c, dtype=float)), cap_c, dt)
            - sigma_disc(_norm(np.asarray(v_d, dtype=float)), cap_d))


def disc_bracket(p: np.ndarray, v: np.ndarray, u: np.ndarray, a_i: np.ndarray,
                 B_i: np.ndarray, cap: np.ndarray | float, dt: float) -> np.ndarray:
    """The disc's bracket, its part of ``h(t + dt) - h(t)``: ``dt n . v+ -
    sigma_d(|v+|) + sigma_d(|v|)`` (...), in [m], with ``v+ = v + dt (a_i + B_i u)`` and ``n =
    -p / |p|``.

    Args:
        p: ``p_c - p_d`` (..., 2), in [m].
        v: Disc velocity (..., 2), in [m/s].
        u: Disc input (..., nu), in [m/s^2].
        a_i, B_i: Its drift (..., 2) and input map (..., 2, nu).
        cap: Its braking deceleration (...), in [m/s^2]. dt: Control period, in [s].
    """
    p = np.asarray(p, dtype=float)
    v = np.asarray(v, dtype=float)
    n = -p / np.maximum(_norm(p), _EPS)[..., None]
    vp = v + dt * (np.asarray(a_i, dtype=float)
                   + np.einsum("...ij,...j->...i", np.asarray(B_i, dtype=float),
                               np.asarray(u, dtype=float)))
    return (dt * np.einsum("...i,...i->...", n, vp) - sigma_disc(_norm(vp), cap)
            + sigma_disc(_norm(v), cap))


def disc_brake(v: np.ndarray, cap: np.ndarray | float, dt: float) -> np.ndarray:
    """The double-integrator disc's brake (..., 2), in [m/s^2]: along ``-v``
    at ``min(cap, |v| / dt)`` (``v+ = v (1 - cap dt / |v|)``, or rest)."""
    v = np.asarray(v, dtype=float)
    speed = _norm(v)
    scale = np.minimum(np.asarray(cap, dtype=float), speed / dt) / np.maximum(speed, _EPS)
    return -scale[..., None] * v
