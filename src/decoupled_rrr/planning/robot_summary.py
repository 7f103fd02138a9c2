"""A robot plan's headline numbers as one typed record,
:class:`~decoupled_rrr.planning.robot_summary.RobotPlanSummary`: the ``summary.json`` of a robot
plan folder (``decoupled-rrr plan --robot FILE``).

:meth:`RobotPlan.summary() <decoupled_rrr.planning.robot_plans.RobotPlan.summary>` makes it,
:meth:`RobotPlanSummary.as_dict` is what ``summary.json`` holds and :meth:`RobotPlanSummary.from_dict`
reads it back, as :class:`~decoupled_rrr.planning.summary.PlanSummary` does for the paper's plans.
Each field's unit and meaning are in its metadata; :data:`SUMMARY_UNITS` (the file's ``"units"``)
derives from them (:func:`~decoupled_rrr.io.units.dataclass_keys`, which refuses a field without
a unit), with the units of a crossing's keys (:data:`CROSSING_UNITS`).

Examples
--------
>>> s = RobotPlanSummary(robot="scherbot", duration=1.5, peak_effort=[1.43, None])
>>> s.as_dict()["peak_effort"], "speed_peak" in s.as_dict(), SUMMARY_UNITS["duration"]
([1.43, None], False, 's')
"""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InputError
from ..io.units import dataclass_keys
from .laws import PhiLaw, PiecewisePolynomial
from .summary import read_value

__all__ = [
    "RobotPlanSummary",
    "summary_units",
    "SUMMARY_UNITS",
    "CROSSING_UNITS",
    "LAW_FORMS",
    "law_fields",
    "law_of",
]

_EFFORT = "N m (N for a prismatic actuator)"
_SPEED = "rad/s (m/s for a prismatic actuator)"


def _q(unit: str, meaning: str) -> dict[str, str]:
    return {"unit": unit, "meaning": meaning}


def _optional(unit: str, meaning: str) -> Any:
    """A field written only when set (None: left out of ``summary.json``)."""
    return field(default=None, metadata={**_q(unit, meaning), "optional": True})


@dataclass(frozen=True)
class RobotPlanSummary:
    """What a robot plan's ``summary.json`` says (SI units, radians): one attribute per key, in the
    file's order.

    Attributes
    ----------
    robot, method, objective : str
        The robot's name, the method (``"time"`` for the shortest duration) and the objective.
    duration : float
        s.
    samples : int
        Rows of ``trajectory.csv``.
    unbounded : bool
    peak_effort, peak_times, effort_limit : list of float, length d
        max |tau_i| (N m or N; None where unbounded), its instants (s), the limits (None: none).
    speed_peak, speed_limit : list of float, length d, or None
        max |qd_a,i| and its limit (rad/s or m/s), for ``objective = "time"`` only.
    within_limits : bool
    max_relative_residual : float
        The largest |t_s^T w| / |Q| over the crossings.
    crossings : list of dict
        :meth:`RobotCrossing.summary <decoupled_rrr.planning.robot_plans.RobotCrossing.summary>` of each.
    knots, angle_knots : list of float
        The law's knot instants (s); the angle's own law's, with ``[angle] law = "own"`` only.
    law_form, angle_law_form : str
        How each law's pieces are held (:data:`LAW_FORMS`): ``"power"`` (the planning package's
        :class:`~decoupled_rrr.planning.laws.PiecewisePolynomial`, the Hermite laws) or ``"ppoly"``
        (scipy's ``PPoly``, the time-optimal law); the angle's with its own law only.
    law_coefficients, angle_law_coefficients : list of list of float, shape (k + 1, K)
        The laws' coefficients in scipy's ``PPoly`` layout on the K pieces between the knots: row m
        multiplies (t - knot_j)^(k - m) (1/s^(k - m)); with the knots and the form they give back
        the law exactly (:func:`law_fields`, :func:`law_of`).
    planning_seconds : float
    optimiser : dict
        The optimiser's (or the time-optimal planner's) report.
    """

    robot: str = field(default="", metadata=_q("", "the robot's name (its file's)"))
    method: str = field(
        default="", metadata=_q("", "polynomial, crossing, optimal, or time (the shortest duration)")
    )
    objective: str = field(default="", metadata=_q("", "what the plan minimises (effort or time)"))
    duration: float = field(default=0.0, metadata=_q("s", "motion duration T"))
    # samples and max_relative_residual: numbers the file's "units" has never listed (unit "1" would add them)
    samples: int = field(default=0, metadata=_q("", "rows of trajectory.csv"))
    unbounded: bool = field(
        default=False, metadata=_q("", "an effort is infinite (a crossing without condition)")
    )
    peak_effort: list[float | None] = field(
        default_factory=list, metadata=_q(_EFFORT, "max |tau_i| per actuator")
    )
    peak_times: list[float] = field(default_factory=list, metadata=_q("s", "the instants of those peaks"))
    effort_limit: list[float | None] = field(
        default_factory=list, metadata=_q(_EFFORT, "the effort limits checked")
    )
    speed_peak: list[float | None] | None = _optional(_SPEED, "max |qd_a,i| per actuator (objective = time)")
    speed_limit: list[float | None] | None = _optional(_SPEED, "the speed limits held (objective = time)")
    within_limits: bool = field(default=False, metadata=_q("", "the peaks are within their limits"))
    max_relative_residual: float = field(
        default=0.0, metadata=_q("", "largest |t_s^T w| / |Q| over the crossings")
    )
    crossings: list[dict] = field(
        default_factory=list, metadata=_q("", "each Type 2 crossing, in time order")
    )
    knots: list[float] = field(default_factory=list, metadata=_q("s", "the time law's knot instants"))
    angle_knots: list[float] | None = _optional("s", "the angle's own law's knot instants")
    law_form: str = field(default="", metadata=_q("", "how the law's pieces are held: power or ppoly"))
    law_coefficients: list[list[float]] = field(
        default_factory=list,
        metadata=_q(
            "1/s^(k - m)", "the law's coefficients (k + 1, K), PPoly layout: row m of (t - t_j)^(k - m)"
        ),
    )
    angle_law_form: str | None = _optional("", "how the angle's own law's pieces are held")
    angle_law_coefficients: list[list[float]] | None = _optional(
        "1/s^(k - m)", "the angle's own law's coefficients, as law_coefficients"
    )
    planning_seconds: float = field(default=0.0, metadata=_q("s", "wall time of the planning"))
    optimiser: dict = field(default_factory=dict, metadata=_q("", "the optimiser's report"))

    def as_dict(self) -> dict[str, Any]:
        """The content of ``summary.json`` (less its kind and units), in field order; an optional
        field (``speed_peak``, ``speed_limit``, ``angle_knots``) only when set."""
        return {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if not (f.metadata.get("optional") and getattr(self, f.name) is None)
        }

    @classmethod
    def from_dict(cls, data: dict, where: str = "summary.json") -> RobotPlanSummary:
        """The summary of a ``summary.json`` object (``where`` names the file in errors): a missing
        key takes its default, an unknown one (``kind``, ``units``) is ignored, null in a list of
        numbers reads as ``inf``; :class:`InputError` naming the file and the key for a value of the
        wrong type."""
        if not isinstance(data, dict):
            raise InputError(f"{where} must hold a JSON object")
        hints = typing.get_type_hints(cls)
        values = {
            f.name: read_value(data[f.name], hints[f.name], f"{where}: {f.name}")
            for f in dataclasses.fields(cls)
            if f.name in data
        }
        return cls(**values)


CROSSING_UNITS = {
    "crossings.time": "s",
    "crossings.sigma": "1 (path parameter)",
    "crossings.x": "m, m, rad",
    "crossings.speed": "1/s (d sigma / dt)",
    "crossings.residual": "N m (t_s^T w = v_p^T Q_p)",
    "crossings.relative_residual": "1 (over |Q|)",
    "crossings.tau": _EFFORT,
}
"""The units of a crossing's keys (:meth:`~decoupled_rrr.planning.robot_plans.RobotCrossing.summary`)."""


def summary_units(cls: type = RobotPlanSummary) -> dict[str, str]:
    """{key: unit} of a robot plan's summary.json: the fields of ``cls`` (:class:`RobotPlanSummary`
    or a subclass) with a unit, from their metadata, then :data:`CROSSING_UNITS`. Raises TypeError
    for a field without a unit and meaning in its metadata
    (:func:`~decoupled_rrr.io.units.dataclass_keys`)."""
    rows = dataclass_keys("", cls, "robot plan summary.json")
    return {**{q.name: q.unit for q in rows if q.unit}, **CROSSING_UNITS}


SUMMARY_UNITS: dict[str, str] = summary_units()
"""The units of a robot plan's summary.json (written in it as ``"units"``): :class:`RobotPlanSummary`'s
fields with a unit (from their metadata), then a crossing's keys."""


LAW_FORMS = ("power", "ppoly")
"""How a robot plan's law is held: the planning package's
:class:`~decoupled_rrr.planning.laws.PiecewisePolynomial` (``"power"``) or scipy's ``PPoly``
(``"ppoly"``); both in the ``PPoly`` layout, their values differ by an ulp, so the form is kept."""


def law_fields(law: PhiLaw) -> tuple[str, list[list[float]]]:
    """(form, coefficients (k + 1, K)) of a law for :class:`RobotPlanSummary` (``law_form``,
    ``law_coefficients``): the pieces as held, the knots being the law's ``knots``."""
    form = "power" if isinstance(law.poly, PiecewisePolynomial) else "ppoly"
    if form == "ppoly" and type(law.poly).__name__ != "PPoly":
        raise TypeError(
            f"a robot plan's law is a PiecewisePolynomial or a PPoly, not {type(law.poly).__name__}"
        )
    return form, law.poly.c.tolist()


def law_of(
    form: str | None,
    knots: list[float] | None,
    coefficients: list[list[float]] | None,
    where: str,
    prefix: str = "",
) -> PhiLaw:
    """The law of a summary's ``form``, ``knots`` (K + 1,) (s) and ``coefficients`` (k + 1, K), as
    :func:`law_fields` gave them: the same pieces, so the same values bit for bit. ``where`` names
    the file, ``prefix`` the law (``""``: ``law_form``, ``knots``, ...; ``"angle_"``: the angle's own
    law's keys). :class:`InputError` in one line naming the file and the key for a missing key (an
    older folder), an unknown form, knots that do not increase, coefficients of the wrong shape or
    not finite."""
    for key, value in (("law_form", form), ("law_coefficients", coefficients), ("knots", knots)):
        if value is None:
            raise InputError(
                f"{where}: missing key {prefix + key!r} (a robot plan folder written before the law was "
                "kept; plan it again with decoupled-rrr plan --robot)"
            )
    assert form is not None and knots is not None and coefficients is not None
    if form not in LAW_FORMS:
        raise InputError(f"{where}: {prefix}law_form must be one of {list(LAW_FORMS)}, got {form!r}")
    x = np.asarray(knots, dtype=float)
    if len(x) < 2 or not np.all(np.isfinite(x)) or not np.all(np.diff(x) > 0):
        raise InputError(f"{where}: {prefix}knots must be two or more increasing finite instants (s)")
    rows = sorted({len(r) for r in coefficients})
    if not coefficients or rows != [len(x) - 1]:
        raise InputError(
            f"{where}: {prefix}law_coefficients must be rows of {len(x) - 1} numbers (one per piece "
            f"between the {len(x)} knots), got {len(coefficients)} row(s) of {rows}"
        )
    c = np.asarray(coefficients, dtype=float)
    if not np.all(np.isfinite(c)):
        raise InputError(f"{where}: {prefix}law_coefficients must be finite numbers (null or inf found)")
    if form == "power":
        return PhiLaw(PiecewisePolynomial(c, x), x)
    from scipy.interpolate import PPoly  # lazily: scipy.interpolate's import is slow

    return PhiLaw(PPoly(c, x), x)
