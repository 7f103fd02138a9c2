"""The time-optimal plan of the Scherbot through its forward singularity against direct collocation.

Both sides solve the same task (``examples/scherbot_time.toml``: P's segment through the forward
singularity, rest to rest, |tau| <= 2 N m, gravity and viscous friction in; and the 1.4 N m one):

* package: ``planning.time_optimal.plan_time_optimal`` (TOPP-RA in (s_dd, s_d^2) with the crossing
  condition at the singular node, 800 intervals, the dense check of the continuous motion included);
  best of 3 (issue 23: under 5 s);
* baseline: ``planning.collocation.collocate_time_optimal`` (trapezoidal collocation in time,
  100 nodes, T free, efforts and cut forces as controls, CasADi + IPOPT), timed once in the same
  run, construction included.

Reported: both durations, their ratio (the issue's test: the package's no longer than the
collocation's plus 1 %), the times, the peaks and the crossing's finite limit.
"""

from __future__ import annotations

import time
from pathlib import Path

from timing import best_of  # noqa: E402  (benchmarks/timing.py)

from decoupled_rrr.planning.collocation import collocate_time_optimal
from decoupled_rrr.planning.time_tasks import read_time_tasks
from decoupled_rrr.robots import load_robot

ROOT = Path(__file__).resolve().parents[1]
TARGET_SECONDS = 5.0
NODES = 100


def _task(robot, task) -> dict:
    plan_s, plan = best_of(lambda: task.plan(robot), repeat=3)
    t0 = time.perf_counter()
    col = collocate_time_optimal(robot, task.points, nodes=NODES, effort_limit=task.effort_limit)
    col_s = time.perf_counter() - t0
    return {
        "path_m": task.points.tolist(),
        "effort_limit_Nm": plan.effort_limit.tolist(),
        "intervals": task.intervals,
        "duration_s": plan.duration,
        "plan_seconds": plan_s,
        "plan_meets_target": plan_s < TARGET_SECONDS,
        "within_limits_dense": plan.within_limits,
        "margin": plan.margin,
        "tau_peak_Nm": plan.tau_peak.tolist(),
        "crossings": [
            {"s_m": c.s, "x_m": c.x.tolist(), "s_d_m_per_s": c.s_d, "tau_limit_Nm": c.tau.tolist()}
            for c in plan.crossings
        ],
        "collocation_nodes": NODES,
        "collocation_duration_s": col.duration,
        "collocation_seconds": col_s,
        "collocation_status": col.status,
        "collocation_iterations": col.iterations,
        "duration_ratio_to_collocation": plan.duration / col.duration,
        "within_collocation_plus_1_percent": plan.duration <= 1.01 * col.duration,
        "speedup_vs_collocation": col_s / plan_s,
    }


def run() -> dict:
    robot_file, tasks = read_time_tasks(ROOT / "examples" / "scherbot_time.toml")
    robot = load_robot(robot_file)
    return {"target_seconds": TARGET_SECONDS, **{name: _task(robot, t) for name, t in tasks.items()}}


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=2))
