"""QP variants of CBF-VO used as baselines and ablations (methods ``hvo``, ``cbf``).

* ``hvo`` — the paper's "Collision Cone CBF" baseline (Tayal et al. 2024): the
  CBF-VO QP with the VO row as a *hard* constraint (no slack) and without the
  braking row (paper: "setting k_cone and the slack variables to 0 while
  removing the safety-critical constraints"). When PIQP reports the exact QP
  infeasible the run ends (``stats.infeasible_stop``), as the paper describes
  ("no feasible solution is found"); :func:`mjcbf.sim.run` counts it as a
  failure. The input set (polygon inscribed in ``|u| <= u_max``) and the
  speed rows stay hard, as in every method.
* ``cbf`` — ablation: only the braking CBF rows (hard), no VO term; the
  agents track the PD reference and brake when needed.
"""

from __future__ import annotations

from .cbfvo import CbfVoController


def cbfvo(world) -> CbfVoController:
    """The paper's method."""
    return CbfVoController(world)


def hvo(world) -> CbfVoController:
    """Hard VO rows, no braking row; the run ends on the first infeasible QP."""
    return CbfVoController(world, vo_hard=True, use_brake=False, stop_on_infeasible=True)


def cbf(world) -> CbfVoController:
    """Braking rows only (ablation)."""
    return CbfVoController(world, use_vo=False)
