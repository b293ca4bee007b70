"""Admissible velocities of the sampling baselines (VO, RVO, OVVO), in the
plane and in space: uniform samples of ``{v' : |v' - v| <= u_max dt,
|v'| <= v_max}`` (a disc, or a ball in 3-D); see
:mod:`mjcbf.controllers.sampling` for how they are scored.

**Draws.** One uniform sample of the unit ``d``-ball is a radius fraction and
a unit direction drawn from ``rng.random`` (in this order):

* ``d = 2``: radius ``sqrt(u1)``, angle ``2 pi u2`` (the original planar
  code, unchanged bit for bit);
* ``d = 3``: radius ``cbrt(u1)``, height ``z = 1 - 2 u2`` and azimuth
  ``2 pi u3`` of the direction (Archimedes: ``z`` uniform on [-1, 1] gives a
  uniform direction on the sphere).

**Sample count in 3-D.** ``[sampling] samples`` (250 by default) is the
count per agent and step in either dimension: a 3-D world keeps 250. The
count with the planar density, the same mean spacing relative to the reach
radius ``R = u_max dt`` (``n`` samples fill the unit disc at spacing
``sqrt(pi / n)``, ``n3`` fill the unit ball at ``(4 pi / 3 / n3)^(1/3)``), is
``n3 = 4/3 pi (n / pi)^(3/2)`` = 2974 for 250 (:func:`planar_density_samples`):
12 times the cost, about 130 s per VO run and 400 s per OVVO run of the
32-agent sphere swap on one core, against 11 s and 34 s with 250. With 250
samples the 3-D spacing is 2.3 times the planar one in units of ``R``:
0.013 m/s against 0.0056 m/s at ``R`` = 0.05 m/s (``u_max`` = 1 m/s^2,
``dt`` = 0.05 s), about 1 % of the 2/3 m/s cruise. ``samples = 2974`` in the
scene's ``[sampling]`` table gives the planar density.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError


def planar_density_samples(n: int) -> int:
    """Samples in the 3-D reach ball with the mean spacing (relative to its
    radius) of ``n`` samples in the planar reach disc (module docstring):
    ``round(4/3 pi (n / pi)^(3/2))``, 2974 for 250."""
    return max(1, round(4.0 / 3.0 * math.pi * (n / math.pi) ** 1.5))


def _unit_ball(rng: np.random.Generator, shape: tuple[int, ...], d: int
               ) -> tuple[np.ndarray, np.ndarray]:
    """Radius fractions ``shape`` and unit directions ``shape + (d,)`` of
    uniform samples of the unit ``d``-ball (module docstring)."""
    if d == 2:
        rad = np.sqrt(rng.random(shape))
        ang = 2.0 * np.pi * rng.random(shape)
        return rad, np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    if d == 3:
        rad = np.cbrt(rng.random(shape))
        z = 1.0 - 2.0 * rng.random(shape)
        az = 2.0 * np.pi * rng.random(shape)
        rho = np.sqrt(np.maximum(0.0, 1.0 - z * z))
        return rad, np.stack([rho * np.cos(az), rho * np.sin(az), z], axis=-1)
    raise ParameterError(f"method: the sampling baselines work in 2-D or 3-D, not {d}-D")


def sample_velocities(rng: np.random.Generator, v: np.ndarray, reach: np.ndarray,
                      v_max: np.ndarray, n: int, max_rounds: int = 8) -> np.ndarray:
    """Uniform samples of ``{v' : |v' - v| <= reach, |v'| <= v_max}``.

    Uniform in the reach ball by rejection against the speed ball; samples
    still missing after ``max_rounds`` rounds (only when ``|v|`` is at the
    speed limit) are radially clipped onto ``|v'| = v_max``, which keeps them
    reachable: projection onto a convex set containing ``v`` does not move
    them farther from ``v``.

    Args:
        rng: Random generator.
        v: Current velocities (k, d), ``d`` = 2 or 3, in [m/s].
        reach: Velocity change reachable in one step, ``u_max dt`` (k,), in [m/s].
        v_max: Speed limits (k,), in [m/s].
        n: Samples per agent.
        max_rounds: Rejection rounds before clipping the rest.

    Returns:
        Samples (k, n, d), in [m/s].
    """
    v = np.asarray(v, dtype=float)
    k, d = v.shape
    out = np.empty((k, n, d))
    filled = np.zeros(k, dtype=int)
    for _ in range(max_rounds):
        need = n - filled
        if not np.any(need > 0):
            break
        m = 2 * n
        frac, unit = _unit_ball(rng, (k, m), d)
        rad = reach[:, None] * frac
        cand = v[:, None, :] + rad[..., None] * unit
        ok = np.linalg.norm(cand, axis=-1) <= v_max[:, None]
        for a in np.nonzero(need > 0)[0]:
            good = cand[a, ok[a]][:need[a]]
            out[a, filled[a]:filled[a] + len(good)] = good
            filled[a] += len(good)
    for a in np.nonzero(filled < n)[0]:
        m = n - filled[a]
        frac, unit = _unit_ball(rng, (m,), d)
        rad = reach[a] * frac
        cand = v[a] + rad[:, None] * unit
        speed = np.linalg.norm(cand, axis=-1, keepdims=True)
        out[a, filled[a]:] = cand * np.minimum(1.0, v_max[a] / np.maximum(speed, 1e-12))
    return out


__all__ = ["planar_density_samples", "sample_velocities"]
