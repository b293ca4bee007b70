"""Parameters, split by who reads them, composed into one scene table.

Each owner's parameters are one frozen dataclass (a *section*) that
validates its own fields:

=====================  ==========================================================
section                read by
=====================  ==========================================================
:class:`CbfVoGains`    the CBF-VO controller's rows (:mod:`mjcbf.controllers.cbfvo`)
:class:`QpSettings`    who solves the QPs, the fallback, neighbour culling
:class:`Limits`        every vehicle's input and speed rows
:class:`Task`          every reference law and the goal test
:class:`PdReference`   the point-mass reference law (double integrators, quadrotor)
:class:`CarModel`      the cars' steering geometry
:class:`CarReference`  the cars' reference law
=====================  ==========================================================

A scene's ``[params]`` table (and an agent's ``params``) sets any of them by
name: :class:`Params` is the composition of every section, flat, so that
``params.alpha_c`` and ``--set params.alpha_c=5`` need no section prefix.
An owner takes its typed view with :meth:`Params.section`, and
:attr:`Vehicle.param_sections <mjcbf.vehicles.Vehicle.param_sections>` and the
controllers' ``param_sections`` say which sections each one reads.
Defaults are the authors' double-integrator configuration (reference notes,
section 2); vehicles may override them (a car has other speed and input
limits), and a scene's ``[params]`` table overrides both.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields
from typing import Any, ClassVar, Mapping, TypeVar

from .errors import ParameterError


QP_SOLVERS = ("piqp", "exact")
"""Values of ``params.qp_solver``."""

BARRIERS = ("sampled", "continuous", "stopping")
"""Values of ``params.barrier``."""

MIXED_PAIRS = ("shared", "whole")
"""Values of ``params.mixed_pairs``."""

CONFLICT_FALLBACKS = ("agent", "cluster")
"""Values of ``params.conflict_fallback``."""

_CHOICES = {"qp_solver": QP_SOLVERS, "barrier": BARRIERS, "mixed_pairs": MIXED_PAIRS,
            "conflict_fallback": CONFLICT_FALLBACKS}
_FLAGS = ("discrete_guard", "joint_conflicts")


class _Section:
    """Validation shared by every section: numbers are finite where they must
    be, integers written for float fields are stored as floats (one dtype per
    parameter array, one signature per compiled kernel)."""

    owner: ClassVar[str] = ""
    positive: ClassVar[tuple[str, ...]] = ()      # > 0 (and finite unless in may_be_inf)
    may_be_inf: ClassVar[tuple[str, ...]] = ()
    non_negative: ClassVar[tuple[str, ...]] = ()  # finite and >= 0

    def __post_init__(self) -> None:
        self._check_section()

    def _check_fields(self, names: tuple[str, ...]) -> None:
        types = {f.name: f.type for f in fields(self)}  # type: ignore[arg-type]
        for name in names:
            value = getattr(self, name)
            if name in _FLAGS:
                if not isinstance(value, bool):
                    raise ParameterError(f"params.{name}: must be true or false, got {value!r}")
                continue
            if name in _CHOICES:
                if value not in _CHOICES[name]:
                    what = "solver" if name == "qp_solver" else name
                    raise ParameterError(f"params.{name}: unknown {what} {value!r} "
                                         f"(valid: {', '.join(_CHOICES[name])})")
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f"params.{name}: must be a number, got {value!r}")
            if math.isnan(value):
                raise ParameterError(f"params.{name}: must be a number, got NaN")
            if types[name] == "float" and not isinstance(value, float):
                object.__setattr__(self, name, float(value))

    def _check_section(self, cls: type | None = None) -> None:
        cls = cls or type(self)
        own = tuple(f.name for f in fields(cls))  # type: ignore[arg-type]
        # Choices and flags first: their messages name the value, not "number".
        self._check_fields(tuple(n for n in own if n in _CHOICES or n in _FLAGS))
        self._check_fields(tuple(n for n in own if n not in _CHOICES and n not in _FLAGS))
        for name in cls.positive:
            value = getattr(self, name)
            if not value > 0:
                raise ParameterError(f"params.{name}: must be > 0, got {value!r}")
            if math.isinf(value) and name not in cls.may_be_inf:
                raise ParameterError(f"params.{name}: must be finite, got {value!r}")
        for name in cls.non_negative:
            value = getattr(self, name)
            if value < 0 or math.isinf(value):
                raise ParameterError(f"params.{name}: must be finite and >= 0, got {value!r}")
        extra = getattr(cls, "_extra_checks", None)
        if extra is not None:
            extra(self)


@dataclass(frozen=True)
class CbfVoGains(_Section):
    """The CBF-VO QP's gains and barrier (:mod:`mjcbf.controllers.cbfvo`).

    Attributes:
        alpha_vo: Class-K gain of the VO guidance row, in [1/s].
        alpha_c: Class-K gain of the braking CBF row, in [1/s].
        k_u: Weight of the reference-tracking term (dimensionless).
        k_vo: Weight of the VO slack term (dimensionless).
        inflation: Radii are inflated by this fraction inside the controller
            only (the paper's 10 % geometric tolerance).
        t_overlap: Time to collision used when inflated discs already
            overlap, in [s] (the authors' 0.001).
        tcol_horizon: Conflicts predicted further ahead than this are ignored
            by the VO term, in [s]. ``inf`` (the paper) keeps all of them.
        guard_fraction: Where the discrete-time guard row holds the next-step
            distance: at the true sum of radii plus this fraction of the
            inflation margin (0: true contact, 1: inflated sum). See
            :mod:`mjcbf.controllers.cbfvo`.
        discrete_guard: Add the guard row (``False`` gives the paper's QP
            exactly).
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
            On the cars (``bicycle``, ``ackermann``; their default is
            ``"continuous"``) ``"sampled"`` gives the kinematic bicycle's
            sampled-data row instead (:mod:`mjcbf.barriers.bicycle`:
            ``h = d - delta - sigma(v_i) - sigma(v_j)``, exact for one
            zero-order-hold step, no guard row; ``docs/safety.md``).
        mixed_pairs: A pair of a double-integrator disc and a kinematic-bicycle
            car, both with ``barrier = "sampled"``. ``"shared"`` (the
            default): one barrier both keep,
            ``h = d - delta - sigma_car - sigma_disc``, each taking half of its
            decay (:mod:`mjcbf.barriers.mixed`; a guarantee while both QPs
            are solved). ``"whole"``: each takes the pair whole against the
            other at constant velocity (no guarantee: neither does).
        pin_range: Uneven split of the sampled row between two controlled
            agents (:mod:`mjcbf.controllers.cbfvo.pinning`), in [m]: an agent
            whose braking barrier against a non-braking object (obstacle,
            passive agent) is below this is pinned, and its neighbours take
            more of their pairs' rows. 0 (the default): the even split.
        pin_share: The largest part of the room a fully pinned agent hands
            to a free neighbour, in [0, 1].
    """

    owner: ClassVar[str] = "the CBF-VO controller's rows"
    positive: ClassVar[tuple[str, ...]] = ("alpha_vo", "alpha_c", "k_u", "t_overlap",
                                           "tcol_horizon")
    may_be_inf: ClassVar[tuple[str, ...]] = ("tcol_horizon",)
    non_negative: ClassVar[tuple[str, ...]] = ("k_vo", "inflation", "pin_range")

    alpha_vo: float = 100.0
    alpha_c: float = 10.0
    k_u: float = 1.0
    k_vo: float = 1000.0
    inflation: float = 0.1
    t_overlap: float = 0.001
    tcol_horizon: float = math.inf
    guard_fraction: float = 0.5
    discrete_guard: bool = True
    barrier: str = "sampled"
    mixed_pairs: str = "shared"
    pin_range: float = 0.0
    pin_share: float = 0.5

    def _extra_checks(self) -> None:
        if not 0.0 <= self.pin_share <= 1.0:
            raise ParameterError(f"params.pin_share: must be in [0, 1], got {self.pin_share!r}")
        if not 0.0 <= self.guard_fraction <= 1.0:
            raise ParameterError(
                f"params.guard_fraction: must be in [0, 1], got {self.guard_fraction!r}")


@dataclass(frozen=True)
class QpSettings(_Section):
    """Who solves the QPs, what the fallback costs, which pairs are built
    (:mod:`mjcbf.qp`, :mod:`mjcbf.controllers.cbfvo.fallback`,
    :mod:`mjcbf.controllers.cbfvo.neighbours`).

    Attributes:
        qp_solver: Who solves the exact QPs that no shortcut answers:
            ``"piqp"`` (the default) or ``"exact"`` (:mod:`mjcbf.qp.exact`,
            the compiled active-set solver with a KKT certificate on every
            answer; it hands degenerate cases to PIQP, and answers an
            agent's relaxed fallback QP too). One value per scene.
        joint_conflicts: When an agent's QP has no solution, first solve one
            QP over it and its controlled neighbours with their pair rows
            un-split (:mod:`mjcbf.controllers.cbfvo.joint`); the fallback acts
            only where that has none either (sampled rows only).
        conflict_fallback: Where that joint QP has no solution either:
            ``"cluster"`` (the default) grows the cluster by every controlled
            agent joined to it through pair rows and solves it again
            (:func:`mjcbf.controllers.cbfvo.joint.component`), and where that
            fails too answers it by one relaxed QP over its rows, so the
            violation no input can avoid is spread over the members where it
            costs least (:func:`mjcbf.controllers.cbfvo.joint.relaxed`);
            ``"agent"`` (the previous behaviour) does neither and keeps each
            failed agent's own relaxed QP (:mod:`mjcbf.controllers.cbfvo.fallback`).
        hard_slack_weight: Weight of the slack that the fallback QP gives the
            hard rows when the exact QP fails (dimensionless).
        sensing_radius: Objects farther than this (centre distance, in [m])
            get no VO row in an agent's QP. ``inf`` (default) keeps all of them,
            as the paper. Braking rows are never culled by it: they are culled
            only where no admissible input can violate them
            (:func:`mjcbf.controllers.cbfvo.brake_radius`).
    """

    owner: ClassVar[str] = "the QP solver, the fallback and neighbour culling"
    positive: ClassVar[tuple[str, ...]] = ("hard_slack_weight", "sensing_radius")
    may_be_inf: ClassVar[tuple[str, ...]] = ("sensing_radius",)

    qp_solver: str = "piqp"
    joint_conflicts: bool = True
    conflict_fallback: str = "cluster"
    hard_slack_weight: float = 1.0e6
    sensing_radius: float = math.inf


@dataclass(frozen=True)
class Limits(_Section):
    """Every vehicle's input and speed rows (:meth:`mjcbf.vehicles.Vehicle.input_rows`).

    Attributes:
        v_max: Speed limit, in [m/s] (rows on the next-step velocity).
        u_max: Input bound |u| <= u_max, in [m/s^2] (double integrator), and
            the braking deceleration assumed by the braking CBF.
        input_sides: Number of sides of the regular polygon inscribed in the
            input disc |u| <= u_max (and in the speed disc |v| <= v_max) that
            the QP uses as linear rows (4 to 1024: within 5e-6 u_max of it).
    """

    owner: ClassVar[str] = "every vehicle's input and speed rows"
    positive: ClassVar[tuple[str, ...]] = ("v_max", "u_max")

    v_max: float = 2.0
    u_max: float = 1.0
    input_sides: int = 16

    def _extra_checks(self) -> None:
        if int(self.input_sides) != self.input_sides or not 4 <= self.input_sides <= 1024:
            raise ParameterError(f"params.input_sides: must be an integer in [4, 1024], "
                                 f"got {self.input_sides!r}")


@dataclass(frozen=True)
class Task(_Section):
    """The goal: every reference law's cruise speed and the goal test.

    Attributes:
        v_pref: Preferred cruise speed of the reference law, in [m/s]
            (at most ``v_max``).
        goal_tolerance: An agent is at its goal within this distance, in [m].
    """

    owner: ClassVar[str] = "every reference law and the goal test"
    positive: ClassVar[tuple[str, ...]] = ("goal_tolerance",)
    non_negative: ClassVar[tuple[str, ...]] = ("v_pref",)

    v_pref: float = 1.0
    goal_tolerance: float = 0.5


@dataclass(frozen=True)
class PdReference(_Section):
    """The point-mass PD reference law (double integrators, quadrotor).

    Attributes:
        p_gain: Proportional gain of the PD reference law, in [1/s].
        d_gain: Derivative gain of the PD reference law (acts on the change
            of the position error), in [1/s].
    """

    owner: ClassVar[str] = "the point-mass reference law"
    non_negative: ClassVar[tuple[str, ...]] = ("p_gain", "d_gain")

    p_gain: float = 1.0
    d_gain: float = 0.5


@dataclass(frozen=True)
class CarModel(_Section):
    """The cars' steering geometry (bicycle and wheeled car).

    Attributes:
        steer_max: Bound on tan(phi) for car-like vehicles (dimensionless).
        wheelbase: Car wheelbase L, in [m].
    """

    owner: ClassVar[str] = "the cars' steering geometry"
    positive: ClassVar[tuple[str, ...]] = ("steer_max", "wheelbase")

    steer_max: float = 2.0
    wheelbase: float = 1.0


@dataclass(frozen=True)
class CarReference(_Section):
    """The cars' reference law.

    Attributes:
        p_steer: Steering gain of the car reference law (dimensionless).
        p_speed: Speed gain of the car reference law, in [1/s].
        d_speed: Derivative gain on the goal distance of the car law, in [1/s].
    """

    owner: ClassVar[str] = "the cars' reference law"
    non_negative: ClassVar[tuple[str, ...]] = ("p_steer", "p_speed", "d_speed")

    p_steer: float = 0.2
    p_speed: float = 0.5
    d_speed: float = 0.1


SECTIONS: tuple[type[_Section], ...] = (CbfVoGains, QpSettings, Limits, Task, PdReference,
                                        CarModel, CarReference)
"""Every section, in the order :class:`Params` lists their fields."""

METHOD_SECTIONS: tuple[type[_Section], ...] = (CbfVoGains, QpSettings)
"""Sections the methods read (the CBF-VO family all of them; the baselines
some, e.g. ``inflation`` and ``sensing_radius``); the others are read by the
vehicles that list them in ``Vehicle.param_sections``."""

S = TypeVar("S", bound=_Section)


@dataclass(frozen=True)
class Params(CarReference, CarModel, PdReference, Task, Limits, QpSettings, CbfVoGains):
    """Every section's parameters, flat (one ``[params]`` table).

    Each field is documented in its section (:class:`CbfVoGains`,
    :class:`QpSettings`, :class:`Limits`, :class:`Task`,
    :class:`PdReference`, :class:`CarModel`, :class:`CarReference`); a
    section's checks run here too, plus ``v_pref <= v_max`` (across two).
    """

    def __post_init__(self) -> None:
        for cls in SECTIONS:
            self._check_section(cls)
        if self.v_pref > self.v_max:
            raise ParameterError(
                f"params.v_pref: must be <= v_max ({self.v_max}), got {self.v_pref}")

    def section(self, cls: type[S]) -> S:
        """The typed view of one owner: ``params.section(CarModel).wheelbase``."""
        return cls(**{f.name: getattr(self, f.name) for f in fields(cls)})  # type: ignore[arg-type]

    @staticmethod
    def section_of(name: str) -> type[_Section]:
        """The section a parameter belongs to.

        Raises:
            ParameterError: ``params.<name>: unknown parameter (valid: ...)``.
        """
        for cls in SECTIONS:
            if name in {f.name for f in fields(cls)}:  # type: ignore[arg-type]
                return cls
        raise ParameterError(
            f"params.{name}: unknown parameter (valid: {', '.join(sorted(Params.names()))})")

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
