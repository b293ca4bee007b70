"""The compiled car laws (mjcbf.vehicles.car_laws) against the numpy forms
they replaced, to the bit (signs of zeros included), on random states with
the edge cases of each law: cars at rest, goals behind and on the full-lock
boundary, at the goal, zero inputs, headings far from (-pi, pi]."""

import math

import numpy as np
import pytest
from libm_support import arctan, arctan2, tan

from mjcbf.vehicles import car_laws

RNG = np.random.default_rng(7)
K = 400


def same_bits(a, b) -> bool:
    a, b = np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(b, dtype=float)
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


def states(k=K):
    X = np.empty((k, 4))
    X[:, 0:2] = RNG.uniform(-20, 20, (k, 2))
    X[:, 2] = RNG.uniform(-30, 30, k)        # unwrapped headings
    X[:, 3] = RNG.uniform(0, 3, k)
    X[: k // 8, 3] = 0.0                     # at rest
    X[k // 8: k // 4, 3] = -0.0
    return X


def per_agent(lo, hi, k=K):
    return RNG.uniform(lo, hi, k)


# -- the numpy forms (BicycleCar and AckermannCar before the kernels) -------------
# (tan, arctan and arctan2 from libm: tests/libm_support.py says why)

def np_point_dynamics(X, L):
    th, v = X[:, 2], X[:, 3]
    c, s = np.cos(th), np.sin(th)
    lat = v * v / L
    B = np.empty((len(X), 2, 2))
    B[:, 0, 0] = -lat * s
    B[:, 1, 0] = lat * c
    B[:, 0, 1] = c
    B[:, 1, 1] = s
    return X[:, 0:2].copy(), np.stack([v * c, v * s], axis=1), B


def np_reference(X, goals, prev, steer, umax, p_steer, v_pref, p_speed, d_speed, dt):
    err = goals - X[:, 0:2]
    dist = np.linalg.norm(err, axis=1)
    goal_dir = arctan2(err[:, 1], err[:, 0])
    turn = goal_dir - X[:, 2]
    angle = arctan2(np.sin(turn), np.cos(turn))      # np.angle(np.exp(1j * turn))
    behind = np.abs(angle) >= 0.5 * np.pi - 1e-9
    safe = np.where(behind, 0.0, angle)
    full_lock = np.where(angle >= 0.0, steer, -steer)
    tan_ref = np.where(behind, full_lock, p_steer * tan(safe))
    tan_ref = np.where(dist > 1e-9, tan_ref, 0.0)
    tan_ref = np.clip(tan_ref, -steer, steer)
    prev = dist if prev is None else prev
    v_t = np.minimum(v_pref, p_speed * dist)
    a_ref = (v_t - X[:, 3]) + d_speed * (dist - prev) / dt
    return np.stack([tan_ref, np.clip(a_ref, -umax, umax)], axis=1), dist


def np_step_average(theta, v, tan_phi, a, wheelbase, dt):
    kappa = tan_phi / wheelbase
    s = np.array([0.0, 0.5 * dt, dt])[:, None]
    th_s = theta[None] + kappa[None] * (v[None] * s + 0.5 * a[None] * s * s)
    v_s = v[None] + a[None] * s
    w = np.array([1.0, 4.0, 1.0])[:, None] / 6.0
    vx = np.sum(w * v_s * np.cos(th_s), axis=0)
    vy = np.sum(w * v_s * np.sin(th_s), axis=0)
    return vx, vy, kappa * (v + 0.5 * a * dt)


def np_wheel_angles(tan_phi, L, w2, max_angle):
    left = arctan(L * tan_phi / np.maximum(L - w2 * tan_phi, 1e-6))
    right = arctan(L * tan_phi / np.maximum(L + w2 * tan_phi, 1e-6))
    return np.clip(left, -max_angle, max_angle), np.clip(right, -max_angle, max_angle)


# -- the tests ---------------------------------------------------------------------

def test_point_dynamics_bitwise():
    X, L = states(), per_agent(0.5, 2.0)
    for got, want in zip(car_laws.point_dynamics(X, L), np_point_dynamics(X, L)):
        assert same_bits(got, want)


def test_reference_bitwise_first_and_later_steps():
    X = states()
    goals = X[:, 0:2] + RNG.normal(0, 5, (K, 2))
    goals[:10] = X[:10, 0:2]                                 # at the goal (dist 0)
    goals[10:20] = X[10:20, 0:2] + 1e-12                     # within 1e-9
    # goal direction on the full-lock boundary, just inside and just outside
    for n, off in zip(range(20, 26), (-1e-9, -2e-9, 0.0, 1e-9, 2e-9, -1e-9)):
        ang = X[n, 2] + math.copysign(0.5 * math.pi, n - 22.5) + off
        goals[n] = X[n, 0:2] + 3.0 * np.array([math.cos(ang), math.sin(ang)])
    goals[26:40] = X[26:40, 0:2] - 4.0 * np.stack([np.cos(X[26:40, 2]), np.sin(X[26:40, 2])], 1)
    law = tuple(per_agent(lo, hi) for lo, hi in ((0.5, 2.0), (1.0, 3.0), (0.1, 0.5),
                                                 (1.0, 2.0), (0.2, 0.8), (0.0, 0.3)))
    dt = 0.05
    U, dist = car_laws.reference(X, goals, np.empty(0), False, *law, dt)
    U_np, dist_np = np_reference(X, goals, None, *law, dt)
    assert same_bits(U, U_np) and same_bits(dist, dist_np)
    X2 = X.copy()
    X2[:, 0:2] += RNG.normal(0, 0.05, (K, 2))
    U2, _ = car_laws.reference(X2, goals, dist, True, *law, dt)
    assert same_bits(U2, np_reference(X2, goals, dist_np, *law, dt)[0])
    assert np.any(np.abs(U[:, 0]) == law[0])               # full lock was exercised


@pytest.mark.parametrize("at_rest", [False, True])
def test_step_average_bitwise(at_rest):
    th, v = RNG.uniform(-30, 30, K), RNG.uniform(0, 3, K)
    tan_phi, a = RNG.uniform(-2, 2, K), RNG.uniform(-3, 3, K)
    if at_rest:   # (zero speeds and inputs: the sums of signed zeros)
        v[:] = 0.0
        a[::2] = 0.0
        tan_phi[::3] = -0.0
    L = per_agent(0.5, 2.0)
    got = car_laws.step_average(th, v, tan_phi, a, L, 0.05)
    for g, w in zip(got, np_step_average(th, v, tan_phi, a, L, 0.05)):
        assert same_bits(g, w)


def test_write_ctrl_bitwise():
    k = 16
    qpos, act, ctrl = RNG.uniform(-5, 5, 3 * k), RNG.uniform(0, 3, k), np.zeros(4 * k)
    act[:4] = 0.0
    qth, act_speed = np.arange(2, 3 * k, 3), np.arange(k)[::-1].copy()
    a_speed, a_vx, a_vy, a_wz = (np.arange(j, 4 * k, 4) for j in range(4))
    u_max, v_max, steer, L = (per_agent(lo, hi, k) for lo, hi in ((1, 3), (2, 4), (0.5, 2),
                                                                  (0.5, 2)))
    sel = np.array([3, 0, 7, 12, 1, 2])
    U = RNG.uniform(-4, 4, (len(sel), 2))
    U[0] = 0.0
    dt = 0.05
    car_laws.write_ctrl(qpos, act, ctrl, sel, U, qth, act_speed, a_speed, a_vx, a_vy, a_wz,
                        u_max, v_max, steer, L, dt)
    th, v = qpos[qth[sel]], act[act_speed[sel]]
    acc = np.clip(U[:, 1], -u_max[sel], u_max[sel])
    acc = np.clip(acc, -v / dt, (v_max[sel] - v) / dt)
    tan_phi = np.clip(U[:, 0], -steer[sel], steer[sel])
    vx, vy, w = np_step_average(th, v, tan_phi, acc, L[sel], dt)
    want = np.zeros(4 * k)
    want[a_speed[sel]], want[a_vx[sel]], want[a_vy[sel]], want[a_wz[sel]] = acc, vx, vy, w
    assert same_bits(ctrl, want)


def test_wheeled_state_and_angles_bitwise():
    k = 12
    qpos, qvel = RNG.normal(size=7 * k), RNG.normal(size=6 * k)
    qx, qy, qrot = np.arange(0, 7 * k, 7), np.arange(1, 7 * k, 7), np.arange(3, 7 * k, 7)
    dx, dy = np.arange(0, 6 * k, 6), np.arange(1, 6 * k, 6)
    X = car_laws.wheeled_state(qpos, qvel, qx, qy, qrot, dx, dy)
    q = qpos[qrot[:, None] + np.arange(4)[None, :]]
    w, x, y, z = q.T
    th = arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    want = np.stack([qpos[qx], qpos[qy], th, qvel[dx] * np.cos(th) + qvel[dy] * np.sin(th)], 1)
    assert same_bits(X, want)
    tan_phi = np.concatenate([RNG.uniform(-3, 3, 200), [0.0, -0.0, 1e6, -1e6]])
    L, w2 = per_agent(0.5, 1.0, len(tan_phi)), per_agent(0.2, 0.6, len(tan_phi))
    got = car_laws.wheel_angles(tan_phi, L, w2, 1.5)
    for g, want_a in zip(got, np_wheel_angles(tan_phi, L, w2, 1.5)):
        assert same_bits(g, want_a)


def test_wheeled_ctrl_bitwise():
    k = 10
    ctrl = np.zeros(4 * k)
    a_fl, a_fr, a_rl, a_rr = (np.arange(j, 4 * k, 4) for j in range(4))
    steer, u_max, L, w2 = (per_agent(lo, hi, k) for lo, hi in ((0.5, 1.5), (1, 3), (0.5, 1),
                                                               (0.2, 0.6)))
    sel = np.array([9, 0, 4, 5])
    U = RNG.uniform(-3, 3, (len(sel), 2))
    U[1] = -0.0
    car_laws.wheeled_ctrl(ctrl, sel, U, a_fl, a_fr, a_rl, a_rr, steer, u_max, L, w2, 1.5)
    tan_phi = np.clip(U[:, 0], -steer[sel], steer[sel])
    acc = np.clip(U[:, 1], -u_max[sel], u_max[sel])
    left, right = np_wheel_angles(tan_phi, L[sel], w2[sel], 1.5)
    want = np.zeros(4 * k)
    want[a_fl[sel]], want[a_fr[sel]], want[a_rl[sel]], want[a_rr[sel]] = left, right, acc, acc
    assert same_bits(ctrl, want)
