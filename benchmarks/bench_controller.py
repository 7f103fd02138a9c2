"""The crossing controller's step time in C (``controller/bench``, issue 24), against the Python
controller's on the same instants in the same run.

``controller/bench`` steps the C library over 1e6 control instants of the paper's Case 2 at the
default conditions (computed torque, platform sensor, 1 kHz, one period of delay; the plan file
exported by :func:`decoupled_rrr.simulation.c_controller.export_plan`), timing each step with
clock_gettime and no Python in the loop; its last line gives the median and the 99.9th percentile
(targets: 2 us and 10 us on this machine). The BASELINE is the Python :class:`Controller` stepped
over the plan's 1700 instants with the same measurements (the table's angles, quantised), timed per
step with ``perf_counter_ns``; ``CController`` (the library through ctypes, as the simulator calls
it) is timed the same way. ``ratio_python_to_c`` = the Python median / the C median.
"""

from __future__ import annotations

import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _figures(line: str) -> dict:
    return {k: float(v) for k, v in (f.split("=") for f in line.split())}


def _python_steps(make, table, count) -> np.ndarray:
    law, out = make(), []
    for k in range(len(table)):
        q = tuple(np.round(table[k, 10:13] / count) * count)
        phi = float(np.round(table[k, 3] / count) * count)
        t0 = time.perf_counter_ns()
        law.torque(k, q, phi)
        out.append(time.perf_counter_ns() - t0)
    return np.array(out) * 1e-3  # us


def run() -> dict:
    from decoupled_rrr.design import PAPER_DESIGN
    from decoupled_rrr.planning import Method, plan_paper
    from decoupled_rrr.simulation import c_controller as cc
    from decoupled_rrr.simulation.closed_loop import Interpolation, torque_interpolant
    from decoupled_rrr.simulation.conditions import Conditions, ControllerKind, ControllerSpec
    from decoupled_rrr.simulation.control import Controller, make_reference

    build = subprocess.run(
        ["make", "-s", "-C", str(cc.CONTROLLER_DIR), "bench"], capture_output=True, text=True
    )
    if build.returncode != 0:
        return {"error": f"make -C controller bench failed: {build.stderr.strip()[-300:]}"}
    plan = plan_paper(PAPER_DESIGN, method=Method.CROSSING)
    tr, tau = plan.trajectory, plan.dynamics.tau
    spec, cond = ControllerSpec(kind=ControllerKind.COMPUTED_TORQUE), Conditions()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "case2.plan"
        rows = cc.export_plan(path, PAPER_DESIGN, tr, tau, spec, cond)
        run = subprocess.run(
            [str(cc.CONTROLLER_DIR / "bench"), str(path)], capture_output=True, text=True, check=True
        )
    lines = run.stdout.strip().splitlines()
    c_figures = _figures(lines[-1]) | _figures(lines[-2])
    t_a = tr.time[0] + cond.period * (np.arange(rows) + cond.delay_periods + 0.5)
    ref = make_reference(PAPER_DESIGN, tr, torque_interpolant(tr.time, tau, Interpolation.CUBIC), t_a)
    table = cc.plan_table(ref, t_a)
    count = cond.resolution
    python = _python_steps(lambda: Controller(spec, PAPER_DESIGN, ref, cond), table, count)
    python = _python_steps(lambda: Controller(spec, PAPER_DESIGN, ref, cond), table, count)  # warm
    ctypes_steps = _python_steps(lambda: cc.CController(spec, PAPER_DESIGN, ref, cond), table, count)
    return {
        "c_bench_output": lines,
        "c_median_us": c_figures["median_us"],
        "c_p999_us": c_figures["p999_us"],
        "c_p99_us": c_figures["p99_us"],
        "c_max_us": c_figures["max_us"],
        "targets_us": {"median": 2.0, "p999": 10.0},
        "meets_targets": c_figures["median_us"] <= 2.0 and c_figures["p999_us"] <= 10.0,
        "baseline_python_median_us": float(np.median(python)),
        "baseline_python_p999_us": float(np.quantile(python, 0.999)),
        "ctypes_median_us": float(np.median(ctypes_steps)),
        "ratio_python_to_c": float(np.median(python)) / c_figures["median_us"],
        "instants_python": int(rows),
    }
