"""Will it cross on a real robot? A Monte-Carlo study of plans under controllers (issue 12).

A plan through the singularities is made for the nominal robot and fed forward in continuous
time. A real robot is sampled (a digital controller at ``rate_hz`` with a delay and a zero-order
hold), measured by encoders, built with errors on its masses, inertias and lengths, and has
friction. :func:`run_robustness` runs every plan of a study under every controller of a
:class:`RobustnessSpec` on ``seeds`` such robots, each one
:func:`decoupled_rrr.simulation.closed_loop.run_closed_loop` with its own seed, and reports per
plan and controller the success rate, a one-sided 95 % Clopper-Pearson upper bound on the
failure probability, the spread of the phi tracking error and the peak torque, with plots.

Runs are Dask tasks of a few seeds each, run by the sweep's :class:`~decoupled_rrr.sweep.runner.Runner`
(local processes by default, ``threads``, ``synchronous`` or a ``dask.distributed`` address) as
one :class:`~decoupled_rrr.sweep.runner.Stage` whose Parquet parts (:mod:`decoupled_rrr.sweep.store`)
are written as they finish: an interrupted study resumes, a changed input recomputes what it
changes (see :func:`run_robustness`). Seeds: :mod:`.seeding`; statistics: :mod:`.stats`; tables
and files: :mod:`.results`; plots: :mod:`.plots`; the spec: :mod:`.spec`. The command is
``decoupled-rrr robustness`` (:mod:`decoupled_rrr.cli.robustness`).

Examples
--------
>>> spec = parse_spec({"seed": 1, "seeds": 10, "controllers": [{"kind": "joint_pd", "kp": 100.0}]})
>>> [(c.name, c.kp) for c in spec.controllers], spec.conditions.rate_hz
([('joint_pd', 100.0)], 1000.0)
>>> round(clopper_pearson_upper(0, 10), 4)
0.2589
"""

from __future__ import annotations

from .plans import StudyPlan, load_plans
from .plots import plot_envelopes, plot_success
from .results import OUTPUT_FILES, envelope_table, runs_table
from .seeding import plan_digest, run_seed, run_seeds
from .spec import CONTROLLER_GAINS, DEFAULT_SEEDS, RobustnessSpec, SpecError, default_controllers, load_spec, \
    parse_spec
from .stats import clopper_pearson_upper, envelope, summarise
from .study import DEFAULT_CHUNK, RobustnessResult, run_robustness
from .task import PART_COLUMNS, RUN_COLUMNS, run_part

__all__ = [
    "SpecError",
    "RobustnessSpec",
    "DEFAULT_SEEDS",
    "CONTROLLER_GAINS",
    "default_controllers",
    "parse_spec",
    "load_spec",
    "StudyPlan",
    "load_plans",
    "plan_digest",
    "run_seed",
    "run_seeds",
    "clopper_pearson_upper",
    "summarise",
    "envelope",
    "RUN_COLUMNS",
    "PART_COLUMNS",
    "run_part",
    "OUTPUT_FILES",
    "runs_table",
    "envelope_table",
    "plot_success",
    "plot_envelopes",
    "DEFAULT_CHUNK",
    "RobustnessResult",
    "run_robustness",
]
