"""The compiled attitude controller (mjcbf.vehicles.quad_laws) against the
numpy form it replaced, to the bit (signs of zeros included): random
attitudes and commands, and the edge cases of the law (level hover with an
exactly vertical command, the tilt cap, a command below the thrust floor)."""

import numpy as np
from libm_support import arccos  # (libm: tests/libm_support.py says why)

from mjcbf.vehicles import quad_laws
from mjcbf.vehicles.quadrotor import G, INERTIA, MASS, MIX_INV

RNG = np.random.default_rng(11)


def same_bits(a, b) -> bool:
    a, b = np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(b, dtype=float)
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


def np_rotations(quat):
    w, x, y, z = (quat[:, i] for i in range(4))
    R = np.empty((len(quat), 3, 3))
    R[:, 0, 0] = 1 - 2 * (y * y + z * z)
    R[:, 0, 1] = 2 * (x * y - w * z)
    R[:, 0, 2] = 2 * (x * z + w * y)
    R[:, 1, 0] = 2 * (x * y + w * z)
    R[:, 1, 1] = 1 - 2 * (x * x + z * z)
    R[:, 1, 2] = 2 * (y * z - w * x)
    R[:, 2, 0] = 2 * (x * z - w * y)
    R[:, 2, 1] = 2 * (y * z + w * x)
    R[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def np_attitude(quat, W, U, tan_ctrl, kR, kW):
    """Quadrotor.attitude before the kernel, from its quaternions and rates."""
    R = np_rotations(quat)
    F = MASS * (np.asarray(U, dtype=float) + np.array([0.0, 0.0, G]))
    F[:, 2] = np.maximum(F[:, 2], 0.1 * MASS * G)
    horiz = np.linalg.norm(F[:, :2], axis=1)
    cap = F[:, 2] * tan_ctrl
    scale = np.where(horiz > cap, cap / np.maximum(horiz, 1e-12), 1.0)
    F[:, :2] *= scale[:, None]
    b3 = F / np.linalg.norm(F, axis=1, keepdims=True)
    b2 = np.cross(b3, np.array([1.0, 0.0, 0.0]))
    b2 /= np.linalg.norm(b2, axis=1, keepdims=True)
    b1 = np.cross(b2, b3)
    Rd = np.stack([b1, b2, b3], axis=2)
    E = np.einsum("kji,kjl->kil", Rd, R)
    S = 0.5 * (E - np.transpose(E, (0, 2, 1)))
    eR = np.stack([S[:, 2, 1], S[:, 0, 2], S[:, 1, 0]], axis=1)
    M = -kR * eR - kW * W + np.cross(W, INERTIA * W)
    T = np.einsum("kj,kj->k", F, R[:, :, 2])
    return np.concatenate([T[:, None], M], axis=1) @ MIX_INV.T, R


def test_attitude_bitwise():
    k = 600
    quat = RNG.normal(size=(k, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    quat[:100] = [1.0, 0.0, 0.0, 0.0]                     # level
    W = RNG.normal(0, 2, (k, 3))
    W[:50] = 0.0
    U = RNG.normal(0, 4, (k, 3))
    U[:50, :2] = 0.0                                      # vertical command while level
    U[50:60, :2] = -0.0
    U[60:80, 2] = -2 * G                                  # below the thrust floor
    U[80:120, :2] *= 20                                   # past the tilt cap
    qpos = np.concatenate([RNG.normal(size=7), quat.ravel()])
    qvel = np.concatenate([RNG.normal(size=5), W.ravel()])
    qrot = 7 + np.arange(4 * k).reshape(k, 4)
    drot = 5 + np.arange(3 * k).reshape(k, 3)
    rows = RNG.permutation(k)[: k - 7]
    tan_ctrl = np.tan(np.radians(30.0))
    kR = INERTIA * np.array([20.0, 20.0, 6.0]) ** 2
    kW = INERTIA * 2 * 0.9 * np.array([20.0, 20.0, 6.0])
    TM, R = quad_laws.attitude(qpos, qvel, qrot, drot, rows, U[rows], tan_ctrl, kR, kW,
                               INERTIA.copy(), MASS, G)
    f_np, R_np = np_attitude(quat[rows], W[rows], U[rows], tan_ctrl, kR, kW)
    assert same_bits(R, R_np)
    assert same_bits(TM @ MIX_INV.T, f_np)
    assert same_bits(quad_laws.rotations(quat), np_rotations(quat))


def np_flight_stats(qvel, dq, rows, U, R, saturated, floor_all, time, dt, S):
    """Quadrotor._update_stats before the kernel, on the dict ``S`` of its arrays."""
    v = qvel[dq[rows]]
    floor = floor_all[rows]
    ok = (np.abs(time - S["t_prev"][rows] - dt) < 1e-9) & S["airborne"][rows] \
        & ~floor & ~S["on_floor"][rows]
    err = np.zeros(0)
    if ok.any():
        err = np.linalg.norm((v[ok] - S["v_prev"][rows][ok]) / dt - S["u_prev"][rows][ok], axis=1)
        idx = rows[ok]
        S["track_sum"][idx] += err
        S["track_n"][idx] += 1
        S["track_max"][idx] = np.maximum(S["track_max"][idx], err)
    tilt = np.degrees(arccos(np.clip(R[:, 2, 2], -1.0, 1.0)))
    S["tilt_max"][rows] = np.maximum(S["tilt_max"][rows], tilt)
    S["crashes"][rows] += floor & ~S["on_floor"][rows] & S["airborne"][rows]
    S["thrust_sat"][rows] += saturated
    S["on_floor"][rows] = floor
    S["u_prev"][rows] = U
    S["v_prev"][rows] = v
    S["t_prev"][rows] = time
    return err


def test_flight_stats_bitwise_over_steps():
    k, dt = 20, 0.01
    dq = 3 + np.arange(3 * k).reshape(k, 3)
    S = {"airborne": RNG.random(k) < 0.7, "on_floor": RNG.random(k) < 0.2,
         "t_prev": np.full(k, -np.inf), "u_prev": np.full((k, 3), np.nan),
         "v_prev": np.zeros((k, 3)), "track_sum": np.zeros(k),
         "track_n": np.zeros(k, dtype=np.int64), "track_max": np.zeros(k),
         "tilt_max": np.zeros(k), "crashes": np.zeros(k, dtype=np.int64),
         "thrust_sat": np.zeros(k, dtype=np.int64)}
    T = {key: a.copy() for key, a in S.items()}
    for step in range(6):
        time = step * dt
        qvel = RNG.normal(size=3 + 3 * k)
        rows = np.sort(RNG.permutation(k)[: k - 3 * (step % 2)])
        U = RNG.normal(0, 3, (len(rows), 3))
        R = RNG.uniform(-1.2, 1.2, (len(rows), 3, 3))        # R22 past +-1: the clip
        sat = RNG.random(len(rows)) < 0.3
        floor = RNG.random(k) < 0.3
        got = quad_laws.flight_stats(qvel, dq, rows, U, R, sat, floor, time, dt, T["airborne"],
                                     T["on_floor"], T["t_prev"], T["u_prev"], T["v_prev"],
                                     T["track_sum"], T["track_n"], T["track_max"],
                                     T["tilt_max"], T["crashes"], T["thrust_sat"])
        want = np_flight_stats(qvel, dq, rows, U, R, sat, floor, time, dt, S)
        assert same_bits(got, want)
        for key in S:
            assert np.array_equal(np.asarray(T[key]).view(np.uint8),
                                  np.asarray(S[key]).view(np.uint8)), key
    assert S["track_n"].sum() > 0 and S["crashes"].sum() > 0
