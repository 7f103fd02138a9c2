"""Running the sweep on Dask: the task runner, resumable stages of chunk parts, and :func:`run_sweep`."""

from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..design import design_to_toml
from ..display import html_table, short_repr
from ..errors import InputError
from ..formats.folders import FolderKind, claim_folder
from ..lazy import require
from .kernel import GEOMETRY_COLUMNS, KERNEL_VERSION, TORQUE_COLUMNS, evaluate_chunk, torque_chunk
from .pool import spawn_pool, terminate_pool
from .results import (
    assemble_geometry,
    choose_for_torque,
    geometry_table,
    make_summary,
    merge_torque,
    pareto_front,
    row_text,
    write_outputs,
)
from .sampling import sample_designs, select_points, workspace_points
from .settings import LOCAL_SCHEDULERS, LocalScheduler, check_scheduler, spans
from .spec import SweepSpec
from .store import digest, read_part, write_part

__all__ = ["Runner", "Stage", "SweepResult", "run_sweep", "EXTRAS"]

EXTRAS = ("dask", "pandas", "pyarrow", "tqdm", "matplotlib.figure", "matplotlib.backends.backend_agg")
"""The optional modules a sweep needs: imported before any chunk (:func:`decoupled_rrr.lazy.require`)."""


class Runner:
    """Runs (key, function, args) tasks on a local Dask scheduler or a distributed client,
    calling ``on_result(key, result)`` in the driver as each finishes."""

    def __init__(self, scheduler: str, workers: int | None):
        self.scheduler = check_scheduler(scheduler, "the scheduler")
        self.workers = workers
        self.client = None
        self.pool = None
        self._futures: list = []
        if scheduler not in LOCAL_SCHEDULERS:
            try:
                from distributed import Client
            except ImportError as exc:  # pragma: no cover - distributed is a declared extra
                raise InputError(f"--scheduler {scheduler} needs dask.distributed: {exc}") from None
            try:
                self.client = Client(scheduler, timeout="10s", set_as_default=False)
            except Exception as exc:  # noqa: BLE001 - any failure to connect is the user's address
                raise InputError(f"cannot connect to the dask scheduler at {scheduler!r}: {exc}") from None

    @property
    def description(self) -> str:
        """The scheduler in words: the local one's name, or the cluster's address and workers."""
        if self.client is None:
            return f"local dask scheduler {self.scheduler!r}"
        workers = len(self.client.scheduler_info()["workers"])
        return f"dask.distributed cluster at {self.scheduler} ({workers} workers)"

    def _pool(self):
        """One process pool for both stages (dask would otherwise spawn a new one per compute)."""
        if self.pool is None:
            self.pool = spawn_pool(self.workers)
        return self.pool

    def close(self, abort: bool | None = None):
        """Release the pool or the client. ``abort`` (default: an exception, Ctrl-C included, is
        being raised through the caller) stops at once: the distributed tasks are cancelled and the
        client closed with a timeout, the local workers terminated (:func:`.pool.terminate_pool`)."""
        if abort is None:
            abort = sys.exc_info()[0] is not None
        if self.client is not None:
            client, self.client = self.client, None
            try:
                if abort and self._futures:
                    client.cancel(self._futures, force=True)
                client.close(timeout=5 if abort else "30s")
            except Exception:  # noqa: BLE001 - closing a broken connection must not hide the first error
                pass
            self._futures = []
        if self.pool is not None:
            pool, self.pool = self.pool, None
            if abort:
                terminate_pool(pool)
            else:
                pool.shutdown(cancel_futures=True)

    def run(self, tasks, on_result, *, desc: str, total: int, initial: int, quiet: bool):
        """Compute ``tasks`` (``(key, function, args)`` each) on the scheduler, calling
        ``on_result(key, result)`` as each finishes, with a progress bar on stderr (``desc``,
        ``total`` and ``initial`` chunks; none if ``quiet``). A task's exception is raised after the
        others have finished."""
        import dask
        from tqdm import tqdm

        bar = tqdm(
            total=total,
            initial=initial,
            desc=desc,
            unit="chunk",
            disable=quiet,
            file=sys.stderr,
            dynamic_ncols=True,
        )
        try:
            if not tasks:
                return
            delayed = [dask.delayed(f, pure=True)(*args, dask_key_name=key) for key, f, args in tasks]
            keys = {key for key, _, _ in tasks}
            if self.client is None:
                from dask.callbacks import Callback

                class _Collect(Callback):
                    def _posttask(self, key, result, dsk, state, worker_id):
                        if key in keys:
                            on_result(key, result)
                            bar.update()

                if self.scheduler == LocalScheduler.PROCESSES:
                    extra = {"pool": self._pool()}
                else:
                    extra = {"num_workers": self.workers}
                with _Collect():
                    dask.compute(*delayed, scheduler=self.scheduler, **extra)
            else:
                from distributed import as_completed

                futures = self._futures = self.client.compute(delayed)
                error = None
                for fut in as_completed(futures, loop=self.client.loop):
                    if fut.status == "error":
                        error = error or fut
                        continue
                    on_result(fut.key, fut.result())
                    bar.update()
                    fut.release()
                if error is not None:
                    error.result()  # re-raises the task's exception
        finally:
            bar.close()


class Stage:
    """A set of chunks, each a Dask task whose result is written as one Parquet part.

    ``items`` are the chunks' descriptions; ``name``, ``meta``, ``rows`` and ``task`` map one to its
    part's file name, its metadata (with the stage's hash added), its number of rows and its
    ``(function, args)``. :meth:`run` reads the valid parts, computes at most ``budget`` missing
    ones and writes each as it finishes. ``label`` names the study in task keys and progress bars
    (the sweep's stages are ``'sweep'``, the robustness study's ``'robustness'``).
    """

    def __init__(
        self, kind, folder: Path, digest: str, columns, *, items, name, meta, rows, task, label: str = "sweep"
    ):
        self.kind, self.folder, self.digest, self.columns, self.label = kind, folder, digest, columns, label
        self.items, self.name, self.rows, self.task = list(items), name, rows, task
        self.index = {item: i for i, item in enumerate(self.items)}
        self._meta = meta
        self.results: dict = {}
        self.computed: list = []  # the items computed (not read back) by run, in the order they finished

    def meta(self, item) -> dict:
        """The metadata of ``item``'s part: the stage's kind and hash, then the item's own."""
        return {"kind": self.kind, "hash": self.digest, **self._meta(item)}

    @property
    def complete(self) -> bool:
        """True once every item has its result (read back or computed)."""
        return len(self.results) == len(self.items)

    def run_alone(
        self, scheduler, workers: int | None, max_parts: int | None, quiet: bool
    ) -> tuple[dict, str]:
        """:meth:`run` on a :class:`Runner` of its own (``scheduler``, ``workers``), closed after,
        with at most ``max_parts`` parts computed (None: all); the statistics and the runner's
        description."""
        runner = Runner(scheduler, workers)
        try:
            stats = self.run(runner, [math.inf if max_parts is None else max_parts], quiet)
        finally:
            description = runner.description
            runner.close()
        return stats, description

    def run(self, runner: Runner, budget: list, quiet: bool) -> dict:
        """Read the valid parts, compute at most ``budget[0]`` missing ones on ``runner`` (the
        budget is decreased in place) and write each as it finishes; the stage's statistics."""
        missing = []
        for item in self.items:
            got = read_part(self.folder / self.name(item), self.meta(item), self.rows(item), self.columns)
            if got is None:
                missing.append(item)
            else:
                self.results[item] = got
        todo = missing[: int(min(len(missing), budget[0]))]
        budget[0] -= len(todo)
        keys = {f"{self.label}-{self.kind}-{self.digest[:12]}-{self.index[item]}": item for item in todo}
        stats: dict[str, Any] = {
            "total": len(self.items),
            "reused": len(self.results),
            "computed": 0,
            "task_seconds": 0.0,
        }

        def on_result(key, res):
            item = keys[key]
            stats["task_seconds"] += res.pop("seconds", 0.0)
            write_part(self.folder / self.name(item), res, self.meta(item))
            self.results[item] = res
            self.computed.append(item)
            stats["computed"] += 1

        tic = time.perf_counter()
        runner.run(
            [(key, *self.task(item)) for key, item in keys.items()],
            on_result,
            desc=f"{self.label}: {self.kind}",
            total=len(self.items),
            initial=len(self.results),
            quiet=quiet,
        )
        stats["seconds"] = time.perf_counter() - tic
        if self.kind == "geometry":
            evaluated = sum((b[1] - b[0]) * (b[3] - b[2]) for b in todo)
            stats["evaluations"] = evaluated
            stats["evaluations_per_second"] = evaluated / stats["seconds"] if evaluated else None
        return stats


@dataclass(frozen=True, repr=False)
class SweepResult:
    """Outcome of :func:`run_sweep`.

    Attributes
    ----------
    complete : bool
        False if the run stopped at ``max_chunks``; then only chunk parts were written.
    table : pandas.DataFrame or None
        One row per design (the content of ``designs.parquet``).
    summary : dict
        The content of ``summary.json`` (or progress counts if incomplete).
    output : Path
    computed, reused : dict
        Chunks computed in this run and reused from earlier runs, per stage.
    """

    complete: bool
    table: object
    summary: dict
    output: Path
    computed: dict
    reused: dict

    def _rows(self) -> list[tuple[str, str]]:
        s = self.summary
        if not self.complete:
            return [
                (
                    "stopped",
                    f"{s['stage']} stage, {s['chunks_done']} of {s['chunks_total']} chunks (rerun to resume)",
                ),
                ("output", str(self.output)),
            ]
        status = ", ".join(f"{v} {k}" for k, v in s["torque"]["status"].items())
        rows = [
            ("designs", f"{s['designs']} designs x {s['workspace_points']} workspace points"),
            ("full rotation everywhere", f"{s['all_full_rotation']} designs"),
            ("torque plans", status),
        ]
        b = s.get("best_all_full_rotation")
        if b is not None:
            rows.append(("least peak |tau| among them", row_text(b, s["swept_parameters"])))
        rows += [
            (f"Pareto {k + 1}", row_text(r, s["swept_parameters"])) for k, r in enumerate(s["pareto"][:5])
        ]
        return rows + [("output", str(self.output))]

    def __repr__(self) -> str:
        """One line: designs x points, how many turn fully everywhere, the best design, the folder."""
        r = dict(self._rows())
        if not self.complete:
            return short_repr("SweepResult", ["incomplete", r["stopped"]], f"output {self.output}")
        head = [r["designs"], f"{r['full rotation everywhere']} with full rotation everywhere"]
        best = r.get("least peak |tau| among them")
        return short_repr("SweepResult", head, (f"best: {best}; " if best else "") + f"output {self.output}")

    def _repr_html_(self) -> str:
        return html_table("SweepResult" + ("" if self.complete else " (incomplete)"), self._rows())


def run_sweep(
    spec: SweepSpec,
    output: str | os.PathLike,
    *,
    scheduler: str | None = None,
    quiet: bool = True,
    max_chunks: int | None = None,
) -> SweepResult:
    """Run (or resume) a sweep and write its outputs under ``output`` (see the package docstring).

    Parameters
    ----------
    spec : SweepSpec
    output : path
        Output folder; chunk parts go to ``output/chunks``. Absent, empty or a sweep folder (resumed);
        a folder of another kind or a foreign one is refused before any work
        (:func:`~decoupled_rrr.formats.folders.claim_folder`).
    scheduler : str, optional
        ``'processes'``, ``'threads'``, ``'synchronous'`` (local Dask schedulers) or the address of
        a ``dask.distributed`` scheduler; default ``spec.scheduler``.
    quiet : bool
        No progress bars.
    max_chunks : int, optional
        Compute at most this many missing chunks, then stop (``complete=False``); a rerun resumes.
    """
    output = claim_folder(output, FolderKind.SWEEP)
    require(*EXTRAS)
    params = sample_designs(spec)
    points = workspace_points(spec.workspace)
    N, P = len(params), len(points)
    working = tuple(int(s) for s in spec.base.working)
    tol = spec.workspace.fivebar_tol
    budget = [math.inf if max_chunks is None else max_chunks]
    stages = {}

    geom_hash = digest("geometry", KERNEL_VERSION, params, points, working, tol)
    cd, cp = spec.chunks.designs, spec.chunks.points
    blocks = [
        (a, b, c, d) for a, b in spans(N, cd) for c, d in spans(P, cp)
    ]  # balanced: no small tail chunks
    geometry = Stage(
        "geometry",
        output / "chunks" / f"geometry-{geom_hash[:16]}",
        geom_hash,
        GEOMETRY_COLUMNS,
        items=blocks,
        name=lambda b: f"part-d{b[0]:08d}-{b[1]:08d}-p{b[2]:07d}-{b[3]:07d}.parquet",
        meta=lambda b: {"block": list(b)},
        rows=lambda b: b[1] - b[0],
        task=lambda b: (evaluate_chunk, (params[b[0] : b[1]], points[b[2] : b[3]], working, tol, b[0])),
    )
    if isinstance(spec.torque.selected, tuple):
        selected = np.asarray(spec.torque.selected, dtype=float)
    else:
        selected = points[select_points(points, spec.torque.selected)]

    runner = Runner(scheduler or spec.scheduler, spec.workers)
    try:
        stages["geometry"] = geometry.run(runner, budget, quiet)
        if not geometry.complete:
            return _incomplete(output, geometry, stages)
        table = geometry_table(params, assemble_geometry(geometry.results, N))
        torque_hash = None
        status = np.full(N, "disabled", dtype=object)
        torque = {}
        if spec.torque.enabled:
            chosen, status = choose_for_torque(spec.torque, table, params, selected, working, tol)
            ts = spec.torque
            torque_hash = digest(
                "torque",
                KERNEL_VERSION,
                geom_hash,
                design_to_toml(spec.base),
                asdict(ts) | {"designs": ts.designs.value, "rank": ts.rank.value},
                selected,
                chosen,
            )
            k = spec.chunks.torque
            groups = [tuple(int(i) for i in chosen[a:b]) for a, b in spans(len(chosen), k)]
            stage = Stage(
                "torque",
                output / "chunks" / f"torque-{torque_hash[:16]}",
                torque_hash,
                TORQUE_COLUMNS,
                items=groups,
                name=lambda g: f"part-{g[0]:08d}-{len(g):04d}.parquet",
                meta=lambda g: {"designs": list(g)},
                rows=len,
                task=lambda g: (torque_chunk, (spec.base, params[list(g)], np.array(g), selected, ts)),
            )
            stages["torque"] = stage.run(runner, budget, quiet)
            if not stage.complete:
                return _incomplete(output, stage, stages)
            torque = stage.results
            status[list(chosen)] = "ok"
        merge_torque(table, torque, status)
        pf = pareto_front(table["fraction_full_rotation"], table["peak_tau"])
        table["pareto"] = np.isin(np.arange(N), pf)
    finally:
        scheduler_description = runner.description
        runner.close()

    summary = make_summary(spec, table, selected, pf, geom_hash, torque_hash, stages, scheduler_description)
    write_outputs(spec, output, table, points, selected, summary)
    return SweepResult(True, table, summary, output, _counts(stages, "computed"), _counts(stages, "reused"))


def _counts(stages: dict, what: str) -> dict:
    return {k: stages[k][what] if k in stages else 0 for k in ("geometry", "torque")}


def _incomplete(output, stage: Stage, stages: dict) -> SweepResult:
    summary = {
        "complete": False,
        "stage": stage.kind,
        "chunks_done": len(stage.results),
        "chunks_total": len(stage.items),
    }
    return SweepResult(False, None, summary, output, _counts(stages, "computed"), _counts(stages, "reused"))
