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
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from ..design import Design, design_to_toml
from ..display import html_table, short_repr
from ..errors import InputError
from ..formats.folders import FolderKind, claim_folder, folder_kind, read_summary, write_summary
from ..io.atomic import atomic_path
from ..io.columns import Quantity
from ..io.json_keys import JSON_KEYS
from ..lazy import require
from ..simulation.conditions import Conditions
from ..sweep.runner import Stage
from ..sweep.settings import LocalScheduler, check_scheduler
from ..sweep.store import digest, write_parquet
from .envelope_grid import (
    EnvelopeGrid,
    envelope_cells,
    envelope_limits,
    limits_text,
    parse_vary,
    sensors_text,
)
from .envelope_plots import figure_stem, plot_envelope
from .plans import StudyPlan
from .results import SUMMARY_KEYS as ROBUSTNESS_KEYS
from .seeding import run_seeds
from .spec import RobustnessSpec, SpecError, check_study
from .study import EXTRAS, resolve_plans, simulation_code_digest
from .task import RUN_COLUMNS, run_part

if TYPE_CHECKING:
    from collections.abc import Iterable, Mapping, Sequence

    import pandas as pd

    from .plans import StudyPlan

__all__ = [
    "ENVELOPE_VERSION",
    "ENVELOPE_FILES",
    "SUMMARY_KEYS",
    "EnvelopeResult",
    "run_envelope",
    "read_envelope",
    "run_envelope_part",
]

ENVELOPE_VERSION = 1
"""Bumped when a part's content changes meaning (old parts are then recomputed)."""

ENVELOPE_FILES = ("envelope.parquet", "envelope_cells.parquet")
"""The tables of a finished envelope (the figures and ``summary.json`` follow)."""

_FILE = "envelope summary.json"


def _field_rows(name: str, unit: str) -> list[tuple[str, str, str]]:
    """The envelope's keys of the ``[conditions]`` field ``name``, in its unit (its metadata's)."""
    return [
        (f"grid.{name}", unit, f"the values tried of [conditions] {name}"),
        (
            f"limits.*.{name}.{{limit,limit_whatever_the_others}}",
            unit,
            f"most adverse {name} tried at which every run crossed",
        ),
        (f"limits.*.{name}.tried", unit, f"the values of {name} tried, mildest first"),
        (f"limits.*.*.others_at.{name}", unit, f"{name} held at its mildest value while another varies"),
    ]


SUMMARY_KEYS: tuple[Quantity, ...] = tuple(
    Quantity(name, unit, meaning, "", "", _FILE)
    for name, unit, meaning in [
        ("cells", "1", "conditions in the grid"),
        *(r for f in dataclasses.fields(Conditions) for r in _field_rows(f.name, f.metadata["unit"])),
    ]
)
"""The envelope's own keys of ``summary.json``, a varied field's in the unit of its
:class:`~decoupled_rrr.simulation.conditions.Conditions` field (from its metadata); it is written
with these, the robustness study's (:data:`~decoupled_rrr.robustness.results.SUMMARY_KEYS`: seed,
seeds, runs, conditions, controllers, plans) and :data:`~decoupled_rrr.io.json_keys.JSON_KEYS`."""


def run_envelope_part(
    design, trajectory, tau, controller, conditions, seeds, rng_seeds, calibration=None
) -> dict:
    """:func:`~.task.run_part` without the per-instant series: :data:`~.task.RUN_COLUMNS` and
    ``seconds`` (the envelope keeps one row per run, not its phi error over time); ``calibration``
    (a :class:`~.spec.CalibrationSpec`, or None) as there."""
    cols = run_part(design, trajectory, tau, controller, conditions, seeds, rng_seeds, calibration)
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
            ("runs", f"{s['runs']} ({s['cells']} conditions x {s['seeds']} seed(s) per plan and controller)")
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
        The varied fields of :class:`~decoupled_rrr.simulation.conditions.Conditions` and their values.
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
    plans = resolve_plans(plans, design)
    if not isinstance(plans[0], StudyPlan):
        raise InputError("the envelope (--vary) runs plans of the paper's robot, not of a robot from a file")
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
        *([spec.calibration.as_dict()] if spec.calibrate else []),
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
                spec.calibration if spec.calibrate else None,
            ),
        ),
        label="envelope",
    )
    stats, description = stage.run_alone(scheduler, workers, max_parts, quiet)
    if not stage.complete:
        progress = {"complete": False, "parts_done": len(stage.results), "parts_total": len(items)}
        return EnvelopeResult(False, grid, None, None, progress, output, stats["computed"], stats["reused"])
    runs = _runs_table(stage.results, items, plans, controllers, grid)
    cells = envelope_cells(runs, grid)
    stats["runs_computed"] = sum(it[4] - it[3] for it in stage.computed)
    stats["runs_per_second"] = stats["runs_computed"] / stats["seconds"] if stats["runs_computed"] else None
    summary: dict = {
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
    return sensors_text(value) if name == "sensors" else value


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
    ints = ("condition", "seed", "rng_seed", "crossings_made", "crossings_planned", "platform_flips") + (
        "fivebar_made",
        "fivebar_planned",
        "fivebar_flips",
    )
    floats = ("peak_phi_error", "final_phi_error", "peak_tau", "saturated_fraction")
    runs = runs.astype(
        {**dict.fromkeys(ints, "int64"), **dict.fromkeys(floats, "float64"), "success": "bool"}
    )
    for k in ("plan", "controller", "kind", "reason"):
        runs[k] = runs[k].astype(str)
    return runs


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
        return write_summary(
            output, FolderKind.ENVELOPE, summary, keys=(*JSON_KEYS, *ROBUSTNESS_KEYS, *SUMMARY_KEYS)
        )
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
