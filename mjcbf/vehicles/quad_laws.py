"""The quadrotor's geometric attitude controller, compiled (numba).

:meth:`~mjcbf.vehicles.quadrotor.Quadrotor.attitude` ran as about 40 numpy
calls a step (``einsum``, ``cross``, norms on (k, 3) arrays): at k = 16
(quad16) about 220 us a step, a third of the controller's time. This kernel
does the same floating-point operations in the same order as that numpy
form, including how numpy sums: a norm adds the squares left to right,
``einsum`` starts its sums from 0 (``((0 + t0) + t1) + t2``, which keeps
the sign of a zero as numpy does), ``cross`` is ``a1 b2 - a2 b1`` etc.
The last product with the inverse mixer stays numpy's (BLAS) in the
caller. :func:`flight_stats` does the per-step statistics of
``write_ctrl`` the same way. ``tests/test_quad_laws.py`` checks both against
the numpy forms to the bit; the quadrotor scenes' digests are unchanged.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, inline="always")
def _rotation(w, x, y, z, R):
    """``R`` (3, 3) of the unit quaternion ``(w, x, y, z)``."""
    R[0, 0] = 1 - 2 * (y * y + z * z)
    R[0, 1] = 2 * (x * y - w * z)
    R[0, 2] = 2 * (x * z + w * y)
    R[1, 0] = 2 * (x * y + w * z)
    R[1, 1] = 1 - 2 * (x * x + z * z)
    R[1, 2] = 2 * (y * z - w * x)
    R[2, 0] = 2 * (x * z - w * y)
    R[2, 1] = 2 * (y * z + w * x)
    R[2, 2] = 1 - 2 * (x * x + y * y)


@numba.njit(cache=True)
def rotations(quat):
    """Rotation matrices (k, 3, 3) of unit quaternions ``(w, x, y, z)`` (k, 4)."""
    R = np.empty((quat.shape[0], 3, 3))
    for n in range(quat.shape[0]):
        _rotation(quat[n, 0], quat[n, 1], quat[n, 2], quat[n, 3], R[n])
    return R


@numba.njit(cache=True, inline="always")
def _norm3(a0, a1, a2):
    """``np.linalg.norm`` of a 3-vector (the squares added left to right)."""
    return math.sqrt((a0 * a0 + a1 * a1) + a2 * a2)


@numba.njit(cache=True)
def attitude(qpos, qvel, qrot, drot, rows, U, tan_ctrl, kR, kW, inertia, mass, g):
    """Collective thrust and moments of the geometric controller.

    Args:
        qpos, qvel: ``MjData``'s arrays.
        qrot, drot: The group's quaternion (k, 4) and body angular velocity
            (k, 3) addresses.
        rows: The agents (k',); U: their commanded accelerations (k', 3)
            [m/s^2].
        tan_ctrl: Tangent of the commanded tilt's clip.
        kR, kW, inertia: Attitude gains and the principal inertia (3,).
        mass: [kg]. g: Gravity [m/s^2].

    Returns:
        ``(TM, R)``: ``(T, Mx, My, Mz)`` (k', 4) in [N], [N m] (the rotor
        thrusts are ``TM @ MIX_INV.T``) and the rotations (k', 3, 3).
    """
    kk = rows.shape[0]
    TM = np.empty((kk, 4))
    R_all = np.empty((kk, 3, 3))
    F = np.empty(3)
    b = np.empty((3, 3))          # b[i]: column i of the desired attitude Rd
    W = np.empty(3)
    E = np.empty((3, 3))
    floor = 0.1 * mass * g
    for m in range(kk):
        n = rows[m]
        q = qrot[n]
        R = R_all[m]
        _rotation(qpos[q[0]], qpos[q[1]], qpos[q[2]], qpos[q[3]], R)
        for c in range(3):
            W[c] = qvel[drot[n, c]]
        F[0] = mass * (U[m, 0] + 0.0)
        F[1] = mass * (U[m, 1] + 0.0)
        F[2] = mass * (U[m, 2] + g)
        if F[2] < floor:                                      # maximum(F2, 0.1 m g)
            F[2] = floor
        horiz = math.sqrt(F[0] * F[0] + F[1] * F[1])
        cap = F[2] * tan_ctrl
        if horiz > cap:
            scale = cap / (horiz if horiz > 1e-12 else 1e-12)
        else:
            scale = 1.0
        F[0] *= scale
        F[1] *= scale
        nF = _norm3(F[0], F[1], F[2])
        b3x, b3y, b3z = F[0] / nF, F[1] / nF, F[2] / nF
        # b2 = cross(b3, e1), then normalised
        b2x = b3y * 0.0 - b3z * 0.0
        b2y = b3z * 1.0 - b3x * 0.0
        b2z = b3x * 0.0 - b3y * 1.0
        n2 = _norm3(b2x, b2y, b2z)
        b2x, b2y, b2z = b2x / n2, b2y / n2, b2z / n2
        # b1 = cross(b2, b3)
        b[0, 0] = b2y * b3z - b2z * b3y
        b[0, 1] = b2z * b3x - b2x * b3z
        b[0, 2] = b2x * b3y - b2y * b3x
        b[1, 0], b[1, 1], b[1, 2] = b2x, b2y, b2z
        b[2, 0], b[2, 1], b[2, 2] = b3x, b3y, b3z
        # E = Rd^T R: E[i, l] = sum_j Rd[j, i] R[j, l], from 0 as einsum sums
        for i in range(3):
            for L in range(3):
                E[i, L] = ((0.0 + b[i, 0] * R[0, L]) + b[i, 1] * R[1, L]) + b[i, 2] * R[2, L]
        eR0 = 0.5 * (E[2, 1] - E[1, 2])
        eR1 = 0.5 * (E[0, 2] - E[2, 0])
        eR2 = 0.5 * (E[1, 0] - E[0, 1])
        J0, J1, J2 = inertia[0] * W[0], inertia[1] * W[1], inertia[2] * W[2]
        TM[m, 0] = ((0.0 + F[0] * R[0, 2]) + F[1] * R[1, 2]) + F[2] * R[2, 2]
        TM[m, 1] = (-kR[0] * eR0 - kW[0] * W[0]) + (W[1] * J2 - W[2] * J1)
        TM[m, 2] = (-kR[1] * eR1 - kW[1] * W[1]) + (W[2] * J0 - W[0] * J2)
        TM[m, 3] = (-kR[2] * eR2 - kW[2] * W[2]) + (W[0] * J1 - W[1] * J0)
    return TM, R_all


@numba.njit(cache=True)
def flight_stats(qvel, dq, rows, U, R, saturated, floor, time, dt, airborne, on_floor, t_prev,
                 u_prev, v_prev, track_sum, track_n, track_max, tilt_max, crashes, thrust_sat):
    """:meth:`~mjcbf.vehicles.quadrotor.Quadrotor.write_ctrl`'s statistics of
    the agents ``rows`` (k',) after commands ``U`` (k', 3) [m/s^2] with
    rotations ``R`` (k', 3, 3): in flight, the error between the last
    command and the acceleration achieved since (``|(v - v_prev) / dt -
    u_prev|``, the squares added left to right), the tilt
    ``degrees(arccos(clip(R22, -1, 1)))``, floor-contact onsets after take-off
    and rotor saturations (``saturated`` (k',), ``floor`` (k,) masks). The
    per-agent arrays (k,) are updated in place; returns the errors (in
    ``rows``' order, of the agents where one was measured)."""
    kk = rows.shape[0]
    errs = np.empty(kk)
    m_err = 0
    for m in range(kk):
        n = rows[m]
        v0, v1, v2 = qvel[dq[n, 0]], qvel[dq[n, 1]], qvel[dq[n, 2]]
        fl = floor[n]
        if abs(time - t_prev[n] - dt) < 1e-9 and airborne[n] and not fl and not on_floor[n]:
            e0 = (v0 - v_prev[n, 0]) / dt - u_prev[n, 0]
            e1 = (v1 - v_prev[n, 1]) / dt - u_prev[n, 1]
            e2 = (v2 - v_prev[n, 2]) / dt - u_prev[n, 2]
            err = math.sqrt((e0 * e0 + e1 * e1) + e2 * e2)
            track_sum[n] += err
            track_n[n] += 1
            if err != err or err > track_max[n]:        # maximum(track_max, err)
                track_max[n] = err
            errs[m_err] = err
            m_err += 1
        c = R[m, 2, 2]                                  # clip(R22, -1, 1), NaN kept
        if c < -1.0:
            c = -1.0
        elif c > 1.0:
            c = 1.0
        tilt = math.acos(c) * (180.0 / math.pi)         # degrees(arccos(...))
        if tilt != tilt or tilt > tilt_max[n]:          # maximum(tilt_max, tilt)
            tilt_max[n] = tilt
        if fl and not on_floor[n] and airborne[n]:
            crashes[n] += 1
        if saturated[m]:
            thrust_sat[n] += 1
        on_floor[n] = fl
        for c3 in range(3):
            u_prev[n, c3] = U[m, c3]
        v_prev[n, 0], v_prev[n, 1], v_prev[n, 2] = v0, v1, v2
        t_prev[n] = time
    return errs[:m_err]
