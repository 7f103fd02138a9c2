"""Section "Will it cross on a real robot?" of the report: a few perturbed robots per plan and controller.

Each run is :func:`decoupled_rrr.simulation.closed_loop.run_closed_loop` of a plan's samples and
torques on one robot drawn with its seed under the default real-robot
:class:`~decoupled_rrr.simulation.conditions.Conditions`
(1 kHz digital control, zero-order hold, one period of delay, 16-bit encoders, +-5 % masses and
inertias, +-0.5 mm lengths, friction, torque limited to 1.5x the plan's peak), for the
controllers feedforward, joint PD and computed torque (``docs/control.md``). The seeds are
0, 1, ..., n - 1; the 300-seed study is ``decoupled-rrr robustness``.

The runs take ~0.25-0.35 s of CPU each, so :class:`RealRobotRuns` starts them in a pool of worker
processes as soon as the plans exist and collects them after the figures: they overlap with the
rest of ``reproduce``. The pool leaves the job's own process a core (one worker on two cores, two
from three up): on the 2-core machine this was measured fastest, the figures being the longer path.
The workers are forked from a fresh forkserver (never from the job's own process, which may hold
threads), receive the plans once (initializer), and each task is (plan, controller, seed).

Beside them, one small crossing envelope (issue 25, :mod:`decoupled_rrr.robustness.crossing_envelope`):
Case 2 under computed torque at every combination of :data:`ENVELOPE_VARY` (rate and delay) on
:data:`ENVELOPE_SEEDS` robots (seeds 0, 1: the same robots at every condition); its cell at the
default conditions reuses the runs above, so it adds 6 runs. ``decoupled-rrr robustness --vary``
runs a full one.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import threading
import time as _time
from concurrent.futures import ProcessPoolExecutor
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..robustness.envelope_grid import EnvelopeGrid

__all__ = [
    "PLANS",
    "CONTROLLERS",
    "ENVELOPE_PLAN",
    "ENVELOPE_CONTROLLER",
    "ENVELOPE_VARY",
    "ENVELOPE_SEEDS",
    "RealRobotRuns",
    "summarise",
]

PLANS = ("case2", "optimal")
"""The plans tried (Case 1 has infinite torques: nothing to feed forward)."""

CONTROLLERS = (
    ("feedforward", "feedforward"),
    ("joint_pd", "joint PD"),
    ("computed_torque", "computed torque"),
)
"""(ControllerKind value, name for a reader), in the table's order."""

ENVELOPE_PLAN, ENVELOPE_CONTROLLER = "case2", "computed_torque"
"""The plan and controller of the report's envelope."""

ENVELOPE_VARY = {"rate_hz": (250.0, 1000.0), "delay_periods": (1, 3)}
"""The report's envelope: these values of the two fields of the default conditions (2 x 2)."""

ENVELOPE_SEEDS = 2
"""Robots per condition of the report's envelope (seeds 0 .. ENVELOPE_SEEDS - 1): a glance, stated in
the report; its 6 added runs took 2.0 s of CPU in the worker (the job waited 1.2 s more), measured."""

_WORKER: dict = {}


def _init(design, plans) -> None:
    _WORKER.update(design=design, plans=plans)


def _run(key: str, kind: str, seed: int, changes: dict | None = None) -> dict:
    from ..simulation.closed_loop import run_closed_loop
    from ..simulation.conditions import Conditions, ControllerKind, ControllerSpec

    trajectory, tau = _WORKER["plans"][key]
    cpu = _time.process_time()
    conditions = Conditions(**(changes or {}))
    r = run_closed_loop(
        _WORKER["design"], trajectory, tau, ControllerSpec(kind=ControllerKind(kind)), conditions, seed=seed
    )
    row = r.row()
    row.update(
        plan=key,
        controller=kind,
        seed=seed,
        wall_seconds=r.wall_seconds,
        cpu_seconds=_time.process_time() - cpu,
    )
    return row


def _defaults() -> dict:
    from ..simulation.closed_loop import GOAL_TOLERANCE
    from ..simulation.conditions import Conditions, ControllerKind, ControllerSpec

    return {
        "conditions": Conditions().as_dict(),
        "goal_tolerance": GOAL_TOLERANCE,
        "goal_tolerance_deg": math.degrees(GOAL_TOLERANCE),
        "controllers": {kind: ControllerSpec(kind=ControllerKind(kind)).as_dict() for kind, _ in CONTROLLERS},
    }


class RealRobotRuns:
    """The runs of one ``reproduce``: :meth:`start` submits them, :meth:`collect` waits for them.

    ``skipped`` (a sentence) instead when there is nothing to run (no seeds, no MuJoCo).
    """

    def __init__(
        self, design, plans: dict, seeds: int, *, skipped: str | None = None, workers: int | None = None
    ):
        self.design, self.plans, self.seeds = design, {k: plans[k] for k in PLANS if k in plans}, int(seeds)
        self.skipped = skipped
        # the job's own process keeps a core for the figures: two workers from three cores up, else one
        self.workers = max(1, min(2, (os.cpu_count() or 2) - 1)) if workers is None else int(workers)
        self.pool: ProcessPoolExecutor | None = None
        self.futures: list = []
        self.envelope_futures: dict = {}  # (condition, seed) -> future, the cells not run above
        self.envelope_grid: EnvelopeGrid | None = None
        self.envelope_cells = None  # pandas.DataFrame after collect()
        self.tic = 0.0
        self.thread: threading.Thread | None = None
        self.error: BaseException | None = None

    def start(self) -> None:
        """Submit every run; returns at once (the pool starts in a thread: a fresh forkserver
        imports MuJoCo and the kernels once, then forks the workers)."""
        if self.skipped is not None:
            return
        self.tic = _time.perf_counter()
        self.thread = threading.Thread(target=self._submit, name="real-robot-runs", daemon=True)
        self.thread.start()

    def _submit(self) -> None:
        try:
            tasks = [
                (key, kind, s) for key in self.plans for kind, _ in CONTROLLERS for s in range(self.seeds)
            ]
            payload = {
                k: (p.trajectory, np.asarray(p.dynamics.tau, dtype=float)) for k, p in self.plans.items()
            }
            ctx = multiprocessing.get_context("forkserver")
            ctx.set_forkserver_preload(
                ["decoupled_rrr.simulation.closed_loop", "decoupled_rrr.report.real_robot"]
            )
            self.pool = pool = ProcessPoolExecutor(
                max_workers=max(1, min(self.workers, len(tasks))),
                mp_context=ctx,
                initializer=_init,
                initargs=(self.design, payload),
            )
            self.futures = [pool.submit(_run, *task) for task in tasks]
            if ENVELOPE_PLAN in self.plans:
                for (k, s), changes in self._envelope_tasks().items():
                    self.envelope_futures[k, s] = pool.submit(
                        _run, ENVELOPE_PLAN, ENVELOPE_CONTROLLER, s, changes
                    )
        except BaseException as exc:  # reported by collect()
            self.error = exc

    def collect(self) -> dict:
        """The ``"robustness"`` entry of summary.json (waits for the runs)."""
        if self.skipped is not None:
            return {"ran": False, "skipped_reason": self.skipped, "seeds": [], **_defaults_or_empty()}
        try:
            assert self.thread is not None  # start() ran: a run that is not skipped is started first
            self.thread.join()
            if self.error is not None:
                raise self.error
            rows = [f.result() for f in self.futures]
            # the envelope's runs too, before close() cancels what is still queued
            envelope_rows = {key: f.result() for key, f in self.envelope_futures.items()}
        finally:
            self.close()
        out = summarise(rows, self.plans)
        out["envelope"] = self._envelope(rows, envelope_rows)
        out.update(
            ran=True,
            skipped_reason=None,
            seeds=list(range(self.seeds)),
            wall_seconds=_time.perf_counter() - self.tic,
            **_defaults(),
        )
        return out

    def _envelope_tasks(self) -> dict:
        """``{(condition, seed): conditions' changes}`` of the envelope's runs not among the runs at
        the default conditions."""
        from ..robustness.envelope_grid import EnvelopeGrid
        from ..simulation.conditions import Conditions

        self.envelope_grid = grid = EnvelopeGrid(tuple(ENVELOPE_VARY), tuple(ENVELOPE_VARY.values()))
        default = Conditions()
        return {
            (k, s): combo
            for k, combo in enumerate(grid.combinations())
            for s in range(ENVELOPE_SEEDS)
            if not (s < self.seeds and all(getattr(default, n) == v for n, v in combo.items()))
        }

    def _envelope(self, rows: list[dict], envelope_rows: dict) -> dict:
        """The ``"envelope"`` entry (``envelope_rows``: the envelope's runs by (condition, seed)): the grid,
        its cells (:func:`~decoupled_rrr.robustness.crossing_envelope.envelope_cells`) and the
        computed-torque limits within the grid."""
        if self.envelope_grid is None:
            return {"ran": False}
        import pandas as pd

        from ..robustness.envelope_grid import envelope_cells, envelope_limits

        grid = self.envelope_grid
        table = []
        added_cpu = 0.0
        for k, combo in enumerate(grid.combinations()):
            for s in range(ENVELOPE_SEEDS):
                row = envelope_rows.get((k, s))
                if row is not None:
                    added_cpu += row["cpu_seconds"]
                else:  # the default conditions: the run of the table above
                    row = next(
                        r
                        for r in rows
                        if r["plan"] == ENVELOPE_PLAN
                        and r["controller"] == ENVELOPE_CONTROLLER
                        and r["seed"] == s
                    )
                table.append(row | {"kind": ENVELOPE_CONTROLLER, "condition": k, **combo})
        cells = envelope_cells(pd.DataFrame(table), grid)
        self.envelope_cells = cells
        return {
            "ran": True,
            "plan": ENVELOPE_PLAN,
            "controller": ENVELOPE_CONTROLLER,
            "seeds": list(range(ENVELOPE_SEEDS)),
            "grid": grid.as_dict(),
            "runs": len(table),
            "runs_added": len(self.envelope_futures),
            "cpu_seconds_added": added_cpu,
            "cells": cells.to_dict("records"),
            "limits": envelope_limits(cells, grid)[ENVELOPE_CONTROLLER],
        }

    def close(self) -> None:
        """Wait for the collecting thread and shut the process pool down (queued runs cancelled)."""
        if self.thread is not None:
            self.thread.join()
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)
            self.pool = None


def _defaults_or_empty() -> dict:
    try:
        return _defaults()
    except ImportError:  # pragma: no cover - the simulation package itself is missing
        return {"conditions": None, "goal_tolerance": None, "goal_tolerance_deg": None, "controllers": None}


def _median(values) -> float | None:
    v = [x for x in values if x is not None and math.isfinite(x)]
    return float(np.median(v)) if v else None


def summarise(rows: list[dict], plans: dict) -> dict:
    """Success counts and error medians per plan and controller, from the runs' rows."""
    out: dict = {"plans": {}}
    for key, plan in plans.items():
        entry = {
            "crossing_speeds": plan.crossing_speeds.tolist(),
            "sensors_needed": list(plan.sensors_needed),
            "controllers": {},
        }
        for kind, _ in CONTROLLERS:
            mine = [r for r in rows if r["plan"] == key and r["controller"] == kind]
            ok = [r for r in mine if r["success"]]
            entry["controllers"][kind] = {
                "runs": len(mine),
                "successes": len(ok),
                "success_rate": len(ok) / len(mine) if mine else None,
                "peak_phi_error_median": _median(r["peak_phi_error"] for r in ok),
                "final_phi_error_median": _median(r["final_phi_error"] for r in ok),
                "peak_tau_median": _median(r["peak_tau"] for r in mine),
                "failures": sorted({r["reason"] for r in mine if not r["success"]}),
                "rows": mine,
            }
        out["plans"][key] = entry
    return out
