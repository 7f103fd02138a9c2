"""A plan's headline numbers as one typed record: :class:`PlanSummary`, the ``summary.json`` of a
plan folder.

:meth:`Plan.summary() <decoupled_rrr.planning.Plan.summary>` makes it, :meth:`PlanSummary.as_dict`
is what ``summary.json`` holds, and :meth:`PlanSummary.from_dict` reads that back (a folder written
by an earlier version may lack a key: it takes its default). Each field's unit and meaning are in
its metadata; :data:`SUMMARY_KEYS` derives the rows of the units table (``docs/conventions.md``)
from them, with the rows of the nested objects (``crossings``, ``limits``, ``spin``, ``optimiser``),
so that a new field has its unit in the file's ``"units"`` as soon as it has one in its metadata.

Examples
--------
>>> s = PlanSummary(method="crossing", duration=1.5, peak_tau=[8.07, 18.4, 12.3])
>>> s.peak_tau[1], s.as_dict()["duration"]
(18.4, 1.5)
>>> PlanSummary.from_dict({"method": "crossing", "peak_tau": [1.0, None, 2.0], "unbounded": True}).peak_tau
[1.0, inf, 2.0]
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, TypeGuard

import numpy as np

from ..errors import InputError
from ..io.columns import Quantity
from ..io.units import dataclass_keys

if TYPE_CHECKING:  # the planner's module, imported when a summary is read back (start-up stays fast)
    from .fivebar import Crossing

__all__ = ["PlanSummary", "SUMMARY_KEYS", "SUMMARY_FILE", "read_value"]

SUMMARY_FILE = "plan summary.json"
"""Where the keys of :data:`SUMMARY_KEYS` are written (the units table's last column)."""


def _q(unit: str, meaning: str, equation: str = "") -> dict[str, str]:
    return {"unit": unit, "meaning": meaning, "equation": equation}


@dataclass(frozen=True)
class PlanSummary:
    """What ``summary.json`` says of a plan (SI units, radians): one attribute per key.

    Attributes
    ----------
    method : str
        ``polynomial`` (Case 1), ``crossing`` (Case 2) or ``optimal``.
    duration : float
        Motion duration T (s).
    turns : float
        Signed platform turns.
    samples : int
        Rows of ``trajectory.csv``.
    singular_times, singular_phi, singular_phi_deg : list of float, length k
        Instants (s) and angles (rad, and deg) of the orientation singularities met (Eq. 9).
    peak_tau : list of float, length 3
        max |tau_i| (N m); ``inf`` (null in JSON) for an actuator whose torque is unbounded.
    unbounded : bool
        tau is infinite at a singular instant (Case 1).
    pole_coefficient_Nms : list of list of float, shape (k, 3), or None
        c of |tau_i| ~ c / |t - t_s| at each Type 2 crossing (N m s); only for an unbounded plan.
    max_condition_residual : float
        Largest |t_s^T w_p| at the crossings (N m; N for the five-bar's).
    planning_seconds : float
        Wall time of the planning (s).
    optimiser, limits, spin : dict
        The optimiser's report, the ``[limits]`` checked, a spin's period and speeds (each empty
        when it does not apply; their keys are in :data:`SUMMARY_KEYS`).
    crossing_speeds : list of float
        |phid| at each crossing (rad/s).
    sensors_needed : list of str
        ``["actuators"]`` or ``["actuators", "platform"]`` (docs/control.md).
    crossings : list of Crossing
        Each Type 2 crossing, leg 3's and the five-bar's, in time order (written as
        :meth:`~decoupled_rrr.planning.fivebar.Crossing.summary` gives it).
    """

    method: str = field(
        default="", metadata=_q("", "planning method: polynomial (Case 1), crossing (Case 2), optimal")
    )
    duration: float = field(default=0.0, metadata=_q("s", "motion duration T"))
    turns: float = field(default=0.0, metadata=_q("1", "signed platform turns (negative: clockwise)"))
    samples: int = field(
        default=0, metadata=_q("1", "rows of trajectory.csv (uniform samples plus the singular instants)")
    )
    singular_times: list[float] = field(
        default_factory=list, metadata=_q("s", "instants of the orientation singularities met", "Eq. 9")
    )
    singular_phi: list[float] = field(default_factory=list, metadata=_q("rad", "phi at those instants"))
    singular_phi_deg: list[float] = field(
        default_factory=list, metadata=_q("deg", "the same in degrees, for reading")
    )
    peak_tau: list[float] = field(
        default_factory=lambda: [0.0, 0.0, 0.0],
        metadata=_q(
            "N m", "max |tau_i| per actuator; null for an actuator whose torque is unbounded", "Eq. 3"
        ),
    )
    unbounded: bool = field(
        default=False, metadata=_q("", "true when tau is infinite at a singular instant (Case 1)")
    )
    pole_coefficient_Nms: list[list[float]] | None = field(
        default=None,
        metadata=_q(
            "N m s",
            "c of |tau_i| ~ c / |t - t_s| at each Type 2 crossing of crossings (k, 3); only when unbounded",
            "Eqs. 3, 5",
        ),
    )
    max_condition_residual: float = field(
        default=0.0, metadata=_q("N m", "largest |t_s^T w_p| at the crossings", "Eqs. 5-6")
    )
    planning_seconds: float = field(default=0.0, metadata=_q("s", "wall time of the planning"))
    optimiser: dict = field(
        default_factory=dict, metadata=_q("", "the optimiser's report (empty unless method = optimal)")
    )
    limits: dict = field(
        default_factory=dict, metadata=_q("", "the [limits] of the spec checked (empty without one)")
    )
    spin: dict = field(
        default_factory=dict, metadata=_q("", "a spin's period and speeds (empty unless [phi] spin = true)")
    )
    crossing_speeds: list[float] = field(
        default_factory=list, metadata=_q("rad/s", "|phid| at each crossing")
    )
    sensors_needed: list[str] = field(
        default_factory=list,
        metadata=_q("", "sensors a digital controller needs for these crossings (docs/control.md)"),
    )
    crossings: list[Crossing] = field(
        default_factory=list, metadata=_q("", "every Type 2 crossing of the plan, in time order")
    )

    def as_dict(self) -> dict[str, Any]:
        """The content of ``summary.json``, in field order (``pole_coefficient_Nms`` only when set)."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        if out["pole_coefficient_Nms"] is None:
            del out["pole_coefficient_Nms"]
        out["crossings"] = [c.summary() for c in self.crossings]
        return out

    @classmethod
    def from_dict(cls, data: dict, where: str = "summary.json") -> PlanSummary:
        """The summary of a ``summary.json`` object (``where`` names the file in errors).

        A missing key takes its default (a folder of an earlier version), an unknown one (a
        ``simulation`` entry, ``units``) is ignored, null in a list of numbers reads as ``inf``.
        Raises :class:`InputError` naming the file and the key for a value of the wrong type.
        """
        if not isinstance(data, dict):
            raise InputError(f"{where} must hold a JSON object")
        from .fivebar import Crossing

        hints = typing.get_type_hints(cls, localns={"Crossing": Crossing})
        values = {}
        for f in dataclasses.fields(cls):
            if f.name in data:
                values[f.name] = read_value(data[f.name], hints[f.name], f"{where}: {f.name}")
        return cls(**values)


def _crossing(value: Any, what: str) -> Crossing:
    """A :class:`Crossing` from its summary.json object (``kind`` and ``time`` required; the rest,
    missing in a folder of an earlier version, NaN)."""
    if not (isinstance(value, dict) and _number(value.get("time")) and isinstance(value.get("kind"), str)):
        raise InputError(f"{what} must be a list of objects with a kind and a numeric time")
    nan3 = [math.nan] * 3

    def number(key: str) -> float:
        v = value.get(key)
        return float(v) if _number(v) else math.nan

    def vector(key: str) -> np.ndarray:
        v = value.get(key, nan3)
        if not (isinstance(v, list) and len(v) == 3 and all(x is None or _number(x) for x in v)):
            raise InputError(f"{what}.{key} must be a list of 3 numbers, got {v!r}")
        return np.array([math.nan if x is None else float(x) for x in v])

    modes = value.get("modes", [])
    if not (isinstance(modes, list) and all(_number(m) for m in modes)):
        raise InputError(f"{what}.modes must be a list of numbers, got {modes!r}")
    from .fivebar import Crossing

    return Crossing(
        kind=value["kind"],
        time=float(value["time"]),
        pose=vector("pose"),
        t_s=vector("t_s"),
        speed=number("speed"),
        residual=number("residual"),
        modes=tuple(int(m) for m in modes),
    )


def _number(v: Any) -> TypeGuard[float]:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def read_value(value: Any, kind: Any, what: str) -> Any:
    """``value`` of a JSON file checked against a summary field's type (str, int, float, bool, dict, list of
    them, or None for an optional field); InputError in one line otherwise."""
    if isinstance(kind, types.UnionType):  # X | None
        if value is None:
            return None
        kind = next(k for k in typing.get_args(kind) if k is not type(None))
    origin, args = typing.get_origin(kind), typing.get_args(kind)
    if origin is list:
        item = args[0]
        if item is float:
            if not isinstance(value, list) or not all(v is None or _number(v) for v in value):
                raise InputError(f"{what} must be a list of numbers, got {value!r}")
            return [math.inf if v is None else float(v) for v in value]
        if getattr(item, "__qualname__", "") == "Crossing":  # planning.fivebar.Crossing
            if not isinstance(value, list):
                raise InputError(f"{what} must be a list of objects with a kind and a numeric time")
            return [_crossing(c, what) for c in value]
        if not isinstance(value, list):
            raise InputError(f"{what} must be a list, got {value!r}")
        return [read_value(v, item, f"{what}[{k}]") for k, v in enumerate(value)]
    ok = {
        float: _number(value),
        int: _number(value) and math.isfinite(value) and float(value).is_integer(),
        bool: isinstance(value, bool),
        str: isinstance(value, str),
        dict: isinstance(value, dict),
    }[kind]
    if not ok:
        raise InputError(f"{what} must be {_NAMES[kind]}, got {value!r}")
    return kind(value)


_NAMES = {float: "a number", int: "a whole number", bool: "true or false", str: "a string", dict: "an object"}


def _keys(rows: list[tuple[str, ...]]) -> tuple[Quantity, ...]:
    return tuple(Quantity(r[0], r[1], r[2], r[3] if len(r) > 3 else "", "", SUMMARY_FILE) for r in rows)


SUMMARY_KEYS: tuple[Quantity, ...] = (
    *dataclass_keys("", PlanSummary, SUMMARY_FILE),
    *_keys(
        [
            ("crossings.kind", "", 'its kind: "leg 3" (orientation) or "five-bar"'),
            ("crossings.time", "s", "its instant"),
            ("crossings.pose", "m, m, rad", "x = [x, y, phi] there"),
            (
                "crossings.t_s",
                "1, 1, 1 (leg 3); 1, 1, rad/m (five-bar)",
                "the uncontrollable twist t_s (kernel of A)",
                "Eq. 5",
            ),
            (
                "crossings.speed",
                "rad/s (leg 3); m/s (five-bar)",
                "speed along t_s: phid, or C's speed along n",
            ),
            (
                "crossings.residual",
                "N m (leg 3); N (five-bar)",
                "t_s^T w_p, 0 where the crossing condition holds",
                "Eqs. 5-6",
            ),
            ("crossings.modes", "1", "the assembly mode that flips (sigma or mu), just before and after"),
            ("units", "", "this table's unit of each numeric value, by dotted path"),
            ("limits.tau_max", "N m", "[limits] tau_max of the spec"),
            ("limits.tau_ok", "", "peak |tau| within tau_max"),
            ("limits.qd_max", "rad/s", "[limits] qd_max of the spec"),
            ("limits.qd_peak", "rad/s", "max |qd1i| per actuator"),
            ("limits.qd_ok", "", "qd_peak within qd_max"),
            ("spin.period", "s", "a spin's period (one turn)"),
            ("spin.periods", "1", "periods of a spin"),
            ("spin.mean_speed", "rad/s", "a spin's mean phid"),
            ("spin.end_speed", "rad/s", "phid at a period's ends"),
            ("optimiser.evaluations", "1", "objective evaluations"),
            ("optimiser.evaluations_per_second", "1/s", "their rate"),
            ("optimiser.objective", "", "what is minimised"),
            ("optimiser.objective_start", "N m", "objective of the crossing plan (the start)"),
            ("optimiser.objective_end", "N m", "objective of the optimised plan"),
            (
                "optimiser.crossing_plan_peak_tau",
                "N m",
                "peak |tau_i| of the crossing plan of the same motion",
            ),
            ("optimiser.crossing_times", "s", "optimised crossing instants", "Eq. 9"),
            (
                "optimiser.crossing_rates",
                "1/s",
                "optimised crossing rates (phid at a crossing / segment angle)",
            ),
            ("optimiser.parameters", "1", "free parameters"),
            ("optimiser.segments_evaluated", "1", "segments of the law evaluated"),
            ("optimiser.grid_samples", "1", "samples per objective evaluation"),
            ("optimiser.converged", "", "the optimiser's own verdict"),
            ("optimiser.end_speed", "rad/s", "optimised phid at a spin period's ends"),
            ("spin.optimiser.*", "", "for a spin: the optimiser.* keys above, on the period"),
        ]
    ),
)
"""The keys of a plan's ``summary.json`` with their units: :class:`PlanSummary`'s fields (from their
metadata), then those of its nested objects."""
