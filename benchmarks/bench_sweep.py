"""Design sweep throughput: design x point evaluations per second of the full-rotation verdict.

Measured in the same run, on the same designs (an LHS sample over R, L1_3, L2_3, xO3, yO3 around
the paper's robot) and the same box workspace of C:

* ``kernel_single``: :func:`decoupled_rrr.sweep.evaluate_chunk` (vectorised numpy over a block of
  designs x points) called chunk after chunk in this process;
* ``sweep_synchronous``: :func:`run_sweep`'s geometric stage on Dask's synchronous scheduler, one
  process, chunk parts written to disk (the like-for-like single-process reference of the next);
* ``sweep_cluster_2``: the same on a ``dask.distributed.LocalCluster`` with 2 worker processes
  (1 thread each); scaling efficiency = throughput / (2 x single-process throughput);
* ``sweep_threads_2`` / ``sweep_processes_2``: the geometric stage on Dask's local schedulers with
  2 workers, and ``torque_*``: plans per second of the torque stage (optimal reference turns) on
  the synchronous, threaded and multiprocessing schedulers (why ``processes`` is the default);
* ``loop_full_rotation_region``: a plain Python loop over designs calling the foundation's
  ``full_rotation_region`` on the grid (vectorised over the points by the foundation);
* ``loop_full_rotation``: a plain Python loop over designs and points calling
  ``singularities.full_rotation`` (the per-point public check), on a subset of designs.

The loops' verdicts are checked against the kernel's. Cluster start-up is reported separately
and not counted in its throughput.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time

import numpy as np
from timing import best_of  # noqa: E402  (benchmarks/timing.py)

from decoupled_rrr.design import PAPER_DESIGN
from decoupled_rrr.singularities import full_rotation, full_rotation_region
from decoupled_rrr.sweep import (
    evaluate_chunk,
    evaluate_points,
    make_design,
    parse_spec,
    run_sweep,
    sample_designs,
    workspace_points,
)

N_DESIGNS = 16384
LOOP_POINT_DESIGNS = 12
SPEC = {
    "parameters": {
        "R": [0.05, 0.2],
        "L1_3": [0.2, 0.45],
        "L2_3": [0.2, 0.45],
        "xO3": [-0.1, 0.2],
        "yO3": [0.45, 0.8],
    },
    "sampling": {"method": "lhs", "n": N_DESIGNS, "seed": 7},
    "workspace": {
        "shape": "box",
        "xmin": -0.12,
        "xmax": 0.12,
        "ymin": 0.23,
        "ymax": 0.47,
        "resolution": 0.01,
    },
    "chunks": {"designs": 512, "points": 1024},
    "torque": {"enabled": False},
}


_best = best_of  # (seconds, result) of the best of ``repeat`` calls


def _sweep_geometry(spec, scheduler):
    """Seconds of run_sweep's geometric stage in a fresh folder (best of 2)."""
    times = []
    for _ in range(2):
        out = tempfile.mkdtemp(prefix="bench-sweep-")
        try:
            res = run_sweep(spec, out, scheduler=scheduler)
            times.append(res.summary["chunks"]["geometry"]["seconds"])
            table = res.table
        finally:
            shutil.rmtree(out, ignore_errors=True)
    return min(times), table


def run() -> dict:
    spec = parse_spec(SPEC)
    params = sample_designs(spec)
    points = workspace_points(spec.workspace)
    N, P = len(params), len(points)
    evals = N * P
    working = PAPER_DESIGN.working
    cd, cp = spec.chunks.designs, spec.chunks.points

    def kernel():
        full = 0
        for a in range(0, N, cd):
            for b in range(0, P, cp):
                full += int(
                    evaluate_chunk(params[a : a + cd], points[b : b + cp], working, 1e-6, a)["n_full"].sum()
                )
        return full

    t_kernel, n_full = _best(kernel, 3)
    t_sync, table_sync = _sweep_geometry(spec, "synchronous")

    from distributed import LocalCluster

    t0 = time.perf_counter()
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=40
    ) as cluster:
        startup = time.perf_counter() - t0
        t_cluster, table_cluster = _sweep_geometry(spec, cluster.scheduler_address)
    assert table_cluster.equals(table_sync), "cluster and synchronous sweeps disagree"
    local = {}
    for name in ("threads", "processes"):
        spec_local = parse_spec({**SPEC, "run": {"workers": 2}})
        t_local, table_local = _sweep_geometry(spec_local, name)
        assert table_local.equals(table_sync)
        local[f"sweep_{name}_2_evals_per_s"] = evals / t_local

    # torque stage: 24 designs x 1 selected point, optimal reference turns, 2 designs per task
    torque_spec = {
        **SPEC,
        "sampling": {"method": "lhs", "n": 64, "seed": 7},
        "torque": {"selected": 1, "top_k": 24, "method": "optimal", "max_iter": 10, "samples": 201},
        "chunks": {"designs": 64, "points": 1024, "torque": 2},
        "run": {"workers": 2},
    }
    plans = {}
    tables = []
    for name in ("synchronous", "threads", "processes"):
        out = tempfile.mkdtemp(prefix="bench-sweep-")
        try:
            res = run_sweep(parse_spec(torque_spec), out, scheduler=name)
        finally:
            shutil.rmtree(out, ignore_errors=True)
        n_plans = int((res.table["torque_status"] == "ok").sum())
        plans[f"torque_{name}_plans_per_s"] = n_plans / res.summary["chunks"]["torque"]["seconds"]
        tables.append(res.table)
    assert all(t.equals(tables[0]) for t in tables[1:])
    assert int(table_sync["n_full_rotation"].sum()) == n_full

    # plain loop over designs: the foundation's full_rotation_region on the same grid
    x = np.unique(points[:, 0])
    y = np.unique(points[:, 1])
    n_region = 256

    def loop_region():
        full = []
        for row in params[:n_region]:
            full.append(full_rotation_region(make_design(PAPER_DESIGN, row), x, y).full_rotation.ravel())
        return np.array(full)

    t_region, region = _best(loop_region, 1)
    # the grid's row-major order is the workspace's: check the verdicts agree point by point
    v = evaluate_points(params[:n_region], points, working)
    assert np.array_equal(region, v.full_rotation), "kernel and full_rotation_region disagree"

    def loop_points():
        out = []
        for row in params[:LOOP_POINT_DESIGNS]:
            d = make_design(PAPER_DESIGN, row)
            out.append([full_rotation(d, C).possible for C in points])
        return np.array(out)

    t_points, direct = _best(loop_points, 1)
    v = evaluate_points(params[:LOOP_POINT_DESIGNS], points, working)
    # full_rotation has no five-bar Type 2 check: the kernel's verdict implies it, not conversely
    assert not (v.full_rotation & ~direct).any()
    mismatch = int((v.full_rotation != direct).sum())

    single = evals / t_kernel
    sync = evals / t_sync
    cluster_rate = evals / t_cluster
    return {
        "designs": N,
        "points": P,
        "chunk": [cd, cp],
        "cpus": os.cpu_count(),
        "evaluations": evals,
        "kernel_single_evals_per_s": single,
        "sweep_synchronous_evals_per_s": sync,
        "sweep_cluster_2_evals_per_s": cluster_rate,
        "cluster_startup_s": startup,
        **local,
        **plans,
        "torque_speedup_processes_vs_synchronous": plans["torque_processes_plans_per_s"]
        / plans["torque_synchronous_plans_per_s"],
        "scaling_efficiency_vs_sweep_synchronous": cluster_rate / (2 * sync),
        "scaling_efficiency_vs_kernel_single": cluster_rate / (2 * single),
        "loop_full_rotation_region_evals_per_s": n_region * P / t_region,
        "loop_full_rotation_evals_per_s": LOOP_POINT_DESIGNS * P / t_points,
        "speedup_kernel_vs_loop_region": single / (n_region * P / t_region),
        "speedup_kernel_vs_loop_points": single / (LOOP_POINT_DESIGNS * P / t_points),
        "loop_points_verdicts_differing_by_fivebar_type2_check": mismatch,
        "full_rotation_fraction": n_full / evals,
    }


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=2))
