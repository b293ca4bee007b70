"""How the sampled braking row of two controlled agents is split between
them when one of them is pinned by something that does not brake.

The sampled row of a pair is a condition on the sum of the two agents'
after-step radial speeds, ``s_i + s_j >= 2 s*``
(:func:`mjcbf.barriers.sampled_brake_row`). The even split (each
``s >= s*``) ignores that an agent next to a wall, a disc obstacle or a
passive agent also carries that object's whole row; between a wall and a
neighbour the two rows can leave it no admissible input, although the
neighbour could still brake harder. The uneven split gives each agent a
*pin* ``pi_i = pin_share * clip(1 - h_i / pin_range, 0, 1)``, with ``h_i``
the smallest braking barrier ``h_c`` of agent ``i`` against objects that do
not brake (static obstacles of every shape and passive agents, capacity its
own), and shifts the pair's row by ``shift_ij = pi_i - pi_j`` of the room
braking leaves (``mjcbf.barriers.sampled_brake_row``, ``shift``).

What it keeps: the pins are computed from the shared state only (positions,
velocities, the static map), so ``shift_ij = -shift_ji`` exactly and the
pair's condition holds when both agents meet their rows; with
``pin_share <= 1`` braking at capacity still satisfies each row alone. What
it does not do: remove every conflict (an agent pinned on two sides, or two
pinned agents against each other, keep the even split).
"""

from __future__ import annotations

import numpy as np

_EPS = 1e-12


def nonbraking_h(P_i: np.ndarray, V_i: np.ndarray, R_i: np.ndarray, cap_i: np.ndarray,
                 P_o: np.ndarray, V_o: np.ndarray, R_o: np.ndarray) -> np.ndarray:
    """Smallest braking barrier of each agent against a set of objects.

    ``h = d - R_i - R_o - min(0, v . p_hat)^2 / (2 cap_i)`` with
    ``p = P_o - P_i``, ``v = V_o - V_i`` (:func:`mjcbf.barriers.h_brake`
    with the agent's capacity alone: the object does not brake).

    Args:
        P_i, V_i: Agents' positions and velocities (k, d), in [m], [m/s].
        R_i, cap_i: Their inflated radii (k,), in [m], and capacities (k,),
            in [m/s^2].
        P_o, V_o, R_o: Objects (K, d), (K, d), (K,).

    Returns:
        (k,) in [m]; ``inf`` where there is no object.
    """
    if len(P_o) == 0 or len(P_i) == 0:
        return np.full(len(P_i), np.inf)
    p = P_o[None, :, :] - P_i[:, None, :]
    v = V_o[None, :, :] - V_i[:, None, :]
    d = np.sqrt(np.einsum("koe,koe->ko", p, p))
    proj = np.einsum("koe,koe->ko", v, p) / np.maximum(d, _EPS)
    nu = np.minimum(proj, 0.0)
    h = d - R_i[:, None] - R_o[None, :] - nu * nu / (2.0 * cap_i[:, None])
    return h.min(axis=1)


def pins(h: np.ndarray, pin_range: np.ndarray, pin_share: np.ndarray) -> np.ndarray:
    """``pin_share * clip(1 - h / pin_range, 0, 1)`` per agent (k,); 0 where
    ``pin_range`` is 0 (the even split)."""
    h = np.asarray(h, dtype=float)
    rng = np.asarray(pin_range, dtype=float)
    on = rng > 0.0
    frac = np.zeros_like(h)
    frac[on] = np.clip(1.0 - h[on] / rng[on], 0.0, 1.0)
    return np.asarray(pin_share, dtype=float) * frac


def object_pins(ctrl, prep, allP: np.ndarray, allV: np.ndarray) -> np.ndarray:
    """Pin of every object (M,) of controller ``ctrl`` for the uneven split,
    from each group's inputs ``prep`` (:class:`.step.GroupInputs` or
    ``None``) and the objects' positions and velocities (M, d), [m], [m/s];
    0 for obstacles and agents outside sampled groups."""
    pin = np.zeros(ctrl.M)
    others = ctrl._nonbraking
    for gi, pr in enumerate(prep):
        if pr is None or ctrl.modes[gi] != "sampled":
            continue
        i = pr.index
        h = np.minimum(pr.static_h, nonbraking_h(
            allP[i], allV[i], ctrl.R[i], ctrl.cap[i], allP[others], allV[others],
            ctrl.R[others]))
        pin[i] = pins(h, ctrl.pin_range[i], ctrl.pin_share[i])
    return pin
