"""Controller parameters as a frozen dataclass.

Defaults are the authors' double-integrator configuration (reference notes,
section 2); vehicles may override them (a car has other speed and input
limits), and a scene's ``[params]`` table overrides both.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields
from typing import Any, Mapping

from .errors import ParameterError


QP_SOLVERS = ("piqp", "exact")
"""Values of ``params.qp_solver``."""

BARRIERS = ("sampled", "continuous", "stopping")
"""Values of ``params.barrier``."""


@dataclass(frozen=True)
class Params:
    """Parameters of the CBF-VO controller and of the reference law.

    Attributes:
        alpha_vo: Class-K gain of the VO guidance row, in [1/s].
        alpha_c: Class-K gain of the braking CBF row, in [1/s].
        k_u: Weight of the reference-tracking term (dimensionless).
        k_vo: Weight of the VO slack term (dimensionless).
        v_pref: Preferred cruise speed of the reference law, in [m/s].
        v_max: Speed limit, in [m/s] (rows on the next-step velocity).
        u_max: Input bound |u| <= u_max, in [m/s^2] (double integrator), and
            the braking deceleration assumed by the braking CBF.
        p_gain: Proportional gain of the PD reference law, in [1/s].
        d_gain: Derivative gain of the PD reference law (acts on the change
            of the position error), in [1/s].
        goal_tolerance: An agent is at its goal within this distance, in [m].
        inflation: Radii are inflated by this fraction inside the controller
            only (the paper's 10 % geometric tolerance).
        t_overlap: Time to collision used when inflated discs already
            overlap, in [s] (the authors' 0.001).
        tcol_horizon: Conflicts predicted further ahead than this are ignored
            by the VO term, in [s]. ``inf`` (the paper) keeps all of them.
        input_sides: Number of sides of the regular polygon inscribed in the
            input disc |u| <= u_max (and in the speed disc |v| <= v_max) that
            the QP uses as linear rows.
        steer_max: Bound on tan(phi) for car-like vehicles (dimensionless).
        wheelbase: Car wheelbase L, in [m].
        p_steer: Steering gain of the car reference law (dimensionless).
        p_speed: Speed gain of the car reference law, in [1/s].
        d_speed: Derivative gain on the goal distance of the car law, in [1/s].
        hard_slack_weight: Weight of the slack that the fallback QP gives the
            hard rows when the exact QP fails (dimensionless).
        sensing_radius: Objects farther than this (centre distance, in [m])
            get no VO row in an agent's QP. ``inf`` (default) keeps all of them,
            as the paper. Braking rows are never culled by it: they are culled
            only where no admissible input can violate them
            (:func:`mjcbf.controllers.cbfvo.brake_radius`).
        guard_fraction: Where the discrete-time guard row holds the next-step
            distance: at the true sum of radii plus this fraction of the
            inflation margin (0: true contact, 1: inflated sum). See
            :mod:`mjcbf.controllers.cbfvo`.
        discrete_guard: Add the guard row (``False`` gives the paper's QP
            exactly).
        qp_solver: Who solves the exact QPs that no shortcut answers:
            ``"piqp"`` (the default) or ``"exact"`` (:mod:`mjcbf.qp.exact`,
            the compiled 2-D active-set solver with a KKT certificate on every
            answer; it hands degenerate cases to PIQP). One value per scene.
        barrier: The braking barrier's row. ``"sampled"`` (the default for
            vehicles whose zero-order hold is exact, the double integrator):
            ``h_c`` with the input polygon's braking capacity, and the row
            ``h_c(t + dt) >= (1 - alpha_c dt) h_c(t)`` exact for one control
            step (:func:`mjcbf.barriers.sampled_brake_row`; no guard row is
            needed). ``"continuous"``: the paper's row
            ``dh_c/dt + alpha_c h_c >= 0`` with ``u_max`` as the capacity,
            plus the guard row if ``discrete_guard`` (the cars' default).
            ``"stopping"``: the stopping-distance barrier
            ``h_s = d - delta - |v_i|^2 / (2 u_max) - |v_j|^2 / (2 u_max_j)``
            (:func:`mjcbf.barriers.stopping_row`), valid for a vehicle that
            brakes along its own velocity only (cars), plus the guard row.
        pin_range: Uneven split of the sampled row between two controlled
            agents (:mod:`mjcbf.controllers.cbfvo.pinning`), in [m]: an agent
            whose braking barrier against a non-braking object (obstacle,
            passive agent) is below this is pinned, and its neighbours take
            more of their pairs' rows. 0 (the default): the even split.
        pin_share: The largest part of the room a fully pinned agent hands
            to a free neighbour, in [0, 1].
    """

    alpha_vo: float = 100.0
    alpha_c: float = 10.0
    k_u: float = 1.0
    k_vo: float = 1000.0
    v_pref: float = 1.0
    v_max: float = 2.0
    u_max: float = 1.0
    p_gain: float = 1.0
    d_gain: float = 0.5
    goal_tolerance: float = 0.5
    inflation: float = 0.1
    t_overlap: float = 0.001
    tcol_horizon: float = math.inf
    input_sides: int = 16
    steer_max: float = 2.0
    wheelbase: float = 1.0
    p_steer: float = 0.2
    p_speed: float = 0.5
    d_speed: float = 0.1
    hard_slack_weight: float = 1.0e6
    sensing_radius: float = math.inf
    guard_fraction: float = 0.5
    discrete_guard: bool = True
    qp_solver: str = "piqp"
    barrier: str = "sampled"
    pin_range: float = 0.0
    pin_share: float = 0.5

    def __post_init__(self) -> None:
        if not isinstance(self.discrete_guard, bool):
            raise ParameterError(
                f"params.discrete_guard: must be true or false, got {self.discrete_guard!r}")
        if self.qp_solver not in QP_SOLVERS:
            raise ParameterError(f"params.qp_solver: unknown solver {self.qp_solver!r} "
                                 f"(valid: {', '.join(QP_SOLVERS)})")
        if self.barrier not in BARRIERS:
            raise ParameterError(f"params.barrier: unknown barrier {self.barrier!r} "
                                 f"(valid: {', '.join(BARRIERS)})")
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in ("discrete_guard", "qp_solver", "barrier"):
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f"params.{f.name}: must be a number, got {value!r}")
            if math.isnan(value):
                raise ParameterError(f"params.{f.name}: must be a number, got NaN")
            if f.type == "float" and not isinstance(value, float):
                # An integer written in a scene (alpha_vo = 100) is stored as a
                # float: the arrays built from Params then have one dtype (and
                # the compiled kernels one signature).
                object.__setattr__(self, f.name, float(value))
        positive = ("alpha_vo", "alpha_c", "k_u", "v_max", "u_max", "goal_tolerance",
                    "t_overlap", "tcol_horizon", "steer_max", "wheelbase",
                    "hard_slack_weight", "sensing_radius")
        for name in positive:
            if not getattr(self, name) > 0:
                raise ParameterError(f"params.{name}: must be > 0, got {getattr(self, name)!r}")
            if math.isinf(getattr(self, name)) and name not in ("tcol_horizon", "sensing_radius"):
                raise ParameterError(f"params.{name}: must be finite, got {getattr(self, name)!r}")
        for name in ("k_vo", "v_pref", "p_gain", "d_gain", "inflation", "p_steer", "p_speed",
                     "d_speed", "pin_range"):
            value = getattr(self, name)
            if value < 0 or math.isinf(value):
                raise ParameterError(f"params.{name}: must be finite and >= 0, got {value!r}")
        if not 0.0 <= self.pin_share <= 1.0:
            raise ParameterError(f"params.pin_share: must be in [0, 1], got {self.pin_share!r}")
        if not 0.0 <= self.guard_fraction <= 1.0:
            raise ParameterError(
                f"params.guard_fraction: must be in [0, 1], got {self.guard_fraction!r}")
        if self.v_pref > self.v_max:
            raise ParameterError(
                f"params.v_pref: must be <= v_max ({self.v_max}), got {self.v_pref}")
        if int(self.input_sides) != self.input_sides or self.input_sides < 4:
            raise ParameterError(
                f"params.input_sides: must be an integer >= 4, got {self.input_sides!r}")

    def replace(self, **changes: Any) -> "Params":
        """Return a copy with some fields changed (validated)."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def names(cls) -> list[str]:
        return [f.name for f in fields(cls)]

    @classmethod
    def from_mapping(cls, base: "Params", overrides: Mapping[str, Any],
                     where: str = "params") -> "Params":
        """Apply a ``[params]`` table to ``base``; unknown keys are errors."""
        valid = set(cls.names())
        for key in overrides:
            if key not in valid:
                raise ParameterError(
                    f"{where}.{key}: unknown parameter (valid: {', '.join(sorted(valid))})")
        values = dict(overrides)
        if "input_sides" in values and isinstance(values["input_sides"], float) \
                and values["input_sides"].is_integer():
            values["input_sides"] = int(values["input_sides"])
        return dataclasses.replace(base, **values)
