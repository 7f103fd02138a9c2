"""The general planner (planning.robot_plans) on robots from files, with a baseline in the same run.

* target: a ``crossing`` plan of the Scherbot five-bar (``examples/scherbot_crossing.toml``: 601
  samples, one crossing of its forward singularity under gravity), under 50 ms; its parts timed
  alone: the crossing search along the path, the crossing condition's coefficients, the model's
  finite limit at the crossing instant (``Robot.inverse_dynamics`` with the jerk, one sample),
  the inverse dynamics of the samples;
* baseline: today's planner of the paper's robot (``plan_paper``, Case 2, 1501 samples) against
  the general planner on the same task from ``examples/robots/decoupled_3rrr.toml``;
* the optimal plans of both examples (``scherbot_crossing_1p4.toml``, the paper's optimal).

Rounds alternate, best of each, so that the machine's load weighs on all alike.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from timing import best_of  # noqa: E402  (benchmarks/timing.py)

from decoupled_rrr.planning import Method, plan_paper  # noqa: E402
from decoupled_rrr.planning import robot_crossings as rc  # noqa: E402
from decoupled_rrr.planning.robot_plans import plan_robot  # noqa: E402
from decoupled_rrr.planning.robot_spec import RobotMethod, RobotPlanSpec, TaskPath, load_robot_spec  # noqa: E402
from decoupled_rrr.robots import load_robot  # noqa: E402

TARGET_MS = 50.0
ROUNDS = 5


def run() -> dict:
    five = load_robot(ROOT / "examples" / "robots" / "scherbot.toml")
    spec = load_robot_spec(ROOT / "examples" / "scherbot_crossing.toml", five.dof)
    paper = load_robot(ROOT / "examples" / "robots" / "decoupled_3rrr.toml")
    paper_path = TaskPath("fixed", np.array([[-0.1, 0.45]]), phi_start=math.pi / 2, phi_delta=2 * math.pi)
    case2 = RobotPlanSpec(path=paper_path, duration=1.5, samples=1501)
    plan = plan_robot(five, spec)  # warm-up (imports, caches)
    sig = rc.path_crossings(five, spec.path)
    tc = np.array([plan.crossings[0].time])
    X = plan.task_motion(tc, 3)
    off = plan.time != tc[0]  # the samples but the crossing instant (its limit is timed alone)
    times = {k: math.inf for k in ("plan", "search", "coefficients", "limit", "samples", "paper", "general")}
    for _ in range(ROUNDS):
        for key, fn in (
            ("plan", lambda: plan_robot(five, spec)),
            ("search", lambda: rc.path_crossings(five, spec.path)),
            ("coefficients", lambda: rc.crossing_coefficients(five, spec.path, sig)),
            ("limit", lambda: five.inverse_dynamics(X[0], X[1], X[2], xddd=X[3])),
            ("samples", lambda: five.inverse_dynamics(plan.x[off], plan.xd[off], plan.xdd[off])),
            ("paper", lambda: plan_paper(method=Method.CROSSING)),
            ("general", lambda: plan_robot(paper, case2)),
        ):
            times[key] = min(times[key], best_of(fn, 1)[0])
    opt_five, p5 = best_of(
        lambda: plan_robot(five, load_robot_spec(ROOT / "examples" / "scherbot_crossing_1p4.toml", 2)), 1
    )
    opt_paper, pp = best_of(
        lambda: plan_robot(
            paper, RobotPlanSpec(path=paper_path, duration=1.5, samples=1501, method=RobotMethod.OPTIMAL)
        ),
        1,
    )
    opt_ref, _ = best_of(lambda: plan_paper(method=Method.OPTIMAL), 1)
    ms = {k: 1e3 * v for k, v in times.items()}
    return {
        "scherbot_crossing_plan_ms": ms["plan"],
        "target_ms": TARGET_MS,
        "within_target": ms["plan"] < TARGET_MS,
        "parts_ms": {
            "crossing_search": ms["search"],
            "crossing_coefficients": ms["coefficients"],
            "finite_limit_one_crossing": ms["limit"],
            "inverse_dynamics_of_the_other_samples": ms["samples"],
        },
        "samples": len(plan.time),
        "peak_effort_Nm": plan.peak_effort.tolist(),
        "paper_case2_plan_paper_ms": ms["paper"],
        "paper_case2_general_planner_ms": ms["general"],
        "optimal_scherbot_1p4_s": opt_five,
        "optimal_scherbot_1p4_peak_Nm": p5.peak_effort.tolist(),
        "optimal_scherbot_1p4_evaluations": p5.optimiser["evaluations"],
        "optimal_paper_general_s": opt_paper,
        "optimal_paper_plan_paper_s": opt_ref,
        "optimal_paper_peak_Nm": pp.peak_effort.tolist(),
    }


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=2))
