"""The crossing envelope's cost (issue 25, item 5): a scaled-down envelope on 2 local workers against
the same runs one after the other in this process, and the extrapolation to 9,600 runs.

The grid is the issue's: 2 plans (Case 2 and the fast-crossing optimised plan of
``examples/optimal_fast_crossing.toml``, as ``examples/robustness.toml``) x 4 controllers (feedforward,
joint PD, computed torque, LQR, default gains) x 12 conditions (rate_hz = 250, 500, 1000 x
delay_periods = 0, 1, 2, 3, the default conditions otherwise), master seed 2012; only the seeds are
fewer. Measured in the same run:

* ``serial_*`` (the BASELINE): one seed of that grid (96 runs, robot ``run_seeds(2012, [0])``) run by
  ``run_closed_loop`` in this process, the C controller, caches warm (each plan's LQR gains and
  tables computed once before the clock starts): CPU seconds per run, overall and per controller;
* ``envelope_*``: :func:`decoupled_rrr.robustness.run_envelope` of N seeds of the grid (N x 96 runs)
  on Dask's local ``processes`` scheduler with 2 workers, in a fresh folder: wall seconds, CPU seconds
  of this process and its workers (``resource.RUSAGE_SELF + RUSAGE_CHILDREN``; the workers are reaped
  when the pool closes), runs per second, CPU per run and the parallel efficiency (the runs' time
  summed in the workers over 2 x the wall time);
* ``envelope_vs_serial_cpu``: the envelope's CPU per run over the baseline's: what Dask, the parts,
  the workers' start-up and their own LQR designs and model compiles add per run at this size;
* ``extrapolated_9600_*``: 9,600 runs (N = 100), two ways, stated as such: ``upper`` scales the
  envelope's CPU per run measured here (its start-up and the 24 LQR designs per worker, which do not
  grow with N, are then counted 100 / N times over: an upper estimate for small N); ``lower`` takes
  the serial baseline's CPU per run with no overhead at all. Both on 2 cores at the measured parallel
  efficiency. The machine's load changes both (``run.py`` records it); the real 9,600-run figure is
  measured with the CLI (``docs/control.md``, "Cost and scale").

N is the environment variable ``ENVELOPE_SEEDS`` (default 2: 192 runs).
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
RUNS_9600 = 9600
KINDS = ("feedforward", "joint_pd", "computed_torque", "lqr")


def _cpu() -> float:
    a, b = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime


def run() -> dict:
    from decoupled_rrr.design import PAPER_DESIGN
    from decoupled_rrr.formats.plans import write_plan
    from decoupled_rrr.planning import MotionSpec, plan_motion
    from decoupled_rrr.planning.spec import load_spec as load_motion_spec
    from decoupled_rrr.robustness import RobustnessSpec, run_envelope
    from decoupled_rrr.robustness.envelope_grid import parse_vary
    from decoupled_rrr.robustness.seeding import run_seeds
    from decoupled_rrr.simulation.closed_loop import run_closed_loop
    from decoupled_rrr.simulation.conditions import Conditions, ControllerKind, ControllerSpec

    seeds = int(os.environ.get("ENVELOPE_SEEDS", "2"))
    controllers = tuple(ControllerSpec(kind=ControllerKind(k)) for k in KINDS)
    plans = {
        "case2": plan_motion(PAPER_DESIGN, MotionSpec()),
        "fast": plan_motion(PAPER_DESIGN, load_motion_spec(ROOT / "examples" / "optimal_fast_crossing.toml")),
    }
    conditions = parse_vary(VARY).conditions(Conditions())
    out: dict = {"cpus": os.cpu_count(), "seeds": seeds, "vary": VARY, "controllers": list(KINDS)}

    # the baseline: one seed of the grid, serial, warm
    rng_seed = int(run_seeds(2012, [0])[0])
    per_kind = dict.fromkeys(KINDS, 0.0)
    for p in plans.values():
        for spec in controllers:
            for c in conditions:  # warm: tables and LQR gains of each plan and condition
                run_closed_loop(PAPER_DESIGN, p.trajectory, p.dynamics.tau, spec, c, seed=rng_seed + 1)
    for p in plans.values():
        for spec in controllers:
            t0 = time.process_time()
            for c in conditions:
                run_closed_loop(PAPER_DESIGN, p.trajectory, p.dynamics.tau, spec, c, seed=rng_seed)
            per_kind[spec.kind.value] += time.process_time() - t0
    runs_per_kind = len(plans) * len(conditions)
    serial = sum(per_kind.values()) / (runs_per_kind * len(KINDS))
    out["serial_runs"] = runs_per_kind * len(KINDS)
    out["serial_cpu_per_run"] = serial
    out |= {f"serial_cpu_per_run_{k}": v / runs_per_kind for k, v in per_kind.items()}

    tmp = Path(tempfile.mkdtemp(prefix="bench-envelope-"))
    try:
        for name, p in plans.items():
            write_plan(p, tmp / name)
        spec = RobustnessSpec(seed=2012, seeds=seeds, conditions=Conditions(), controllers=controllers)
        cpu, t0 = _cpu(), time.perf_counter()
        res = run_envelope(
            spec, [tmp / n for n in plans], tmp / "envelope", vary=VARY, scheduler="processes", workers=2
        )
        wall, cpu = time.perf_counter() - t0, _cpu() - cpu
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    parts, runs = res.summary["parts"], res.summary["runs"]
    efficiency = parts["task_seconds"] / (2 * parts["seconds"])
    out |= {
        "envelope_runs": runs,
        "envelope_seconds": wall,
        "envelope_cpu_seconds": cpu,
        "envelope_runs_per_second": runs / wall,
        "envelope_cpu_per_run": cpu / runs,
        "envelope_parallel_efficiency": efficiency,
        "envelope_vs_serial_cpu": cpu / runs / serial,
    }
    for label, per_run in (("upper", cpu / runs), ("lower", serial)):
        out[f"extrapolated_9600_{label}_minutes"] = RUNS_9600 * per_run / (2 * efficiency) / 60
    out["limits"] = res.summary["limits"]
    return out


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=2, default=str))
