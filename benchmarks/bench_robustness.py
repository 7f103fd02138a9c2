"""The robustness study's cost: one closed-loop run, and the Monte-Carlo study on 2 local workers.

Measured in the same run:

* ``run_*_s``: one ``run_closed_loop`` of the paper's 1.5 s motion (Case 2, ``Method.CROSSING``)
  plus the 0.2 s hold, default conditions (1 kHz, RK4 at 2e-4 s), seed 0, best of 3, with each
  controller; ``computed_torque_vs_feedforward`` is the ratio of the computed-torque run's time to
  the feedforward run's (the BASELINE: the same loop whose controller is a table look-up);
* ``study_*``: :func:`decoupled_rrr.robustness.run_robustness` of N seeds x 2 plans (Case 2 and
  the optimised fast-crossing plan of ``examples/optimal_fast_crossing.toml``) x the three
  controllers with default gains, on Dask's local ``processes`` scheduler with 2 workers, in a
  fresh folder (nothing reused): seconds (pool start-up included), runs per second, and the
  per-run time summed in the workers (``task_seconds``) for the parallel efficiency.

N is the environment variable ``ROBUSTNESS_SEEDS`` (default 300).
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from pathlib import Path

from timing import best_of  # noqa: E402  (benchmarks/timing.py)

ROOT = Path(__file__).resolve().parents[1]


_best = best_of  # (seconds, result) of the best of ``repeat`` calls


def run() -> dict:
    from decoupled_rrr.design import PAPER_DESIGN
    from decoupled_rrr.formats.plans import write_plan
    from decoupled_rrr.planning import MotionSpec, plan_motion
    from decoupled_rrr.planning.spec import load_spec as load_motion_spec
    from decoupled_rrr.robustness import RobustnessSpec, run_robustness
    from decoupled_rrr.simulation.closed_loop import run_closed_loop
    from decoupled_rrr.simulation.conditions import Conditions, ControllerKind, ControllerSpec

    seeds = int(os.environ.get("ROBUSTNESS_SEEDS", "300"))
    case2 = plan_motion(PAPER_DESIGN, MotionSpec())
    fast = plan_motion(PAPER_DESIGN, load_motion_spec(ROOT / "examples" / "optimal_fast_crossing.toml"))
    tr, tau = case2.trajectory, case2.dynamics.tau

    single = {}
    for kind in ControllerKind:
        wall, res = _best(
            lambda kind=kind: run_closed_loop(
                PAPER_DESIGN, tr, tau, ControllerSpec(kind=kind), Conditions(), seed=0
            )
        )
        single[f"run_{kind.value}_s"] = wall
        single[f"run_{kind.value}_success"] = bool(res.success)
    sim_seconds = float(tr.time[-1] - tr.time[0]) + Conditions().hold

    tmp = Path(tempfile.mkdtemp(prefix="bench-robustness-"))
    try:
        write_plan(case2, tmp / "case2")
        write_plan(fast, tmp / "fast")
        spec = RobustnessSpec(seed=2012, seeds=seeds)
        t0 = time.perf_counter()
        study = run_robustness(
            spec, [tmp / "case2", tmp / "fast"], tmp / "study", scheduler="processes", workers=2
        )
        wall = time.perf_counter() - t0
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    parts = study.summary["parts"]
    runs = study.summary["runs"]
    rates = {
        f"{plan}/{ctrl}": r["success_rate"]
        for plan, per in study.summary["results"].items()
        for ctrl, r in per.items()
    }
    bounds = {
        f"{plan}/{ctrl}": r["p_fail_upper_95"]
        for plan, per in study.summary["results"].items()
        for ctrl, r in per.items()
    }
    return {
        "motion": "paper Case 2 (MotionSpec(): C fixed, phi 90 -> 450 deg in 1.5 s, 2 crossings) + 0.2 s "
        "hold",
        "cpus": os.cpu_count(),
        "simulated_seconds_per_run": sim_seconds,
        **single,
        "computed_torque_vs_feedforward": single["run_computed_torque_s"] / single["run_feedforward_s"],
        "joint_pd_vs_feedforward": single["run_joint_pd_s"] / single["run_feedforward_s"],
        "study_seeds": seeds,
        "study_plans": ["case2", "fast (examples/optimal_fast_crossing.toml)"],
        "study_runs": runs,
        "study_workers": 2,
        "study_seconds": wall,
        "study_stage_seconds": parts["seconds"],
        "study_runs_per_second": runs / wall,
        "study_task_seconds": parts["task_seconds"],
        "study_parallel_efficiency": parts["task_seconds"] / (2 * parts["seconds"]),
        "success_rate": rates,
        "p_fail_upper_95": bounds,
    }


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=2))
