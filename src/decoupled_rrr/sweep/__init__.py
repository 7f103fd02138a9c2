"""Design-space exploration on Dask: which designs turn fully everywhere in a workspace, and at what effort.

A sweep reads a TOML spec (ranges or an explicit sample of the geometric parameters R, L1_i, L2_i,
xO2, xO3, yO3; every other field fixed to a base design, by default the paper's Section 3.2), a
prescribed workspace for C (disc or box, with a grid step) and evaluates, per design:

* the **full-rotation verdict** at each workspace point, in closed form (Chablat et al., ARK 2012,
  cited by the seed paper): legs 1 and 2 reach C strictly inside their annuli
  ``|L1i - L2i| < |O_i C| < L1i + L2i`` (no Type 1 singularity), the five-bar is away from its
  Type 2 singularity (``|sin(A1C, A2C)| > fivebar_tol``), and leg 3 follows a whole turn of the
  platform: ``min(||O3C| - R| - |L13 - L23|, L13 + L23 - (|O3C| + R)) > 0``;
* ``all_full_rotation``: every point passes *and* the five-bar keeps one assembly mode over the
  workspace (its Type 2 curve does not cut it between grid points); ``fraction_full_rotation``;
* the **area gained by crossing the five-bar's singularity** (issue 14): the full-rotation area
  of C in each five-bar assembly mode (``area_full_mode_pos``, ``area_full_mode_neg``, m^2), the
  start mode's (``area_full_today``: the mode at the spec's ``[workspace] start``, column
  ``start_mode``) and the other's (``area_gained_by_crossing``: what a plan through the curve adds,
  :mod:`decoupled_rrr.planning.fivebar`), :func:`.results.add_crossing_areas`;
* margins to Type 1 singularities over the workspace: ``type1_margin`` (m, the smallest distance
  of |O_i B_i| to its annulus bounds, leg 3 over a whole turn) and ``type1_sine`` (the smallest
  |sin| of a leg's elbow angle, zero at a Type 1 singularity);
* ``peak_tau``: the peak |tau| (max over actuators and over a few *selected* workspace points) of
  the crossing plan :func:`~decoupled_rrr.planning.plan_turn` for a reference full turn with C
  fixed (optimal method by default), for the designs that can make that turn at every selected
  point (or, with ``designs = "all"``, only those with ``all_full_rotation``), optionally only
  ``top_k`` of them: the best by coverage then Type 1 margin (``rank = "coverage"``), or spread
  evenly over that ranking (``rank = "spread"``, so that the Pareto front spans the coverage axis).

The geometric stage runs as Dask tasks over chunks of designs x points (vectorised numpy over a
``(designs, points)`` block, :func:`evaluate_points` over
:func:`~decoupled_rrr.singularities.rotation_verdicts`); the torque stage as Dask tasks over chunks
of designs. The driver writes each finished chunk atomically as its own Parquet part under
``DIR/chunks/<stage>-<hash>/`` and skips valid parts on a rerun, so an interrupted sweep resumes;
the hash covers every input of the stage, so a changed spec never reuses stale parts. Outputs,
each written atomically: ``designs.parquet`` (one row per design), ``workspace.parquet``,
``slice-P-Q.png``, ``pareto.png`` and ``summary.json`` (written last).

Scheduling: the local ``processes`` scheduler by default (one spawned pool for both stages),
because the torque stage (scipy's optimiser over many small numpy calls) holds the GIL: on 2 CPUs
``benchmarks/bench_sweep.py`` measured 5.2 plans/s with processes, 3.1 synchronous and 2.2 with
threads. The geometric kernel runs at about 7-9 million design x point evaluations per second in
one process, on either scheduler. ``threads`` or ``synchronous`` can be chosen, and an address
(``tcp://host:8786``) connects a ``dask.distributed`` client to a cluster.
Files are written by the driver only, so workers need no shared file system.

Modules: :mod:`.settings` (parameter names, enums, stage settings), :mod:`.spec` (:class:`SweepSpec`
and its TOML reader), :mod:`.sampling` (designs, workspace points), :mod:`.kernel` (per-chunk
kernels), :mod:`.store` (Parquet parts, digests), :mod:`.results` (the per-design table, Pareto
front, summary, output files), :mod:`.runner` (Dask runner, stages, :func:`run_sweep`),
:mod:`.plots`. The command ``decoupled-rrr sweep`` is :mod:`decoupled_rrr.cli.sweep`.

Examples
--------
>>> import numpy as np
>>> from decoupled_rrr.design import PAPER_DESIGN
>>> from decoupled_rrr.sweep import design_row, evaluate_points
>>> row = design_row(PAPER_DESIGN)
>>> v = evaluate_points(row, [(-0.1, 0.45), (0.6, 0.0)], PAPER_DESIGN.working)
>>> v.full_rotation.tolist()
[True, False]
"""

from __future__ import annotations

from ..lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(
    __name__,
    {
        ".settings": "PARAMETERS Chunks Eligibility LocalScheduler Ranking Sampling SamplingMethod "
        "TorqueSettings Workspace WorkspaceShape",
        "..singularities": "FIVEBAR_TOL RotationVerdicts",
        ".kernel": "KERNEL_VERSION evaluate_points evaluate_chunk torque_chunk",
        ".spec": "SpecError SweepSpec load_spec parse_spec",
        ".sampling": "design_row make_design sample_designs workspace_points select_points",
        ".results": "pareto_front",
        ".runner": "SweepResult run_sweep",
        ".plots": "plot_slice plot_pareto",
    },
)
