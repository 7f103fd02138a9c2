"""Units and names of every CSV column and JSON key the package writes: the lookups on their tables.

SI with radians everywhere (the API, CSV, JSON). A CSV header carries its unit (``phi_rad``,
``tau1_Nm``; a dimensionless column has none: ``sine``, ``sigma``, ``crossable``); every JSON object
the package writes has a ``"units"`` object mapping the dotted path of each numeric value to its
unit (:func:`units_of`). :data:`~decoupled_rrr.io.columns.CSV_COLUMNS` (:mod:`.columns`) and
:data:`~decoupled_rrr.io.json_keys.JSON_KEYS` (:mod:`.json_keys`) are the rows of the files this
layer knows; a file written from a dataclass (a plan's summary, the robustness study's) has its
rows beside the dataclass, derived from its fields' metadata (:func:`dataclass_keys`), and its
writer passes them. ``docs/conventions.md`` prints them all (:func:`markdown_table`; a test keeps
the two equal), and :data:`ALIASES` maps the column names written by earlier versions (``q1``,
``tau1``, ``phi``, ``t_s``) to today's, so that old files stay readable (:func:`canonical`).

Examples
--------
>>> canonical("q1"), canonical("q11_rad"), canonical("comment")
('q11_rad', 'q11_rad', 'comment')
>>> units_of({"designs": 3, "simulation": {"timestep": 2e-4, "feedback": {"kp": 50.0}, "outcome": "ok"}})
{'designs': '1', 'simulation.timestep': 's', 'simulation.feedback.kp': 'N m/rad'}
>>> format_cell(-0.0), format_cell(0.1), format_cell(1e-300), format_cell(float("inf"))
('0', '0.1', '1e-300', 'inf')
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
from collections.abc import Sequence
from typing import Any

from ..errors import InputError
from .columns import CSV_COLUMNS, Quantity
from .json_keys import JSON_KEYS

__all__ = [
    "dataclass_keys",
    "ALIASES",
    "canonical",
    "documented",
    "unit_of",
    "units_of",
    "with_units",
    "plausible_radians",
    "format_cell",
    "markdown_table",
]

ALIASES: dict[str, str] = {o: q.name for q in CSV_COLUMNS for o in q.old.split() if o != q.name}
"""Old CSV column name -> today's (``q1`` -> ``q11_rad``, ``tau1`` -> ``tau1_Nm``, ``t`` and ``t_s``
-> ``time_s``)."""

_SUFFIX_UNITS = (("_deg", "deg"), ("_rad", "rad"), ("_seconds", "s"), ("_hz", "Hz"), ("_Nm", "N m"))
"""A key ending so carries its unit in its name."""


def _pattern(name: str) -> re.Pattern:
    """A key of the table as a regular expression: ``*`` any one key, ``{a,b.c}`` any listed part."""
    out, k = [], 0
    for m in re.finditer(r"\{([^}]*)\}|\*", name):
        out.append(re.escape(name[k : m.start()]))
        out.append("[^.]+" if m[0] == "*" else "(?:" + "|".join(map(re.escape, m[1].split(","))) + ")")
        k = m.end()
    return re.compile("".join(out) + re.escape(name[k:]))


@functools.lru_cache(maxsize=16)
def _lookup(keys: tuple[Quantity, ...]) -> tuple[dict[str, str], list[tuple[re.Pattern, str, int]]]:
    """The exact names of a table -> unit, and its patterns (the fewest "any key" first: the most
    specific wins)."""
    exact = {q.name: q.unit for q in keys if not re.search(r"[*{]", q.name)}
    wild = sorted(
        ((_pattern(q.name), q.unit, q.name.count("*")) for q in keys if re.search(r"[*{]", q.name)),
        key=lambda w: w[2],
    )
    return exact, wild


def dataclass_keys(prefix: str, cls: type, files: str) -> tuple[Quantity, ...]:
    """The rows of the JSON keys ``prefix.FIELD`` (``FIELD`` when ``prefix`` is empty) of a
    dataclass written as an object, one per field, in field order: each field's unit and meaning
    (and optional equation) are in its ``dataclasses.field(metadata={"unit": ..., "meaning": ...})``
    (unit ``""`` for a value that is not a number). A field without them is an error, so that a new
    field cannot be written without its unit.

    >>> import dataclasses
    >>> @dataclasses.dataclass
    ... class Gains:
    ...     kp: float = dataclasses.field(default=1.0, metadata={"unit": "N m/rad", "meaning": "stiffness"})
    >>> dataclass_keys("gains", Gains, "a.json")[0][:3]
    ('gains.kp', 'N m/rad', 'stiffness')
    """
    rows = []
    for f in dataclasses.fields(cls):
        if "unit" not in f.metadata or "meaning" not in f.metadata:
            raise TypeError(f"{cls.__name__}.{f.name} has no unit and meaning in its field metadata")
        name = f"{prefix}.{f.name}" if prefix else f.name
        rows.append(
            Quantity(
                name, f.metadata["unit"], f.metadata["meaning"], f.metadata.get("equation", ""), "", files
            )
        )
    return tuple(rows)


def canonical(name: str) -> str:
    """Today's name of a CSV column given by either name (unknown names unchanged)."""
    return ALIASES.get(name, name)


def documented(path: str, keys: Sequence[Quantity] = JSON_KEYS) -> str | None:
    """The unit that the table ``keys`` gives the JSON key at a dotted ``path`` (list indices left
    out), None if the table does not have it."""
    exact, wild = _lookup(tuple(keys))
    if path in exact:
        return exact[path]
    if path.startswith("spin.optimiser."):  # a spin's optimiser report has the optimiser's keys
        return documented(path.removeprefix("spin."), keys)
    for pattern, unit, _ in wild:
        if pattern.fullmatch(path):
            return unit
    return None


def unit_of(path: str, keys: Sequence[Quantity] = JSON_KEYS) -> str | None:
    """The unit of the JSON value at a dotted ``path``: the table's (:func:`documented`), else the
    one its name ends with (``_deg``, ``_rad``, ``_seconds``, ``_hz``, ``_Nm``), else None."""
    unit = documented(path, keys)
    if unit is not None:
        return unit
    leaf = path.rsplit(".", 1)[-1]
    return next((u for suffix, u in _SUFFIX_UNITS if leaf.endswith(suffix)), None)


def _numeric(v: object) -> bool:
    """A number, or a non-empty list (of lists) of numbers and nulls (a non-finite value is null)."""
    if isinstance(v, bool):
        return False
    if isinstance(v, (int, float)):
        return True
    return isinstance(v, list) and bool(v) and all(x is None or _numeric(x) for x in v)


def units_of(obj: object, prefix: str = "", keys: Sequence[Quantity] = JSON_KEYS) -> dict[str, str]:
    """{dotted path: unit} for every numeric value (number or list of numbers) of a JSON-ready
    ``obj`` whose unit is known (from the table ``keys``); a list of objects shares one path (no
    index); ``"units"`` is skipped."""
    out: dict[str, str] = {}
    if isinstance(obj, list):
        for v in obj:
            if isinstance(v, (dict, list)):
                out.update(units_of(v, prefix, keys))
        return out
    if not isinstance(obj, dict):
        return out
    for k, v in obj.items():
        if k == "units" and not prefix:
            continue
        path = f"{prefix}.{k}" if prefix else str(k)
        if _numeric(v):
            unit = unit_of(path, keys)
            if unit:
                out[path] = unit
        elif isinstance(v, (dict, list)):
            out.update(units_of(v, path, keys))
    return out


def with_units(obj: Any, keys: Sequence[Quantity] = JSON_KEYS) -> Any:
    """A JSON-ready dict with its ``"units"`` object (:func:`units_of` by the table ``keys``) set,
    last; other values unchanged."""
    if not isinstance(obj, dict):
        return obj
    body = {k: v for k, v in obj.items() if k != "units"}
    return {**body, "units": units_of(body, keys=keys)}


def plausible_radians(value: float, what: str) -> float:
    """``value`` (rad) of an angle given without its unit (a command-line option), refused in one
    line when |value| > 2 pi: most likely degrees (``--pose X Y 90``), not 14 turns.

    >>> plausible_radians(1.5708, "--pose PHI")
    1.5708
    >>> plausible_radians(90, "--pose PHI")
    Traceback (most recent call last):
    ...
    decoupled_rrr.errors.InputError: --pose PHI = 90 is in rad, beyond one turn (|PHI| > 2 pi): 90 deg is 1.5708 rad
    """  # noqa: E501 (a doctest's output line)
    if abs(value) > 2.0 * math.pi:
        raise InputError(
            f"{what} = {value:g} is in rad, beyond one turn (|{what.split()[-1]}| > 2 pi): "
            f"{value:g} deg is {math.radians(value):.5g} rad"
        )
    return value


def format_cell(v: float) -> str:
    """A CSV cell: the shortest text that reads back as the same float (``repr``), ``-0.0`` as ``0``,
    a whole number below 2**53 without its ``.0`` (``0``, ``1``, ``-2``)."""
    if v == 0.0:
        return "0"
    if math.isfinite(v) and v == int(v) and abs(v) < 2.0**53:
        return str(int(v))
    return repr(v)


def markdown_table(keys: Sequence[Quantity] = JSON_KEYS) -> str:
    """A table of ``docs/conventions.md``: CSV columns, then the JSON keys ``keys`` (quoted, as in
    ``"units"``)."""
    head = "| name | unit | meaning | equation | older names | written in |\n|---|---|---|---|---|---|\n"
    rows = [
        f"| `{q.name}` | {q.unit or '–'} | {q.meaning} | {q.equation} | "
        f"{', '.join(f'`{o}`' for o in q.old.split())} | "
        f"{q.files} |"
        for q in CSV_COLUMNS
    ]
    rows += [f'| `"{q.name}"` | {q.unit or "–"} | {q.meaning} | {q.equation} | | {q.files} |' for q in keys]
    return head + "\n".join(rows) + "\n"
