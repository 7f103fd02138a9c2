"""The study's tables and output files.

Outputs under the study's folder, each written atomically, ``summary.json`` last:

* ``runs.parquet``: one row per plan x controller x seed: plan, controller, kind, seed (the seed
  index), rng_seed (the seed ``run_closed_loop`` was given), success, crossings_made,
  crossings_planned, platform_flips (leg 3's crossings), fivebar_made, fivebar_planned, fivebar_flips
  (the five-bar's), peak_phi_error, final_phi_error (rad), peak_C_error, final_C_error (m, the point
  C's |C - C_plan|; for a robot from its file its task point's |P - P_plan|, and its task angle's
  |phi - phi_plan|, NaN for a 2-DOF robot), peak_tau (N m), saturated_fraction, reason;
* ``envelopes.parquet``: per plan, controller and control instant: time (s), median and max of
  |phi - phi_ref| over the seeds (rad; for a robot from its file |P - P_plan|, m, as the plan's
  ``envelope`` in ``summary.json`` says), runs (how many reach that instant);
* ``success_rate.png`` / ``.svg`` and ``phi_error.png`` / ``.svg`` (:mod:`~decoupled_rrr.robustness.plots`);
* ``summary.json``: ``"kind": "robustness"`` (:mod:`decoupled_rrr.formats.folders`), the
  conditions and controllers used, the plans, per plan and controller the numbers of
  :func:`~.stats.summarise`, timings and the list of files.

Before a study computes anything, the outputs of an earlier study with another digest are
deleted, so the folder never shows a mix of two studies' files. The plots are drawn before any
output is written, and a failure while writing removes what was written, so ``runs.parquet``
never stands without its ``summary.json``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..design import design_to_toml
from ..formats.folders import FolderKind, write_summary
from ..io.atomic import atomic_path
from ..io.columns import Quantity
from ..io.json_keys import JSON_KEYS
from ..io.units import dataclass_keys
from ..simulation.calibration import CalibrationSpec
from ..simulation.conditions import Conditions, ControllerSpec
from ..sweep.store import write_parquet
from .plots import plot_envelopes, plot_success
from .spec import RobotConditions
from .stats import envelope, summarise
from .task import RUN_COLUMNS

if TYPE_CHECKING:
    from collections.abc import Sequence

    import pandas as pd

    from .plans import StudyPlan

__all__ = [
    "OUTPUT_FILES",
    "SUMMARY_KEYS",
    "ROBOT_SUMMARY_KEYS",
    "clear_stale",
    "runs_table",
    "envelope_table",
    "write_outputs",
    "result_rows",
    "result_lines",
]

OUTPUT_FILES = (
    "runs.parquet",
    "envelopes.parquet",
    "success_rate.png",
    "success_rate.svg",
    "phi_error.png",
    "phi_error.svg",
    "summary.json",
)
"""Every output file of a complete study, in the order written."""

_FILE = "robustness summary.json"
SUMMARY_KEYS: tuple[Quantity, ...] = (
    *(
        Quantity(name, unit, meaning, "", "", _FILE)
        for name, unit, meaning in [
            ("seed", "1", "master seed"),
            ("seeds", "1", "runs per plan and controller"),
            ("runs", "1", "runs in all"),
        ]
    ),
    *dataclass_keys("conditions", Conditions, _FILE),
    *dataclass_keys("controllers", ControllerSpec, _FILE),
    Quantity("calibration.enabled", "", "every robot calibrated first (--calibrate)", "", "", _FILE),
    *dataclass_keys("calibration", CalibrationSpec, _FILE),
    *(
        Quantity(name, unit, meaning, "", "", _FILE)
        for name, unit, meaning in [
            ("plans.*.samples", "1", "samples of the plan"),
            ("plans.*.duration", "s", "its duration"),
            ("plans.*.crossings", "s", "its singular instants (leg 3's)"),
            ("plans.*.fivebar_crossings", "s", "its crossings of the five-bar's singularity"),
            ("results.*.*.{runs,successes}", "1", "runs and successes of a plan and controller"),
            (
                "results.*.*.{leg3_crossed,fivebar_crossed}",
                "1",
                "runs whose crossings of leg 3, of the five-bar were made exactly as planned (mode flips)",
            ),
            (
                "results.*.*.{success_rate,p_fail_upper_95}",
                "1",
                "success rate; 95 % upper bound on the failure rate",
            ),
            (
                "results.*.*.{peak_phi_error,final_phi_error}.{median,p95,max}",
                "rad",
                "phi error over the runs",
            ),
            (
                "results.*.*.{peak_C_error,final_C_error}.{median,p95,max}",
                "m",
                "|C - C_plan| of the point C over the runs (a robot from its file: its task point's)",
            ),
            ("results.*.*.peak_tau_max", "N m", "largest peak |tau| over the runs"),
        ]
    ),
)
"""The keys of the study's ``summary.json`` with their units; those of ``conditions`` and
``controllers`` derived from the fields of :class:`~decoupled_rrr.simulation.conditions.Conditions`
and :class:`~decoupled_rrr.simulation.conditions.ControllerSpec`
(:func:`~decoupled_rrr.io.units.dataclass_keys`). It is written with these and the package's
:data:`~decoupled_rrr.io.json_keys.JSON_KEYS` (``parts`` counts its tasks as the sweep does)."""


ROBOT_SUMMARY_KEYS: tuple[Quantity, ...] = tuple(
    Quantity(name, unit, meaning, "", "", _FILE)
    for name, unit, meaning in [
        (
            "results.*.*.{peak_phi_error,final_phi_error}.{median,p95,max}",
            "rad",
            "|phi - phi_plan| of a 3-DOF robot's task angle over the runs (null for a 2-DOF robot: no phi)",
        ),
        (
            "results.*.*.{peak_C_error,final_C_error}.{median,p95,max}",
            "m",
            "|P - P_plan| of a robot's task point P (its file's [task] point) over the runs",
        ),
        ("plans.*.crossings", "s", "its Type 2 crossing instants"),
        (
            "results.*.*.peak_tau_max",
            "N m",
            "largest peak |effort| over the runs (N for a prismatic actuator)",
        ),
        *((k.name, k.unit, k.meaning) for k in dataclass_keys("conditions", RobotConditions, _FILE)),
    ]
)
"""The keys whose meaning differs in the summary of a study of a robot from its file, and its
``conditions.task_sensors`` and ``conditions.crossing_ratio`` (written before :data:`SUMMARY_KEYS`,
so they win)."""


def clear_stale(output: Path, study_hash: str) -> list[str]:
    """Delete the outputs in ``output`` unless its ``summary.json`` is of study ``study_hash``;
    returns the names deleted (``summary.json`` first, so a half-cleared folder is never complete)."""
    summary = output / "summary.json"
    try:
        if json.loads(summary.read_text()).get("study_hash") == study_hash:
            return []
    except (OSError, ValueError, AttributeError):
        pass
    removed = []
    for name in ("summary.json",) + OUTPUT_FILES[:-1]:
        if (output / name).is_file():
            (output / name).unlink()
            removed.append(name)
    return removed


def runs_table(
    results: dict,
    items: Sequence[tuple[int, int, int, int]],
    plans: Sequence[StudyPlan],
    controllers: Sequence[ControllerSpec],
) -> tuple[pd.DataFrame, list[tuple[np.ndarray, np.ndarray]]]:
    """``runs.parquet`` (a DataFrame, rows by plan, controller, seed) and each row's series.

    ``results`` maps each item ``(plan index, controller index, first seed, end seed)`` to its
    part's columns (:data:`~.task.PART_COLUMNS`). Returns ``(runs, series)`` with ``series`` a list
    of ``(time, phi_error)`` arrays of shape (M_r,), one per row of ``runs``.
    """
    import pandas as pd

    frames: list = []
    series: list[tuple[np.ndarray, np.ndarray]] = []
    for item in sorted(items):
        p, c, _, _ = item
        res = results[item]
        n = len(res["seed"])
        frame = {
            "plan": [plans[p].name] * n,
            "controller": [controllers[c].name] * n,
            "kind": [controllers[c].kind.value] * n,
        }
        frame.update({k: list(res[k]) for k in RUN_COLUMNS})
        frames.append(pd.DataFrame(frame))
        series.extend(zip(res["time"], res["phi_error"], strict=True))
    runs = pd.concat(frames, ignore_index=True)
    dtypes = {
        "seed": "int64",
        "rng_seed": "int64",
        "success": "bool",
        "crossings_made": "int64",
        "crossings_planned": "int64",
        "fivebar_made": "int64",
        "fivebar_planned": "int64",
        "platform_flips": "int64",
        "fivebar_flips": "int64",
        "peak_phi_error": "float64",
        "final_phi_error": "float64",
        "peak_C_error": "float64",
        "final_C_error": "float64",
        "peak_tau": "float64",
        "saturated_fraction": "float64",
    }
    runs = runs.astype(dtypes)
    runs["reason"] = runs["reason"].astype(str)
    for k in ("plan", "controller", "kind"):
        runs[k] = runs[k].astype(str)
    return runs, series


def envelope_table(runs: pd.DataFrame, series: Sequence[tuple[np.ndarray, np.ndarray]]) -> pd.DataFrame:
    """``envelopes.parquet`` as a DataFrame: per (plan, controller) of ``runs`` (in order) the
    :func:`~.stats.envelope` of its rows' series."""
    import pandas as pd

    frames = []
    keys = list(dict.fromkeys(zip(runs["plan"], runs["controller"], strict=True)))
    plan_col, ctrl_col = runs["plan"].to_numpy(), runs["controller"].to_numpy()
    for plan, ctrl in keys:
        rows = np.flatnonzero((plan_col == plan) & (ctrl_col == ctrl)).tolist()
        t, med, mx, count = envelope([series[r][0] for r in rows], [series[r][1] for r in rows])
        frames.append(
            pd.DataFrame(
                {
                    "plan": plan,
                    "controller": ctrl,
                    "time": t,
                    "median": med,
                    "max": mx,
                    "runs": count.astype(np.int64),
                }
            )
        )
    return pd.concat(frames, ignore_index=True)


def _save(fig, stem: Path) -> list[str]:
    names = []
    for fmt in ("png", "svg"):
        path = stem.with_suffix(f".{fmt}")
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format=fmt, dpi=110)
        names.append(path.name)
    return names


def write_outputs(
    output: Path, runs, series, plans, spec, design, study_hash: str, stats: dict, scheduler: str
) -> dict:
    """Write every output of a complete study (module docstring); returns the summary written."""
    import pyarrow as pa

    env = envelope_table(runs, series)
    results = summarise(runs)
    figures = {  # drawn before any file is written: a plotting failure leaves the folder as it was
        "success_rate": plot_success(results),
        "phi_error": plot_envelopes(
            env,
            {p.name: p.crossings for p in plans},
            {p.name: p.fivebar_crossings for p in plans},
            **({"error": "|P - P_plan| (m)"} if design is None else {}),  # design None: a robot's plans
        ),
    }
    output.mkdir(parents=True, exist_ok=True)
    tag = {"kind": "robustness", "study_hash": study_hash}
    files: list[str] = []
    (output / "summary.json").unlink(
        missing_ok=True
    )  # an earlier run's: the folder is unfinished until the end
    try:
        for name, table in (("runs.parquet", runs), ("envelopes.parquet", env)):
            write_parquet(output / name, pa.Table.from_pandas(table, preserve_index=False), tag)
            files.append(name)
        for stem, fig in figures.items():
            files += _save(fig, output / stem)
        summary = {
            "complete": True,
            "study_hash": study_hash,
            "spec": spec.source,
            "seed": spec.seed,
            "seeds": spec.seeds,
            "conditions": spec.conditions.as_dict() if design is not None else _robot_conditions(spec),
            "controllers": [c.as_dict() for c in spec.controllers],
            "calibration": spec.calibration_summary(),
            "design": None if design is None else design_to_toml(design),  # None: a robot's plans
            "plans": {p.name: p.describe() for p in plans},
            "results": results,
            "runs": len(runs),
            "parts": stats,
            "scheduler": scheduler,
            "files": files + ["summary.json"],
        }
        robot = ROBOT_SUMMARY_KEYS if design is None else ()  # design None: a robot's plans
        return write_summary(output, FolderKind.ROBUSTNESS, summary, keys=(*robot, *JSON_KEYS, *SUMMARY_KEYS))
    except BaseException:  # no runs.parquet without its summary.json: remove what this call wrote
        for name in files:
            (output / name).unlink(missing_ok=True)
        raise


def _robot_conditions(spec) -> dict:
    """``summary.json``'s ``conditions`` of a robot's study: the sensors it has (the encoders, and
    ``task_sensors``), the conditions that apply to it and ``task_sensors`` and ``crossing_ratio``."""
    from .plans import ROBOT_UNUSED_CONDITIONS

    out = {k: v for k, v in spec.conditions.as_dict().items() if k not in ROBOT_UNUSED_CONDITIONS}
    return {"sensors": ["actuators"], **out, **spec.robot.as_dict()}


def result_rows(complete: bool, summary: dict, output) -> list[tuple[str, str]]:
    """The (label, text) rows that describe a study's result (``RobustnessResult``'s repr and
    notebook table): runs, then per plan and controller the successes and the median peak phi error."""
    if not complete:
        return [
            ("stopped", f"{summary['parts_done']} of {summary['parts_total']} parts (rerun to resume)"),
            ("output", str(output)),
        ]
    rows = [
        (
            "runs",
            f"{summary['runs']} ({len(summary['plans'])} plan(s) x {len(summary['controllers'])} "
            f"controller(s) x {summary['seeds']} seeds)",
        )
    ]
    for plan, ctrls in summary["results"].items():
        fivebar = bool(summary.get("plans", {}).get(plan, {}).get("fivebar_crossings"))
        for ctrl, r in ctrls.items():
            robot = "error" in summary.get("plans", {}).get(plan, {})  # a robot's: |P - P_plan| in m
            med = r["peak_C_error" if robot else "peak_phi_error"]["median"]
            made = (
                f" (leg 3's crossings as planned in {r['leg3_crossed']}, "
                f"the five-bar's in {r['fivebar_crossed']})"
                if fivebar and "fivebar_crossed" in r
                else ""
            )
            rows.append(
                (
                    f"{plan}, {ctrl}",
                    f"{r['successes']} of {r['runs']} crossed{made}; median peak "
                    + ("|P - P_plan| " if robot else "|phi error| ")
                    + ("–" if med is None else f"{med:.3g} {'m' if robot else 'rad'}"),
                )
            )
    return rows + [("output", str(output))]


def result_lines(summary: dict, output) -> list[str]:
    """What ``decoupled-rrr robustness`` prints of a complete study, one line each: per plan and
    controller the successes, the one-sided 95 % bound on P(fail) and the peak phi error (with, for a
    plan that crosses the five-bar, the runs that made each kind of crossing as planned), then the
    runs and parts, then the files written under ``output``."""

    def g(v) -> str:
        return "n/a" if v is None else f"{v:.3g}"

    lines = []
    for plan, per in summary["results"].items():
        fivebar = bool(summary.get("plans", {}).get(plan, {}).get("fivebar_crossings"))
        for ctrl, r in per.items():
            made = (
                f"; crossings as planned: leg 3's in {r['leg3_crossed']}/{r['runs']}, the five-bar's in "
                f"{r['fivebar_crossed']}/{r['runs']}"
                if fivebar and "fivebar_crossed" in r
                else ""
            )
            robot = "error" in summary.get("plans", {}).get(plan, {})  # a robot's: |P - P_plan| in m
            error, unit, key = (
                ("|P - P_plan|", "m", "peak_C_error")
                if robot
                else ("|phi - phi_ref|", "rad", "peak_phi_error")
            )
            lines.append(
                f"{plan} / {ctrl}: {r['successes']}/{r['runs']} succeeded "
                f"(P(fail) <= {r['p_fail_upper_95']:.3g} at 95 %), peak {error} median "
                f"{g(r[key]['median'])} max {g(r[key]['max'])} {unit}{made}"
                + (
                    f", peak |C - C_plan| median {g(r['peak_C_error']['median'])} p95 "
                    f"{g(r['peak_C_error']['p95'])} max {g(r['peak_C_error']['max'])} m, final max "
                    f"{g(r['final_C_error']['max'])} m"
                    if not robot and r.get("peak_C_error", {}).get("max") is not None
                    else ""
                )
                + (
                    f", peak |phi - phi_plan| median {g(r['peak_phi_error']['median'])} max "
                    f"{g(r['peak_phi_error']['max'])} rad"
                    if robot and r.get("peak_phi_error", {}).get("max") is not None
                    else ""
                )
                + (
                    f", peak |tau| {r['peak_tau_max']:.3g} N m (N if prismatic)"
                    if robot and r.get("peak_tau_max") is not None
                    else ""
                )
            )
    parts = summary["parts"]
    lines.append(
        f"{summary['runs']} runs ({parts['computed']} part(s) computed, {parts['reused']} reused) in "
        f"{parts['seconds']:.1f} s on {summary['scheduler']}"
    )
    lines.append(f"wrote {output}/: {', '.join(summary['files'])}")
    return lines
