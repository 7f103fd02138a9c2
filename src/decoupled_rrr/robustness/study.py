"""Running the study on Dask with the sweep's runner, stage and store: :func:`run_robustness`."""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..design import Design, design_to_toml
from ..display import html_table, short_repr
from ..errors import InputError
from ..formats.folders import FolderKind, claim_folder, folder_kind, read_summary
from ..lazy import require
from ..sweep.runner import Stage
from ..sweep.settings import LocalScheduler, check_scheduler
from ..sweep.store import digest
from .plans import RobotStudyPlan, StudyPlan, check_robot_study, load_plans
from .results import OUTPUT_FILES, clear_stale, result_lines, result_rows, runs_table, write_outputs
from .seeding import run_seeds
from .spec import RobustnessSpec, check_study
from .task import PART_COLUMNS, calibrate_block, run_part, run_robot_part

if TYPE_CHECKING:
    from collections.abc import Iterable

__all__ = [
    "STUDY_VERSION",
    "DEFAULT_CHUNK",
    "EXTRAS",
    "RobustnessResult",
    "run_robustness",
    "read_robustness",
    "simulation_code_digest",
    "resolve_plans",
]

STUDY_VERSION = 2
"""Bumped when a part's content changes meaning (old parts are then recomputed)."""

DEFAULT_CHUNK = 5
"""Seeds per Dask task (and per Parquet part)."""

EXTRAS = (
    "dask",
    "pandas",
    "pyarrow",
    "tqdm",
    "matplotlib.figure",
    "matplotlib.backends.backend_agg",
    "mujoco",
)
"""The optional modules a study needs: imported before any run (:func:`decoupled_rrr.lazy.require`),
so that a missing one ends the study before its runs, not after them."""


def simulation_code_digest() -> str:
    """SHA-256 of the source of ``decoupled_rrr.simulation`` (every ``.py`` file, by name): parts
    computed by other simulation code are never reused."""
    folder = Path(__file__).resolve().parents[1] / "simulation"
    h = hashlib.sha256()
    for f in sorted(folder.glob("*.py")):
        h.update(f.name.encode() + b"\x00" + f.read_bytes() + b"\x00")
    return h.hexdigest()


@dataclass(frozen=True, repr=False)
class RobustnessResult:
    """Outcome of :func:`run_robustness`.

    Attributes
    ----------
    complete : bool
        False if the run stopped at ``max_parts``; then only parts were written.
    runs : pandas.DataFrame or None
        One row per plan x controller x seed (the content of ``runs.parquet``).
    summary : dict
        The content of ``summary.json`` (progress counts if incomplete).
    output : Path
    computed, reused : int
        Parts computed in this call and reused from earlier ones.
    """

    complete: bool
    runs: object
    summary: dict
    output: Path
    computed: int
    reused: int

    def __repr__(self) -> str:
        """One line: runs, then per plan and controller how many crossed (:func:`.results.result_rows`)."""
        rows = result_rows(self.complete, self.summary, self.output)
        return short_repr(
            "RobustnessResult",
            ["complete" if self.complete else "incomplete"],
            "; ".join(f"{k}: {v}" for k, v in rows),
        )

    def _repr_html_(self) -> str:
        return html_table("RobustnessResult", result_rows(self.complete, self.summary, self.output))

    def lines(self) -> list[str]:
        """What ``decoupled-rrr robustness`` prints of a complete study (:func:`.results.result_lines`)."""
        return result_lines(self.summary, self.output)


def run_robustness(
    spec: RobustnessSpec,
    plans: Iterable[str | os.PathLike | StudyPlan],
    output: str | os.PathLike,
    *,
    design: Design | None = None,
    scheduler: str = LocalScheduler.PROCESSES.value,
    workers: int | None = None,
    chunk: int = DEFAULT_CHUNK,
    max_parts: int | None = None,
    quiet: bool = True,
) -> RobustnessResult:
    """Run (or resume) the Monte-Carlo study and write its outputs under ``output``.

    Every plan runs under every controller of ``spec`` for seed indices 0 .. spec.seeds - 1, each
    run a ``run_closed_loop(design, trajectory, tau, controller, spec.conditions, seed=s)`` with
    ``s`` from :func:`~.seeding.run_seeds`. Runs are grouped ``chunk`` seeds to a Dask task; each
    finished task is written at once as a Parquet part under ``output/chunks/runs-<hash>/``, tagged
    with the digest of the nominal design, the conditions, the master seed and the simulation code
    (the folder's hash) and of its plan's samples, its controller and its seed range (the part's
    tag). A rerun reads the valid parts and computes only the missing ones; a changed input
    changes a tag, so stale parts are never reused. More seeds reuse the runs of fewer.

    Parameters
    ----------
    spec : RobustnessSpec
    plans : sequence of path or StudyPlan
        Plan folders (see :func:`~.plans.load_plans`, each read once) or plans already read.
    output : path
        The study's folder: absent, empty or a robustness folder (resumed); a folder of another kind
        or a foreign one is refused before any work (:func:`~decoupled_rrr.formats.folders.claim_folder`).
    design : Design, optional
        The nominal robot the plans were made for (default: the first plan folder's ``design.toml``;
        a plan folder whose ``design.toml`` names another is refused).
    scheduler : str
        ``'processes'`` (default), ``'threads'``, ``'synchronous'`` or a ``dask.distributed``
        scheduler address (``tcp://host:8786``).
    workers : int, optional
        Local workers (default: one per CPU).
    chunk : int
        Seeds per task.
    max_parts : int, optional
        Compute at most this many missing parts, then stop (``complete=False``); a rerun resumes.
    quiet : bool
        No progress bar.

    Returns
    -------
    RobustnessResult
        Outputs (written atomically, ``summary.json`` last): ``runs.parquet``,
        ``envelopes.parquet``, ``success_rate.png``/``.svg``, ``phi_error.png``/``.svg``,
        ``summary.json`` (see :mod:`~decoupled_rrr.robustness.results`).
    """
    if not isinstance(spec, RobustnessSpec):
        raise InputError(f"spec must be a RobustnessSpec, got {type(spec).__name__}")
    if design is not None and not isinstance(design, Design):
        raise InputError(f"design must be a Design, got {type(design).__name__}")
    check_scheduler(scheduler, "the scheduler")
    if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
        raise InputError(f"chunk must be a positive integer (seeds per task), got {chunk!r}")
    if max_parts is not None and (
        isinstance(max_parts, bool) or not isinstance(max_parts, int) or max_parts < 0
    ):
        raise InputError(f"max_parts must be an integer >= 0, got {max_parts!r}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InputError(f"workers must be a positive integer, got {workers!r}")
    output = claim_folder(output, FolderKind.ROBUSTNESS)
    require(*EXTRAS)
    plans = resolve_plans(plans, design)
    design = plans[0].design
    robot = isinstance(plans[0], RobotStudyPlan)  # a robot from its file: runs by simulation.robot_control
    if robot:
        check_robot_study(spec, plans)
        if spec.calibrate:
            raise InputError(
                "calibration (--calibrate, [calibration]) is for the paper's robot, not a robot from a file"
            )
    else:
        check_study(spec, plans, design)
    controllers = spec.controllers
    base = digest(
        "robustness",
        STUDY_VERSION,
        simulation_code_digest(),
        ("robot", plans[0].robot_text, spec.robot.as_dict()) if robot else design_to_toml(design),
        spec.conditions.as_dict(),
        spec.seed,
        *([spec.calibration.as_dict()] if spec.calibrate else []),
    )
    study_hash = digest(base, spec.normalised(), [(p.name, p.digest) for p in plans])
    clear_stale(output, study_hash)

    ctrl_hash = [digest(c.as_dict()) for c in controllers]
    blocks = [(a, min(a + chunk, spec.seeds)) for a in range(0, spec.seeds, chunk)]
    items = [(p, c, a, b) for p in range(len(plans)) for c in range(len(controllers)) for a, b in blocks]

    blocks_calibrated: dict = {}

    def calibrations(a: int, b: int):
        """The calibrations of seeds a..b-1: one Dask task shared by every plan's and controller's part."""
        if (a, b) not in blocks_calibrated:
            import dask

            blocks_calibrated[a, b] = dask.delayed(calibrate_block, pure=True)(
                design,
                spec.conditions,
                spec.calibration,
                run_seeds(spec.seed, range(a, b)).tolist(),
                dask_key_name=f"robustness-calibration-{base[:12]}-{a:07d}-{b:07d}",
            )
        return blocks_calibrated[a, b]

    def seeds_of(item):
        p, c, a, b = item
        return run_seeds(spec.seed, range(a, b))

    stage = Stage(
        "runs",
        output / "chunks" / f"runs-{base[:16]}",
        base,
        PART_COLUMNS,
        items=items,
        name=lambda it: (
            f"part-{plans[it[0]].digest[:12]}-{ctrl_hash[it[1]][:12]}-{it[2]:07d}-{it[3]:07d}.parquet"
        ),
        meta=lambda it: {
            "plan": plans[it[0]].digest,
            "controller": controllers[it[1]].as_dict(),
            "seeds": [it[2], it[3]],
        },
        rows=lambda it: it[3] - it[2],
        task=lambda it: (
            (
                run_robot_part,
                (
                    str(plans[it[0]].robot_file),
                    plans[it[0]].plan,
                    controllers[it[1]],
                    spec.conditions,
                    list(range(it[2], it[3])),
                    seeds_of(it).tolist(),
                    plans[it[0]].mode_changes,
                    spec.robot,
                ),
            )
            if robot
            else (
                run_part,
                (
                    design,
                    plans[it[0]].trajectory,
                    plans[it[0]].tau,
                    controllers[it[1]],
                    spec.conditions,
                    list(range(it[2], it[3])),
                    seeds_of(it).tolist(),
                    None,
                    calibrations(it[2], it[3]) if spec.calibrate else None,
                ),
            )
        ),
        label="robustness",
    )
    stats, description = stage.run_alone(scheduler, workers, max_parts, quiet)
    if not stage.complete:
        summary = {"complete": False, "parts_done": len(stage.results), "parts_total": len(items)}
        return RobustnessResult(False, None, summary, output, stats["computed"], stats["reused"])
    runs, series = runs_table(stage.results, items, plans, controllers)
    stats["runs_computed"] = sum(it[3] - it[2] for it in stage.computed)
    stats["runs_per_second"] = stats["runs_computed"] / stats["seconds"] if stats["runs_computed"] else None
    summary = write_outputs(output, runs, series, plans, spec, design, study_hash, stats, description)
    return RobustnessResult(True, runs, summary, output, stats["computed"], stats["reused"])


def resolve_plans(plans, design: Design | None) -> tuple[Any, ...]:
    """The study's plans: plans already read (all made for one design, ``design`` if given; or all of
    one robot from its file), or plan folders read by :func:`~.plans.load_plans` (StudyPlan or
    RobotStudyPlan); :class:`InputError` for a mix, two plans of one name or a plan made for another
    design."""
    plans = list(plans)
    if plans and all(isinstance(p, RobotStudyPlan) for p in plans):  # read by load_plans, one robot
        return tuple(plans)
    read = [isinstance(p, StudyPlan) for p in plans]
    if not plans or not all(read):
        if any(read):
            raise InputError("plans must be all plan folders or all StudyPlan, not a mix")
        return load_plans(plans, design=design)
    names = [p.name for p in plans]
    if len(set(names)) < len(names):
        raise InputError(f"two plans have the same name: {names}")
    study = design_to_toml(design if design is not None else plans[0].design)
    for p in plans:
        if design_to_toml(p.design) != study:
            raise InputError(f"plan {p.name} was made for another design than the study's")
    return tuple(plans)


def read_robustness(folder: str | os.PathLike) -> RobustnessResult:
    """A finished study's folder read back as the :class:`RobustnessResult` that
    :func:`run_robustness` returned: ``runs.parquet`` as ``runs``, ``summary.json`` as ``summary``,
    every part counted as reused. Refuses (:class:`InputError`) a folder of another kind and an
    unfinished study (rerun :func:`run_robustness` to finish it)."""
    folder = Path(folder)
    kind = folder_kind(folder)
    if kind != FolderKind.ROBUSTNESS:
        raise InputError(f"{folder} is not a robustness folder (it is {kind or 'empty or absent'})")
    missing = [n for n in OUTPUT_FILES if not (folder / n).is_file()]
    if missing:
        raise InputError(
            f"{folder} holds an unfinished study (no {', '.join(missing)}): rerun decoupled-rrr robustness "
            "with the same inputs to finish it"
        )
    require("pandas", "pyarrow")
    import pandas as pd

    summary = {k: v for k, v in read_summary(folder).items() if k != "units"}  # the file's annotation
    parts = found if isinstance(found := summary.get("parts"), dict) else {}
    return RobustnessResult(
        True, pd.read_parquet(folder / "runs.parquet"), summary, folder, 0, parts.get("total", 0)
    )
