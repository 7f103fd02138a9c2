"""The crossing envelope's cost (issue 25, item 5): the 12-condition envelope on 2 local workers,
at the default physics step and at 0.5 ms, and the extrapolation to 9,600 runs.

Measured in the same run:

* ``envelope_*``: :func:`decoupled_rrr.robustness.run_envelope` of N seeds x 2 plans (Case 2 and
  ``examples/optimal.toml``) x the three controllers x 12 conditions (rate_hz = 250, 500, 1000 x
  delay_periods = 0, 1, 2, 3), processes scheduler, 2 workers, a fresh folder: wall seconds, CPU
  seconds of this process and its workers (``resource.RUSAGE_SELF + RUSAGE_CHILDREN``; the workers
  are reaped when the pool closes), runs per second and CPU seconds per run;
* ``fast_*``: the same with ``timestep = 5e-4`` (the BASELINE is the default step of the same run:
  ``fast_vs_default_cpu`` is the ratio of CPU per run), and how many runs ended otherwise;
* ``extrapolated_9600_*``: 9,600 runs (12 conditions x 4 controllers x 2 plans x 100 seeds) at the
  measured CPU per run on 2 cores (parallel efficiency taken as measured).

N is the environment variable ``ENVELOPE_SEEDS`` (default 5: 360 runs per step).
"""

from __future__ import annotations

import os
import resource
import shutil
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
VARY = ["rate_hz=250,500,1000", "delay_periods=0,1,2,3"]


def _cpu() -> float:
    a, b = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime


def run() -> dict:
    from decoupled_rrr.design import PAPER_DESIGN
    from decoupled_rrr.formats.plans import write_plan
    from decoupled_rrr.planning import MotionSpec, plan_motion
    from decoupled_rrr.planning.spec import load_spec as load_motion_spec
    from decoupled_rrr.robustness import RobustnessSpec, run_envelope
    from decoupled_rrr.simulation.conditions import Conditions

    seeds = int(os.environ.get("ENVELOPE_SEEDS", "5"))
    tmp = Path(tempfile.mkdtemp(prefix="bench-envelope-"))
    out: dict = {"cpus": os.cpu_count(), "seeds": seeds, "vary": VARY}
    try:
        write_plan(plan_motion(PAPER_DESIGN, MotionSpec()), tmp / "case2")
        write_plan(
            plan_motion(PAPER_DESIGN, load_motion_spec(ROOT / "examples" / "optimal.toml")), tmp / "opt"
        )
        results = {}
        for label, conditions in (("envelope", Conditions()), ("fast", Conditions(timestep=5e-4))):
            spec = RobustnessSpec(seed=2012, seeds=seeds, conditions=conditions)
            cpu, t0 = _cpu(), time.perf_counter()
            res = run_envelope(
                spec, [tmp / "case2", tmp / "opt"], tmp / label, vary=VARY, scheduler="processes", workers=2
            )
            wall, cpu = time.perf_counter() - t0, _cpu() - cpu
            parts = res.summary["parts"]
            runs = res.summary["runs"]
            results[label] = res
            out |= {
                f"{label}_runs": runs,
                f"{label}_seconds": wall,
                f"{label}_cpu_seconds": cpu,
                f"{label}_runs_per_second": runs / wall,
                f"{label}_cpu_per_run": cpu / runs,
                f"{label}_parallel_efficiency": parts["task_seconds"] / (2 * parts["seconds"]),
            }
        a, b = results["envelope"].runs, results["fast"].runs
        out["fast_vs_default_cpu"] = out["fast_cpu_per_run"] / out["envelope_cpu_per_run"]
        out["fast_outcomes_changed"] = int((a["success"].to_numpy() != b["success"].to_numpy()).sum())
        for label in ("envelope", "fast"):
            cpu = 9600 * out[f"{label}_cpu_per_run"]
            out[f"extrapolated_9600_{label}_minutes"] = cpu / (2 * out[f"{label}_parallel_efficiency"]) / 60
        out["limits"] = results["envelope"].summary["limits"]
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=2, default=str))
