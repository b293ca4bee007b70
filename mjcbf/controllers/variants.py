"""The CBF-VO family as methods: the paper's method and its QP variants
(configurations in :mod:`mjcbf.controllers.cbfvo.config`).

* ``cbfvo`` — the paper's method.
* ``hvo`` — the paper's "Collision Cone CBF" baseline (Tayal et al. 2024): the
  CBF-VO QP with the VO row as a *hard* constraint (no slack) and without the
  braking row (paper: "setting k_cone and the slack variables to 0 while
  removing the safety-critical constraints"). When PIQP reports the exact QP
  infeasible the run ends (``stats.infeasible_stop``), as the paper describes
  ("no feasible solution is found"); the run counts it as a failure. The input
  set and the speed rows stay hard, as in every method.
* ``cbf`` — ablation: only the braking CBF rows (hard), no VO term; the
  agents track the PD reference and brake when needed.
"""

from __future__ import annotations

from .cbfvo import CBF, CBFVO, HVO, CbfVoController


def cbfvo(world) -> CbfVoController:
    """The paper's method."""
    return CbfVoController(world, CBFVO)


def hvo(world) -> CbfVoController:
    """Hard VO rows, no braking row; the run ends on the first infeasible QP."""
    return CbfVoController(world, HVO)


def cbf(world) -> CbfVoController:
    """Braking rows only (ablation)."""
    return CbfVoController(world, CBF)
