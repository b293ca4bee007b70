"""The kinematic bicycle car's per-step laws, compiled (numba).

:class:`~mjcbf.vehicles.bicycle.BicycleCar` computed its point dynamics,
reference law and ``ctrl`` commands with about 25 numpy calls a step on
arrays of k elements: at k = 8 (cars8) they were about 240 of the
controller's 340 us a step, numpy's per-call overhead, not arithmetic.
These loops do the same floating-point operations in the same order as the
numpy forms they replaced (each comment gives that form), with the same
libm functions, so every run is the same to the bit
(``tests/test_car_laws.py`` checks each kernel against its numpy form;
the shipped car scenes' digests, ``scripts/digests.py``, are unchanged).

Array arguments are C-contiguous float64 (int64 for indices): one compiled
signature per kernel (the callers convert).
"""

from __future__ import annotations

import math

import numba
import numpy as np

BEHIND = 0.5 * math.pi - 1e-9
"""``|angle|`` [rad] from which the goal counts as behind the car (full lock)."""


@numba.njit(cache=True, inline="always")
def _clip(x, lo, hi):
    """``np.clip(x, lo, hi)``: ``min(max(x, lo), hi)`` as numpy's loop
    (``a > b ? a : b``, then ``a < b ? a : b``)."""
    m = x if x > lo else lo
    return m if m < hi else hi


@numba.njit(cache=True)
def point_dynamics(X, L):
    """The reference point's ``p`` (k, 2) [m], velocity ``V`` (k, 2) [m/s]
    and input matrix ``B`` (k, 2, 2) of states ``X`` (k, 4) with wheelbases
    ``L`` (k,) [m] (the drift is zero)."""
    k = X.shape[0]
    p = np.empty((k, 2))
    V = np.empty((k, 2))
    B = np.empty((k, 2, 2))
    for n in range(k):
        th = X[n, 2]
        v = X[n, 3]
        c = math.cos(th)
        s = math.sin(th)
        lat = v * v / L[n]             # v * v / L
        B[n, 0, 0] = -lat * s
        B[n, 1, 0] = lat * c
        B[n, 0, 1] = c
        B[n, 1, 1] = s
        V[n, 0] = v * c                # stack([v * c, v * s])
        V[n, 1] = v * s
        p[n, 0] = X[n, 0]
        p[n, 1] = X[n, 1]
    return p, V, B


@numba.njit(cache=True)
def reference(X, goals, prev, has_prev, steer, umax, p_steer, v_pref, p_speed, d_speed, dt):
    """The car law of :meth:`~mjcbf.vehicles.bicycle.BicycleCar.reference`.

    Args:
        X: States (k, 4). goals: Goals (k, 2) [m].
        prev, has_prev: The previous step's goal distances (k,) [m], if any
            (else the D term starts at zero).
        steer, umax, p_steer, v_pref, p_speed, d_speed: Per agent (k,).
        dt: Control period [s].

    Returns:
        ``(U, dist)``: ``(tan phi_ref, a_ref)`` (k, 2) and the goal
        distances (k,) [m] (the next step's ``prev``).
    """
    k = X.shape[0]
    U = np.empty((k, 2))
    dist_all = np.empty(k)
    for n in range(k):
        e0 = goals[n, 0] - X[n, 0]
        e1 = goals[n, 1] - X[n, 1]
        dist = math.sqrt(e0 * e0 + e1 * e1)           # norm(err, axis=1)
        goal_dir = math.atan2(e1, e0)
        # angle(exp(1j * d)): 1j * d has imaginary part 0 + d, its exp has
        # modulus exp(+-0) = 1 (glibc's cexp and numba's both give cos, sin).
        d = 0.0 + (goal_dir - X[n, 2])
        angle = math.atan2(math.sin(d), math.cos(d))
        behind = abs(angle) >= BEHIND
        safe = 0.0 if behind else angle
        full_lock = steer[n] if angle >= 0.0 else -steer[n]
        t = p_steer[n] * math.tan(safe)
        tan_ref = full_lock if behind else t
        if not dist > 1e-9:
            tan_ref = 0.0
        U[n, 0] = _clip(tan_ref, -steer[n], steer[n])
        last = prev[n] if has_prev else dist
        sd = p_speed[n] * dist
        v_t = v_pref[n] if v_pref[n] < sd else sd     # minimum(v_pref, p_speed * dist)
        a_ref = (v_t - X[n, 3]) + d_speed[n] * (dist - last) / dt
        U[n, 1] = _clip(a_ref, -umax[n], umax[n])
        dist_all[n] = dist
    return U, dist_all


@numba.njit(cache=True, inline="always")
def _average(th, v, tan_phi, a, L, dt):
    """One car's step-average ``(vx, vy, omega)`` (Simpson's rule; see
    :func:`step_average`)."""
    kappa = tan_phi / L
    vx = 0.0
    vy = 0.0
    for j in range(3):
        s = 0.0 if j == 0 else (0.5 * dt if j == 1 else dt)
        w = (4.0 if j == 1 else 1.0) / 6.0
        th_s = th + kappa * (v * s + 0.5 * a * s * s)
        v_s = v + a * s
        # (np.sum over the nodes starts from its identity: ((0 + t0) + t1) + t2,
        # which differs from (t0 + t1) + t2 only in the sign of a zero)
        vx = vx + w * v_s * math.cos(th_s)
        vy = vy + w * v_s * math.sin(th_s)
    return vx, vy, kappa * (v + 0.5 * a * dt)


@numba.njit(cache=True)
def step_average(theta, v, tan_phi, a, L, dt):
    """:func:`~mjcbf.vehicles.bicycle.step_average_velocity` of (k,) arrays
    (``L`` (k,) [m]); returns ``(vx, vy, omega)`` as one array (3, k)."""
    k = theta.shape[0]
    out = np.empty((3, k))
    for n in range(k):
        out[0, n], out[1, n], out[2, n] = _average(theta[n], v[n], tan_phi[n], a[n], L[n], dt)
    return out


@numba.njit(cache=True)
def write_ctrl(qpos, act, ctrl, sel, U, qth, act_speed, a_speed, a_vx, a_vy, a_wz, u_max,
               v_max, steer_max, L, dt):
    """:meth:`~mjcbf.vehicles.bicycle.BicycleCar.write_ctrl` of inputs ``U``
    (k', 2) for the group's agents ``sel`` (k',): reads the heading and
    speed from ``qpos`` and ``act``, writes ``ctrl``; the per-agent arrays
    (k,) are the group's (actuator and address indices, limits, wheelbase)."""
    for m in range(sel.shape[0]):
        n = sel[m]
        th = qpos[qth[n]]
        v = act[act_speed[n]]
        acc = _clip(U[m, 1], -u_max[n], u_max[n])
        # (the acceleration MuJoCo applies once act is clamped to [0, v_max])
        acc = _clip(acc, -v / dt, (v_max[n] - v) / dt)
        tan_phi = _clip(U[m, 0], -steer_max[n], steer_max[n])
        vx, vy, w = _average(th, v, tan_phi, acc, L[n], dt)
        ctrl[a_speed[n]] = acc
        ctrl[a_vx[n]] = vx
        ctrl[a_vy[n]] = vy
        ctrl[a_wz[n]] = w



@numba.njit(cache=True)
def wheeled_state(qpos, qvel, qx, qy, qrot, dx, dy):
    """:meth:`~mjcbf.vehicles.ackermann.AckermannCar.read_state`: states (k, 4)
    from the chassis' position, yaw (of its quaternion ``w, x, y, z`` at
    ``qrot``) and velocity along the heading."""
    k = qx.shape[0]
    X = np.empty((k, 4))
    for n in range(k):
        q = qrot[n]
        w, x, y, z = qpos[q], qpos[q + 1], qpos[q + 2], qpos[q + 3]
        th = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        X[n, 0] = qpos[qx[n]]
        X[n, 1] = qpos[qy[n]]
        X[n, 2] = th
        X[n, 3] = qvel[dx[n]] * math.cos(th) + qvel[dy[n]] * math.sin(th)
    return X


@numba.njit(cache=True, inline="always")
def _wheel_angles(tan_phi, L, w2, max_angle):
    """Front-left and front-right wheel angles [rad] of the Ackermann geometry
    for ``tan(phi)`` (wheelbase ``L``, half track ``w2`` [m]), clipped to
    +-``max_angle``: ``arctan(L tan / maximum(L -+ w2 tan, 1e-6))``."""
    lt = L * tan_phi
    inner = L - w2 * tan_phi
    outer = L + w2 * tan_phi
    left = math.atan(lt / (inner if inner > 1e-6 else 1e-6))
    right = math.atan(lt / (outer if outer > 1e-6 else 1e-6))
    return _clip(left, -max_angle, max_angle), _clip(right, -max_angle, max_angle)


@numba.njit(cache=True)
def wheel_angles(tan_phi, L, w2, max_angle):
    """:func:`_wheel_angles` of (k,) arrays; returns (2, k): left, right."""
    out = np.empty((2, tan_phi.shape[0]))
    for n in range(tan_phi.shape[0]):
        out[0, n], out[1, n] = _wheel_angles(tan_phi[n], L[n], w2[n], max_angle)
    return out


@numba.njit(cache=True)
def wheeled_ctrl(ctrl, sel, U, a_fl, a_fr, a_rl, a_rr, steer_max, u_max, L, half_track,
                 max_angle):
    """:meth:`~mjcbf.vehicles.ackermann.AckermannCar.write_ctrl`: inputs ``U``
    (k', 2) of the group's agents ``sel`` (k',) become the front-wheel
    angles (:func:`_wheel_angles`) and the rear motors' command."""
    for m in range(sel.shape[0]):
        n = sel[m]
        tan_phi = _clip(U[m, 0], -steer_max[n], steer_max[n])
        acc = _clip(U[m, 1], -u_max[n], u_max[n])
        ctrl[a_fl[n]], ctrl[a_fr[n]] = _wheel_angles(tan_phi, L[n], half_track[n], max_angle)
        ctrl[a_rl[n]] = acc
        ctrl[a_rr[n]] = acc
