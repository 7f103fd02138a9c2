"""The crossing envelope: the robustness study at every combination of varied conditions (issue 25).

``decoupled-rrr robustness ... --vary rate_hz=250,500,1000 --vary delay_periods=0,1,2`` runs every
plan under every controller on the same ``seeds`` perturbed robots at each of the 3 x 3 conditions,
the spec's ``[conditions]`` with the varied fields replaced (:class:`EnvelopeGrid`). Common random
numbers: robot ``k`` is drawn from the same seed (:func:`~.seeding.run_seeds`) at every condition,
and :func:`~decoupled_rrr.simulation.conditions.perturbed_design` draws a fixed number of uniform
numbers whatever the conditions, so the robot is the same where only rate, delay, encoders, sensors
or friction change, and its errors are the same draws scaled where an error bound changes.

Runs are the study's Dask tasks (:class:`~decoupled_rrr.sweep.runner.Stage`), a few seeds of one
plan, controller and condition each, written as Parquet parts keyed by the condition's own digest:
an interrupted envelope resumes, and a grid with one more value reuses every part of the smaller one.

Outputs (``summary.json`` last):

* ``envelope.parquet``: one row per plan x controller x condition x seed: plan, controller, kind,
  condition (its index in the grid), the varied fields (``sensors`` as ``"actuators+platform"``),
  then the columns of ``runs.parquet`` (:data:`~.task.RUN_COLUMNS`);
* ``envelope_cells.parquet``: one row per plan x controller x condition: the varied fields, runs,
  successes, success_rate, success_lower_95 (one-sided 95 % Clopper-Pearson lower bound on the
  success probability, ``1 - clopper_pearson_upper``), peak_phi_error_median, peak_phi_error_max,
  final_phi_error_max (rad), peak_tau_max (N m);
* ``envelope-<plan>-<controller>.png`` / ``.svg``: the success rate over the first two varied
  fields as a heat map, each cell marked with k/n and its 95 % lower bound (:func:`plot_envelope`);
* ``summary.json``: ``"kind": "envelope"``, the grid, the controllers and plans, and ``limits``
  (:func:`envelope_limits`): per controller and varied field the most adverse value tried at which
  it still crosses all its runs, within the grid tried.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..design import Design, design_to_toml
from ..display import html_table, short_repr
from ..errors import InputError
from ..formats.folders import FolderKind, claim_folder, folder_kind, read_summary, write_summary
from ..io.atomic import atomic_path
from ..io.columns import Quantity
from ..io.json_keys import JSON_KEYS
from ..lazy import require
from ..simulation.conditions import Conditions
from ..sweep.runner import Runner, Stage
from ..sweep.settings import LocalScheduler, check_scheduler
from ..sweep.store import digest, write_parquet
from .seeding import run_seeds
from .spec import RobustnessSpec, SpecError, check_study
from .stats import clopper_pearson_upper
from .study import EXTRAS, _plans, simulation_code_digest
from .task import RUN_COLUMNS, run_part

if TYPE_CHECKING:
    from collections.abc import Iterable, Mapping, Sequence

    import pandas as pd

    from .plans import StudyPlan

__all__ = [
    "ENVELOPE_VERSION",
    "ADVERSE",
    "EnvelopeGrid",
    "EnvelopeResult",
    "parse_vary",
    "run_envelope",
    "read_envelope",
    "run_envelope_part",
    "envelope_cells",
    "envelope_limits",
    "plot_envelope",
    "figure_stem",
    "limits_text",
    "ENVELOPE_FILES",
]

ENVELOPE_VERSION = 1
"""Bumped when a part's content changes meaning (old parts are then recomputed)."""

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
"""Per field of :class:`Conditions`: the direction in which it makes a run harder (+1: larger is
harder, -1: smaller is; sensors: fewer) and the word for its most adverse value."""

ENVELOPE_FILES = ("envelope.parquet", "envelope_cells.parquet")
"""The tables of a finished envelope (the figures and ``summary.json`` follow)."""

_FILE = "envelope summary.json"
SUMMARY_KEYS: tuple[Quantity, ...] = tuple(
    Quantity(name, unit, meaning, "", "", _FILE)
    for name, unit, meaning in [
        ("seeds", "1", "robots per plan, controller and condition"),
        ("runs", "1", "runs in all"),
        ("grid.*", "", "the values tried of each varied field of [conditions] (its unit)"),
        ("cells", "1", "conditions in the grid"),
        ("limits.*.*.limit", "", "most adverse value tried at which every run crossed (the field's unit)"),
    ]
)
"""The keys of the envelope's ``summary.json`` (with :data:`~decoupled_rrr.io.json_keys.JSON_KEYS`)."""


def _sensors_text(sensors) -> str:
    return "+".join(s.value for s in sensors)


def _value_text(name: str, value) -> str:
    return _sensors_text(value) if name == "sensors" else f"{value:g}"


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
        Fields of :class:`Conditions`, distinct, in the order given (the first two are the heat
        map's x and y).
    values : tuple of tuple
        Each field's values (checked by :class:`Conditions`'s own rules; ``sensors`` as tuples of
        :class:`Sensor`), distinct, in the order given.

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
                raise InputError(f"--vary {name}: the value {_value_text(name, dup)} is given twice")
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
        combination if one is not a valid :class:`Conditions` (``rate_hz`` x ``timestep``)."""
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
        return ", ".join(f"{k}={_value_text(k, v)}" for k, v in combo.items())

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
        parsed = []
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


def run_envelope_part(design, trajectory, tau, controller, conditions, seeds, rng_seeds) -> dict:
    """:func:`~.task.run_part` without the per-instant series: :data:`~.task.RUN_COLUMNS` and
    ``seconds`` (the envelope keeps one row per run, not its phi error over time)."""
    cols = run_part(design, trajectory, tau, controller, conditions, seeds, rng_seeds)
    return {c: cols[c] for c in RUN_COLUMNS} | {"seconds": cols["seconds"]}


@dataclass(frozen=True, repr=False)
class EnvelopeResult:
    """Outcome of :func:`run_envelope` (and of :func:`read_envelope` on its folder).

    Attributes
    ----------
    complete : bool
        False if the run stopped at ``max_parts``; then only parts were written.
    grid : EnvelopeGrid
    runs : pandas.DataFrame or None
        ``envelope.parquet``: one row per plan x controller x condition x seed.
    cells : pandas.DataFrame or None
        ``envelope_cells.parquet``: one row per plan x controller x condition.
    summary : dict
        ``summary.json`` (progress counts if incomplete); ``summary["limits"]`` the limits found.
    output : Path
    computed, reused : int
        Parts computed in this call and reused from earlier ones.
    """

    complete: bool
    grid: EnvelopeGrid
    runs: object
    cells: object
    summary: dict
    output: Path
    computed: int
    reused: int

    def _rows(self) -> list[tuple[str, str]]:
        s = self.summary
        if not self.complete:
            return [
                ("stopped", f"{s['parts_done']} of {s['parts_total']} parts (rerun to resume)"),
                ("output", str(self.output)),
            ]
        rows = [
            ("runs", f"{s['runs']} ({s['cells']} conditions x {s['seeds']} seeds per plan and controller)")
        ]
        rows += [(f"limits of {ctrl}", limits_text(per)) for ctrl, per in s["limits"].items()]
        return rows + [("output", str(self.output))]

    def __repr__(self) -> str:
        rows = self._rows()
        return short_repr(
            "EnvelopeResult",
            ["complete" if self.complete else "incomplete"],
            "; ".join(f"{k}: {v}" for k, v in rows),
        )

    def _repr_html_(self) -> str:
        return html_table("EnvelopeResult", self._rows())

    def lines(self) -> list[str]:
        """What ``decoupled-rrr robustness --vary`` prints: per controller its limits, then the runs
        and the files."""
        s = self.summary
        lines = [f"{ctrl}: {limits_text(per)} (within the grid tried)" for ctrl, per in s["limits"].items()]
        parts = s["parts"]
        lines.append(
            f"{s['runs']} runs at {s['cells']} conditions ({parts['computed']} part(s) computed, "
            f"{parts['reused']} reused) in {parts['seconds']:.1f} s on {s['scheduler']}"
        )
        lines.append(f"wrote {self.output}/: {', '.join(s['files'])}")
        return lines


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


def run_envelope(
    spec: RobustnessSpec,
    plans: Iterable[str | os.PathLike | StudyPlan],
    output: str | os.PathLike,
    *,
    vary: EnvelopeGrid | Mapping[str, Sequence] | Sequence[str],
    design: Design | None = None,
    scheduler: str = LocalScheduler.PROCESSES.value,
    workers: int | None = None,
    chunk: int = 5,
    max_parts: int | None = None,
    quiet: bool = True,
) -> EnvelopeResult:
    """Run (or resume) the study at every condition of a grid and write the envelope under ``output``.

    Every plan runs under every controller of ``spec`` for seed indices 0 .. spec.seeds - 1 at each
    condition of ``vary`` (``spec.conditions`` with the varied fields replaced), run ``k`` on the
    robot of seed :func:`~.seeding.run_seeds` ``(spec.seed, k)`` at every condition (common random
    numbers). Tasks of ``chunk`` seeds; each finished one is a Parquet part under
    ``output/chunks/envelope-<hash>/`` keyed by its plan, controller, condition and seeds: a rerun
    computes only the missing parts, a larger grid or more seeds reuse the parts of a smaller one.

    Parameters
    ----------
    spec : RobustnessSpec
    plans : sequence of path or StudyPlan
    output : path
        The envelope's folder: absent, empty or an envelope folder (resumed).
    vary : EnvelopeGrid, mapping of field to values, or sequence of ``"NAME=V1,V2"``
        The varied fields of :class:`Conditions` and their values.
    design, scheduler, workers, max_parts, quiet
        As for :func:`~.study.run_robustness` (``scheduler`` a local one or a ``dask.distributed``
        address, ``tcp://host:8786``).
    chunk : int
        Seeds per task.

    Returns
    -------
    EnvelopeResult
    """
    if not isinstance(spec, RobustnessSpec):
        raise InputError(f"spec must be a RobustnessSpec, got {type(spec).__name__}")
    grid = _grid(vary)
    check_scheduler(scheduler, "the scheduler")
    for name, v, low in (("chunk", chunk, 1), ("max_parts", max_parts, 0), ("workers", workers, 1)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < low):
            raise InputError(f"{name} must be an integer >= {low}, got {v!r}")
    output = claim_folder(output, FolderKind.ENVELOPE)
    require(*EXTRAS)
    plans = _plans(plans, design)
    design = plans[0].design
    conditions = grid.conditions(spec.conditions)
    for combo, c in zip(grid.combinations(), conditions, strict=True):
        try:
            check_study(dataclasses.replace(spec, conditions=c), plans, design)
        except SpecError as exc:
            raise SpecError(f"--vary at {grid.text(combo)}: {exc}") from None
    controllers = spec.controllers
    base = digest("envelope", ENVELOPE_VERSION, simulation_code_digest(), design_to_toml(design), spec.seed)
    study_hash = digest(
        base,
        spec.normalised(),
        grid.as_dict(),
        [(p.name, p.digest) for p in plans],
        spec.conditions.as_dict(),
    )
    _clear_stale(output, study_hash)
    ctrl_hash = [digest(c.as_dict()) for c in controllers]
    cond_hash = [digest(c.as_dict()) for c in conditions]
    blocks = [(a, min(a + chunk, spec.seeds)) for a in range(0, spec.seeds, chunk)]
    items = [
        (p, c, k, a, b)
        for p in range(len(plans))
        for c in range(len(controllers))
        for k in range(len(conditions))
        for a, b in blocks
    ]
    stage = Stage(
        "runs",
        output / "chunks" / f"envelope-{base[:16]}",
        base,
        RUN_COLUMNS,
        items=items,
        name=lambda it: (
            f"part-{plans[it[0]].digest[:12]}-{ctrl_hash[it[1]][:12]}-{cond_hash[it[2]][:12]}"
            f"-{it[3]:07d}-{it[4]:07d}.parquet"
        ),
        meta=lambda it: {
            "plan": plans[it[0]].digest,
            "controller": controllers[it[1]].as_dict(),
            "conditions": conditions[it[2]].as_dict(),
            "seeds": [it[3], it[4]],
        },
        rows=lambda it: it[4] - it[3],
        task=lambda it: (
            run_envelope_part,
            (
                design,
                plans[it[0]].trajectory,
                plans[it[0]].tau,
                controllers[it[1]],
                conditions[it[2]],
                list(range(it[3], it[4])),
                run_seeds(spec.seed, range(it[3], it[4])).tolist(),
            ),
        ),
        label="envelope",
    )
    budget = [math.inf if max_parts is None else max_parts]
    runner = Runner(scheduler, workers)
    try:
        stats = stage.run(runner, budget, quiet)
    finally:
        description = runner.description
        runner.close()
    if not stage.complete:
        summary = {"complete": False, "parts_done": len(stage.results), "parts_total": len(items)}
        return EnvelopeResult(False, grid, None, None, summary, output, stats["computed"], stats["reused"])
    runs = _runs_table(stage.results, items, plans, controllers, grid)
    cells = envelope_cells(runs, grid)
    stats["runs_computed"] = sum(it[4] - it[3] for it in stage.computed)
    stats["runs_per_second"] = stats["runs_computed"] / stats["seconds"] if stats["runs_computed"] else None
    summary = {
        "complete": True,
        "study_hash": study_hash,
        "spec": spec.source,
        "seed": spec.seed,
        "seeds": spec.seeds,
        "conditions": spec.conditions.as_dict(),
        "grid": grid.as_dict(),
        "cells": len(grid),
        "controllers": [c.as_dict() for c in controllers],
        "design": design_to_toml(design),
        "plans": {p.name: p.describe() for p in plans},
        "runs": len(runs),
        "limits": envelope_limits(cells, grid),
        "limits_by_plan": {p.name: envelope_limits(cells[cells["plan"] == p.name], grid) for p in plans},
        "limits_note": "within the grid tried: the most adverse value of each varied field at which "
        "every run of the controller crossed at every value no more adverse, the other varied fields at "
        "their mildest values tried ('limit'), or at any value tried ('limit_whatever_the_others'); "
        "never extrapolated beyond the grid",
        "bound": "one-sided 95 % Clopper-Pearson lower bound on the success probability per cell",
        "parts": stats,
        "scheduler": description,
    }
    summary = _write(output, runs, cells, grid, plans, controllers, summary)
    return EnvelopeResult(True, grid, runs, cells, summary, output, stats["computed"], stats["reused"])


def _grid(vary) -> EnvelopeGrid:
    if isinstance(vary, EnvelopeGrid):
        return vary
    if isinstance(vary, dict) or hasattr(vary, "items"):
        return EnvelopeGrid(tuple(vary), tuple(tuple(v) for v in vary.values()))
    if isinstance(vary, str):
        vary = [vary]
    return parse_vary(vary)


def _clear_stale(output: Path, study_hash: str) -> None:
    """Delete an earlier envelope's outputs (``summary.json`` first) unless it is this one's."""
    import json

    try:
        if json.loads((output / "summary.json").read_text()).get("study_hash") == study_hash:
            return
    except (OSError, ValueError, AttributeError):
        pass
    (output / "summary.json").unlink(missing_ok=True)
    for name in ENVELOPE_FILES:
        (output / name).unlink(missing_ok=True)
    for f in output.glob("envelope-*.png") if output.is_dir() else ():
        f.unlink()
    for f in output.glob("envelope-*.svg") if output.is_dir() else ():
        f.unlink()


def _column(name: str, value):
    return _sensors_text(value) if name == "sensors" else value


def _runs_table(results, items, plans, controllers, grid: EnvelopeGrid) -> pd.DataFrame:
    import pandas as pd

    combos = grid.combinations()
    frames = []
    for item in sorted(items):
        p, c, k, _, _ = item
        res = results[item]
        n = len(res["seed"])
        frame: dict = {
            "plan": [plans[p].name] * n,
            "controller": [controllers[c].name] * n,
            "kind": [controllers[c].kind.value] * n,
            "condition": [k] * n,
        }
        frame |= {name: [_column(name, v)] * n for name, v in combos[k].items()}
        frame |= {col: list(res[col]) for col in RUN_COLUMNS}
        frames.append(pd.DataFrame(frame))
    runs = pd.concat(frames, ignore_index=True)
    ints = ("condition", "seed", "rng_seed", "crossings_made", "crossings_planned", "platform_flips")
    ints += ("fivebar_made", "fivebar_planned", "fivebar_flips")
    floats = ("peak_phi_error", "final_phi_error", "peak_tau", "saturated_fraction")
    runs = runs.astype(
        {**dict.fromkeys(ints, "int64"), **dict.fromkeys(floats, "float64"), "success": "bool"}
    )
    for k in ("plan", "controller", "kind", "reason"):
        runs[k] = runs[k].astype(str)
    return runs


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

    For field F with values v ordered from the mildest to the most adverse (:data:`ADVERSE`):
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
        n: sorted(vals, key=lambda v, n=n: _severity(n, v))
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


# ------------------------------------------------------------------------------------------------
# the figure
# ------------------------------------------------------------------------------------------------
def plot_envelope(cells: pd.DataFrame, grid: EnvelopeGrid, plan: str, controller: str, *, title: str = ""):
    """Success rate of one plan and controller over the first two varied fields (x, y) as a heat
    map, one panel per combination of the other varied fields; each cell is marked ``k/n`` and
    ``>= L`` (L: the one-sided 95 % Clopper-Pearson lower bound on its success probability), and
    framed in black where every run crossed. Cells carry ``gid`` ``cell:PLAN:CONTROLLER:K`` (K: the
    condition's index). Returns a matplotlib Figure (Agg canvas, no pyplot state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    mine = cells[(cells["plan"] == plan) & (cells["controller"] == controller)].set_index("condition")
    combos = grid.combinations()
    xs = grid.values[0]
    ys = grid.values[1] if len(grid.names) > 1 else (None,)
    rest = list(itertools.product(*grid.values[2:]))
    cols = min(3, len(rest))
    rows = math.ceil(len(rest) / cols)
    fig = Figure(
        layout="constrained",
        figsize=(max(3.2, 0.9 * len(xs) + 1.6) * cols + 1.6, (0.6 * len(ys) + 1.3) * rows + 1.1),
    )
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False)
    cmap = _colormap()
    for r, other in enumerate(rest):
        ax = axes[r // cols, r % cols]
        fixed = dict(zip(grid.names[2:], other, strict=True))
        for i, y in enumerate(ys):
            for j, x in enumerate(xs):
                want = {grid.names[0]: x, **({grid.names[1]: y} if y is not None else {}), **fixed}
                k = combos.index(want)
                if k not in mine.index:
                    continue
                c = mine.loc[k]
                ax.add_patch(
                    Rectangle(
                        (j - 0.5, i - 0.5),
                        1,
                        1,
                        facecolor=cmap(c["success_rate"]),
                        edgecolor="white",
                        gid=f"cell:{plan}:{controller}:{k}",
                    )
                )
                if c["successes"] == c["runs"]:
                    ax.add_patch(
                        Rectangle(
                            (j - 0.45, i - 0.45),
                            0.9,
                            0.9,
                            fill=False,
                            edgecolor="black",
                            lw=1.6,
                            gid=f"all:{plan}:{controller}:{k}",
                        )
                    )
                ax.text(
                    j,
                    i,
                    f"{c['successes']}/{c['runs']}\n≥{c['success_lower_95']:.2f}",
                    ha="center",
                    va="center",
                    fontsize=7,
                )
        ax.set_xticks(range(len(xs)), [_value_text(grid.names[0], v) for v in xs], fontsize=7)
        ax.set_xlabel(grid.names[0], fontsize=8)
        if len(grid.names) > 1:
            ax.set_yticks(range(len(ys)), [_value_text(grid.names[1], v) for v in ys], fontsize=7)
            ax.set_ylabel(grid.names[1], fontsize=8)
        else:
            ax.set_yticks([])
        ax.set_xlim(-0.5, len(xs) - 0.5)
        ax.set_ylim(-0.5, len(ys) - 0.5)
        if fixed:
            ax.set_title(EnvelopeGrid.text(fixed), fontsize=8)
    for r in range(len(rest), rows * cols):
        axes[r // cols, r % cols].set_visible(False)
    fig.suptitle(
        title
        or f"{plan} / {controller}: success rate over {len(grid)} conditions\n"
        "k/n crossed; ≥: one-sided 95 % Clopper-Pearson lower bound\nframed: every run crossed",
        fontsize=8,
    )
    shown = ScalarMappable(Normalize(0.0, 1.0), cmap)
    fig.colorbar(shown, ax=axes.ravel().tolist(), label="success rate", shrink=0.8)
    return fig


def _colormap():
    from matplotlib import colormaps

    return colormaps["RdYlGn"]


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def figure_stem(plan: str, controller: str) -> str:
    """``envelope-<plan>-<controller>``, names made safe for a file name."""
    return f"envelope-{_safe(plan)}-{_safe(controller)}"


def _write(output: Path, runs, cells, grid, plans, controllers, summary: dict) -> dict:
    import pyarrow as pa

    figures = {
        figure_stem(p.name, c.name): plot_envelope(cells, grid, p.name, c.name)
        for p in plans
        for c in controllers
    }
    output.mkdir(parents=True, exist_ok=True)
    tag = {"kind": "envelope", "study_hash": summary["study_hash"]}
    files: list[str] = []
    (output / "summary.json").unlink(missing_ok=True)
    try:
        for name, table in zip(ENVELOPE_FILES, (runs, cells), strict=True):
            write_parquet(output / name, pa.Table.from_pandas(table, preserve_index=False), tag)
            files.append(name)
        for stem, fig in figures.items():
            for fmt in ("png", "svg"):
                path = output / f"{stem}.{fmt}"
                with atomic_path(path) as tmp:
                    fig.savefig(tmp, format=fmt, dpi=110)
                files.append(path.name)
        summary["files"] = files + ["summary.json"]
        return write_summary(output, FolderKind.ENVELOPE, summary, keys=(*JSON_KEYS, *SUMMARY_KEYS))
    except BaseException:  # no envelope.parquet without its summary.json
        for name in files:
            (output / name).unlink(missing_ok=True)
        raise


def read_envelope(folder: str | os.PathLike) -> EnvelopeResult:
    """A finished envelope's folder read back as the :class:`EnvelopeResult` that
    :func:`run_envelope` returned (every part counted as reused). Refuses (:class:`InputError`) a
    folder of another kind and an unfinished envelope."""
    folder = Path(folder)
    kind = folder_kind(folder)
    if kind != FolderKind.ENVELOPE:
        raise InputError(f"{folder} is not an envelope folder (it is {kind or 'empty or absent'})")
    missing = [n for n in ENVELOPE_FILES if not (folder / n).is_file()]
    if missing:
        raise InputError(
            f"{folder} holds an unfinished envelope (no {', '.join(missing)}): rerun decoupled-rrr "
            "robustness --vary with the same inputs to finish it"
        )
    require("pandas", "pyarrow")
    import pandas as pd

    summary = {k: v for k, v in read_summary(folder).items() if k != "units"}
    grid = EnvelopeGrid(tuple(summary["grid"]), tuple(tuple(v) for v in summary["grid"].values()))
    parts = found if isinstance(found := summary.get("parts"), dict) else {}
    return EnvelopeResult(
        True,
        grid,
        pd.read_parquet(folder / ENVELOPE_FILES[0]),
        pd.read_parquet(folder / ENVELOPE_FILES[1]),
        summary,
        folder,
        0,
        parts.get("total", 0),
    )
