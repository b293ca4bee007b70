"""Which rows a CBF-VO-family method builds: the paper's method and its
variants are configurations of one controller, not flags set after the fact."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class CbfVoConfig:
    """A member of the CBF-VO family.

    Attributes:
        use_vo: Include the VO guidance rows.
        vo_hard: Make the VO rows hard (hVO): no slack.
        use_brake: Include the braking CBF rows (and the discrete-time guard).
        stop_on_infeasible: End the run (``stats.infeasible_stop``) when an
            exact QP is infeasible, instead of falling back (hVO as the paper).
    """

    use_vo: bool = True
    vo_hard: bool = False
    use_brake: bool = True
    stop_on_infeasible: bool = False


CBFVO = CbfVoConfig()
"""The paper's method: soft VO rows, hard braking rows."""

HVO = CbfVoConfig(vo_hard=True, use_brake=False, stop_on_infeasible=True)
"""The paper's "Collision Cone CBF" baseline (Tayal et al. 2024): the CBF-VO QP
with the VO row hard (no slack) and without the braking row; the run ends on
the first infeasible QP, as the paper describes."""

CBF = CbfVoConfig(use_vo=False)
"""Ablation: only the braking CBF rows, no VO term."""
