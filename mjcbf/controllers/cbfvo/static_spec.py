"""The rows of boxes and capsules as numpy functions: the specification of
what :func:`mjcbf.qp.pair_kernel.group_rows` builds for their closest points.

The controller gives each closest point (:meth:`.static.StaticRows.closest`)
to the compiled pair kernel as an object of radius 0 at rest with the
boundary's curvature term (:mod:`.static` derives the rows); these functions
build the same rows per agent from :mod:`mjcbf.barriers`, one agent at a
time, for tests (``tests/test_static_kernel.py`` checks the two agree) and
for reading. They keep every row; the kernel drops those that hold on the
whole input set (they cannot change the QP's answer).
"""

from __future__ import annotations

import numpy as np

from ... import barriers
from .static import Nearby, StaticRows


def _per_agent(s: StaticRows, idx: np.ndarray, p_i: np.ndarray, v_i: np.ndarray
               ) -> list[Nearby]:
    speed = np.linalg.norm(v_i, axis=1)
    return [s.nearby(int(i), p_i[n], float(speed[n])) for n, i in enumerate(idx)]


def rows(s: StaticRows, idx: np.ndarray, p_i: np.ndarray, v_i: np.ndarray, a: np.ndarray,
         B: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]] | None:
    """Braking-CBF rows (hard) per controlled agent of a group (``None``: none).

    Args:
        data: MjData of the snapshot.
        idx: Scene indices of the agents (k,).
        p_i, v_i: Reference-point positions and velocities (k, d), in [m]
            and [m/s].
        a, B: Reference-point acceleration map (k, d), (k, d, nu).

    Returns:
        One ``(G (r, nu), h (r,))`` per agent (braking rows only while approaching),
        or ``None`` when the scene has no non-disc obstacle.
    """
    if len(s._k) == 0:
        return None
    nu = B.shape[-1]
    out = []
    for n, con in enumerate(_per_agent(s, idx, p_i, v_i)):
        if len(con.k) == 0:
            out.append((np.zeros((0, nu)), np.zeros(0)))
            continue
        i = int(idx[n])
        v = np.broadcast_to(-v_i[n], con.p.shape)
        delta = s._r[i] + s._infl[i]
        if s._sampled[i]:
            # The obstacle's supporting half-plane at the closest point
            # contains it (convex), so the point-obstacle bound of the row
            # holds for the obstacle too (docs/safety.md).
            h, G, b = barriers.sampled_brake_row(
                con.p, v, a[n][None, :], np.broadcast_to(B[n], (len(con.k),) + B[n].shape),
                delta, s._cap[i], s._alpha_c[i], s.dt)
            out.append((G, b))
            continue
        h, dh_dp, dh_dv, approaching = barriers.h_brake(con.p, v, delta, s._u_max[i],
                                                        con.kappa)
        Bs = np.broadcast_to(B[n], (len(h),) + B[n].shape)
        if s._stopping[i]:
            # The obstacle does not move: the stopping row, kept where it
            # depends on u (the agent moves), with the step guard below.
            h, G, b = barriers.stopping_row(con.p, np.broadcast_to(v_i[n], con.p.shape),
                                            np.zeros_like(con.p), a[n][None, :], Bs,
                                            delta, s._cap[i], 1.0, s._alpha_c[i],
                                            False)
            approaching = np.full(len(h), bool(np.any(v_i[n] != 0.0)))
        else:
            G, b = barriers.cbf_row(h, dh_dp, dh_dv, v, a[n][None, :], Bs,
                                    s._alpha_c[i])
        if s._guard[i]:
            Gs, bs = _step_guard(s, i, con.p, h, v_i[n], a[n], B[n], delta)
            out.append((np.concatenate([G[approaching], Gs]),
                        np.concatenate([b[approaching], bs])))
        else:
            out.append((G[approaching], b[approaching]))
    return out


def _step_guard(s: StaticRows, i: int, p: np.ndarray, h: np.ndarray, v: np.ndarray, a: np.ndarray,
                B: np.ndarray, delta: float) -> tuple[np.ndarray, np.ndarray]:
    """Sampled-data guard rows ``h(t + dt) >= (1 - gamma) h(t)`` of the
    continuous barrier: :func:`mjcbf.barriers.sampled_brake_row` with the
    capacity ``u_max`` (see module doc); ``h`` is recomputed there."""
    Bs = np.broadcast_to(B, (len(p),) + B.shape)
    _, G, b = barriers.sampled_brake_row(p, np.broadcast_to(-v, p.shape), a[None, :], Bs,
                                         delta, s._u_max[i], s._alpha_c[i], s.dt)
    return G, b


def soft_rows(s: StaticRows, idx: np.ndarray, p_i: np.ndarray, v_i: np.ndarray,
              a: np.ndarray, B: np.ndarray
              ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]] | None:
    """VO guidance rows (soft) and their slack weights per agent.

    The closest point of each nearby box/capsule acts as a disc of radius 0
    (see the module docstring); a row is given where a collision with the
    inflated agent disc is predicted within ``tcol_horizon``, with weight
    ``k_vo / T_col`` as for the pairwise VO rows.

    Returns:
        One ``(G (m, nu), h (m,), weights (m,))`` per agent, or ``None`` when the scene
        has no non-disc obstacle.
    """
    if len(s._k) == 0:
        return None
    nu = B.shape[-1]
    out = []
    for n, con in enumerate(_per_agent(s, idx, p_i, v_i)):
        i = int(idx[n])
        if len(con.k) == 0 or s._k_vo[i] <= 0:
            out.append((np.zeros((0, nu)), np.zeros(0), np.zeros(0)))
            continue
        v = np.broadcast_to(-v_i[n], con.p.shape)
        r = s._r[i] + s._infl[i]
        tcol = barriers.time_to_collision(con.p, v, r, 0.0)
        hv, dhv_dp, dhv_dv, valid = barriers.h_vo(con.p, v, r)
        G, b = barriers.cbf_row(hv, dhv_dp, dhv_dv, v, a[n][None, :],
                                np.broadcast_to(B[n], (len(hv),) + B[n].shape),
                                s._alpha_vo[i])
        m = valid & np.isfinite(tcol) & (tcol > 0) & (tcol <= s._horizon[i])
        out.append((G[m], b[m], s._k_vo[i] / tcol[m]))
    return out
