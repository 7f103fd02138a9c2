"""The envelope's grid and statistics: which conditions an envelope runs, and what it found.

:class:`EnvelopeGrid` holds the varied fields of ``[conditions]`` and their values
(:func:`parse_vary` reads ``--vary NAME=V1,V2,...``); :func:`envelope_cells` aggregates the runs per
condition with a one-sided 95 % Clopper-Pearson lower bound on the success probability;
:func:`envelope_limits` finds, per controller and varied field, the most adverse value tried at which
every run still crossed (:data:`ADVERSE` says which way is adverse). The study itself:
:mod:`.crossing_envelope`; its figure: :mod:`.envelope_plots`.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError
from ..simulation.conditions import Conditions
from .stats import clopper_pearson_upper

if TYPE_CHECKING:
    from collections.abc import Iterable, Mapping

    import pandas as pd

__all__ = [
    "ADVERSE",
    "EnvelopeGrid",
    "parse_vary",
    "value_text",
    "sensors_text",
    "envelope_cells",
    "envelope_limits",
    "limits_text",
]

ADVERSE = {
    "rate_hz": (-1, "slowest"),
    "delay_periods": (1, "largest"),
    "encoder_bits": (-1, "coarsest"),
    "sensors": (-1, "fewest"),
    "mass_error": (1, "largest"),
    "inertia_error": (1, "largest"),
    "com_error": (1, "largest"),
    "length_error": (1, "largest"),
    "viscous": (1, "largest"),
    "coulomb": (1, "largest"),
    "ripple": (1, "largest"),
    "torque_factor": (-1, "smallest"),
    "hold": (-1, "shortest"),
    "timestep": (1, "largest"),
}
"""Per field of :class:`~decoupled_rrr.simulation.conditions.Conditions`: the direction in which it makes a
run harder (+1: larger is harder, -1: smaller is; sensors: fewer) and the word for its most adverse
value."""


def sensors_text(sensors) -> str:
    """``actuators+platform``: a sensors tuple as a table cell."""
    return "+".join(s.value for s in sensors)


def value_text(name: str, value) -> str:
    """A value of field ``name`` as a reader writes it (``250``, ``actuators+platform``)."""
    return sensors_text(value) if name == "sensors" else f"{value:g}"


def _severity(name: str, value) -> float:
    """A number that grows as ``value`` of field ``name`` makes a run harder."""
    sign = ADVERSE[name][0]
    return sign * (len(value) if name == "sensors" else float(value))


@dataclass(frozen=True)
class EnvelopeGrid:
    """The varied fields of ``[conditions]`` and the values tried of each.

    Attributes
    ----------
    names : tuple of str
        Fields of :class:`~decoupled_rrr.simulation.conditions.Conditions`, distinct, in the order given (the
        first two are the heat map's x and y).
    values : tuple of tuple
        Each field's values (checked by :class:`~decoupled_rrr.simulation.conditions.Conditions`'s own rules;
        ``sensors`` as tuples of :class:`~decoupled_rrr.simulation.conditions.Sensor`), distinct, in
        the order given.

    Examples
    --------
    >>> g = EnvelopeGrid(("rate_hz", "delay_periods"), ((500.0, 1000.0), (0, 1, 2)))
    >>> len(g), g.combinations()[1]
    (6, {'rate_hz': 500.0, 'delay_periods': 1})
    """

    names: tuple
    values: tuple

    def __post_init__(self):
        names, values = tuple(self.names), tuple(tuple(v) for v in self.values)
        known = [f.name for f in dataclasses.fields(Conditions)]
        if not names or len(names) != len(values):
            raise InputError("an envelope needs at least one varied field, each with its values")
        checked = []
        for name, vals in zip(names, values, strict=True):
            if name not in known:
                raise InputError(
                    f"--vary {name}: not a field of [conditions] (its fields: {', '.join(known)})"
                )
            if names.count(name) > 1:
                raise InputError(f"--vary {name} is given twice; list all its values in one --vary")
            if not vals:
                raise InputError(f"--vary {name}: no value given")
            out = []
            for v in vals:
                try:
                    c = dataclasses.replace(Conditions(), **_alone(name, v))
                except InputError as exc:
                    raise InputError(f"--vary {name}: {v!r} is not a valid value ({exc})") from None
                out.append(getattr(c, name))
            dup = next((v for i, v in enumerate(out) if v in out[:i]), None)
            if dup is not None:
                raise InputError(f"--vary {name}: the value {value_text(name, dup)} is given twice")
            checked.append(tuple(out))
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "values", tuple(checked))

    def __len__(self) -> int:
        return math.prod(len(v) for v in self.values)

    def combinations(self) -> list[dict]:
        """Every condition of the grid as ``{name: value}``, the last field varying fastest."""
        return [dict(zip(self.names, combo, strict=True)) for combo in itertools.product(*self.values)]

    def conditions(self, base: Conditions) -> list[Conditions]:
        """``base`` with each combination's fields replaced; :class:`InputError` naming the
        combination if one is not a valid :class:`~decoupled_rrr.simulation.conditions.Conditions`
        (``rate_hz`` x ``timestep``)."""
        out = []
        for combo in self.combinations():
            try:
                out.append(dataclasses.replace(base, **combo))
            except InputError as exc:
                hint = " (set timestep in the spec's [conditions])" if "timestep" in str(exc) else ""
                raise InputError(f"--vary at {self.text(combo)}: {exc}{hint}") from None
        return out

    @staticmethod
    def text(combo: Mapping) -> str:
        """``rate_hz=500, delay_periods=1``: a combination as a reader writes it."""
        return ", ".join(f"{k}={value_text(k, v)}" for k, v in combo.items())

    def as_dict(self) -> dict:
        """JSON-ready ``{name: [values]}`` (sensors as lists of names)."""
        return {
            n: [[s.value for s in v] if n == "sensors" else v for v in vals]
            for n, vals in zip(self.names, self.values, strict=True)
        }


def _alone(name: str, v) -> dict:
    """``{name: v}`` and, for the fields checked together (``rate_hz * timestep`` divides 1, ``hold``
    in periods), values of the others that let ``v`` be checked on its own; a combination is
    checked against the spec's conditions by :meth:`EnvelopeGrid.conditions`."""
    number = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0
    if name == "rate_hz" and number:
        return {name: v, "timestep": 1.0 / (v * max(1, math.ceil(100.0 / v))), "hold": 0.0}
    if name == "timestep" and number and v <= 0.01:
        return {name: v, "rate_hz": 1.0 / v, "hold": 0.0}
    return {name: v}


_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")


def parse_vary(texts: Iterable[str]) -> EnvelopeGrid:
    """The grid of ``--vary NAME=V1,V2,...`` options (each field once; ``sensors`` values as
    ``actuators`` or ``actuators+platform``). Errors (:class:`InputError`, one line) name the option,
    the field and the value.

    >>> parse_vary(["rate_hz=250,1000", "encoder_bits=12,16"]).values
    ((250.0, 1000.0), (12, 16))
    """
    names, values = [], []
    defaults = {f.name: f.default for f in dataclasses.fields(Conditions)}
    for text in texts:
        name, sep, rest = str(text).partition("=")
        name = name.strip()
        if not sep or not name:
            raise InputError(
                f"--vary {text!r}: write NAME=V1,V2,... (a field of [conditions] and its values)"
            )
        if name not in defaults:
            raise InputError(
                f"--vary {name}: not a field of [conditions] (its fields: {', '.join(defaults)})"
            )
        items = [v.strip() for v in rest.split(",")]
        if not rest.strip() or any(not v for v in items):
            raise InputError(f"--vary {name}={rest}: an empty value (write {name}=V1,V2,...)")
        parsed: list = []
        for v in items:
            if name == "sensors":
                parsed.append(tuple(s.strip() for s in v.split("+")))
                continue
            if not _NUMBER.fullmatch(v):
                raise InputError(f"--vary {name}: {v!r} is not a number")
            if isinstance(defaults[name], int):
                if not re.fullmatch(r"[+-]?\d+", v):
                    raise InputError(f"--vary {name}: {v!r} is not a whole number")
                parsed.append(int(v))
            else:
                parsed.append(float(v))
        names.append(name)
        values.append(tuple(parsed))
    if not names:
        raise InputError("an envelope needs at least one --vary NAME=V1,V2,...")
    for i, n in enumerate(names):
        if n in names[:i]:
            raise InputError(f"--vary {n} is given twice; list all its values in one --vary")
    return EnvelopeGrid(tuple(names), tuple(values))


def limits_text(per_field: dict) -> str:
    """``slowest rate_hz 500, largest delay_periods 2``: a controller's limits in words."""
    out = []
    for name, lim in per_field.items():
        word = ADVERSE[name][1]
        if lim["limit"] is None:
            out.append(f"{name}: no value tried crosses every run")
        else:
            v = lim["limit"]
            shown = "+".join(v) if name == "sensors" else f"{v:g}"
            edge = " (the grid's edge)" if lim["whole_range_crossed"] else ""
            out.append(f"{word} {name} {shown}{edge}")
    return ", ".join(out)


def envelope_cells(runs: pd.DataFrame, grid: EnvelopeGrid) -> pd.DataFrame:
    """``envelope_cells.parquet``: per plan, controller and condition of ``runs`` (in order) the runs,
    successes, success rate, its one-sided 95 % Clopper-Pearson lower bound, the peak and final phi
    errors (rad) and the peak torque (N m)."""
    import pandas as pd

    rows = []
    for (plan, ctrl, k), r in runs.groupby(["plan", "controller", "condition"], sort=False):
        n, ok = len(r), int(r["success"].sum())
        rows.append(
            {
                "plan": plan,
                "controller": ctrl,
                "kind": r["kind"].iloc[0],
                "condition": int(k),
                **{name: r[name].iloc[0] for name in grid.names},
                "runs": n,
                "successes": ok,
                "success_rate": ok / n,
                "success_lower_95": 1.0 - clopper_pearson_upper(n - ok, n),
                "peak_phi_error_median": float(np.nanmedian(r["peak_phi_error"]))
                if r["peak_phi_error"].notna().any()
                else np.nan,
                "peak_phi_error_max": float(r["peak_phi_error"].max()),
                "final_phi_error_max": float(r["final_phi_error"].max()),
                "peak_tau_max": float(r["peak_tau"].max()),
            }
        )
    return pd.DataFrame(rows)


def envelope_limits(cells: pd.DataFrame, grid: EnvelopeGrid) -> dict:
    """Per controller and varied field, the limits found within the grid tried.

    For field F with values v ordered from the mildest to the most adverse
    (:data:`~decoupled_rrr.robustness.envelope_grid.ADVERSE`):
    ``limit`` is the most adverse v such that at every value of F up to v (so a lucky pass beyond a
    failure is not a limit), the other varied fields at their mildest values, every run of the
    controller (every plan, every seed) crossed; ``limit_whatever_the_others`` the same with the
    other varied fields at any value tried. None when even the mildest value fails;
    ``whole_range_crossed`` says the limit is the grid's edge (the robot may take more: not tried).

    Returns
    -------
    dict
        ``{controller: {field: {"limit", "limit_whatever_the_others", "direction", "tried",
        "whole_range_crossed", "others_at"}}}``, values JSON-ready (sensors as lists of names).
    """
    combos = grid.combinations()
    ordered = {
        n: sorted(vals, key=functools.partial(_severity, n))
        for n, vals in zip(grid.names, grid.values, strict=True)
    }
    mildest = {n: ordered[n][0] for n in grid.names}
    out: dict = {}
    for ctrl in dict.fromkeys(cells["controller"]):
        mine = cells[cells["controller"] == ctrl]
        crossed = {
            int(k): bool((g["successes"] == g["runs"]).all())
            for k, g in mine.groupby("condition", sort=False)
        }
        out[ctrl] = {}
        for name in grid.names:
            lim, free = (_limit(grid, combos, ordered, crossed, name, free) for free in (False, True))
            out[ctrl][name] = {
                "limit": _json_value(name, lim),
                "limit_whatever_the_others": _json_value(name, free),
                "direction": ADVERSE[name][1],
                "tried": [_json_value(name, v) for v in ordered[name]],
                "whole_range_crossed": lim is not None and lim == ordered[name][-1],
                "others_at": {o: _json_value(o, mildest[o]) for o in grid.names if o != name},
            }
    return out


def _limit(grid: EnvelopeGrid, combos, ordered: dict, crossed: dict, name: str, others_free: bool):
    """The most adverse value of ``name`` up to which every condition crossed all its runs (those
    with the other fields at their mildest, or at any value with ``others_free``); None if none."""
    mildest = {n: ordered[n][0] for n in grid.names}
    best = None
    for v in ordered[name]:
        at = [
            k
            for k, combo in enumerate(combos)
            if combo[name] == v
            and (others_free or all(combo[o] == mildest[o] for o in grid.names if o != name))
        ]
        if not all(crossed.get(k, False) for k in at):
            break
        best = v
    return best


def _json_value(name: str, v):
    if v is None:
        return None
    return [s.value for s in v] if name == "sensors" else v
