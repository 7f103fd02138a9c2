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

The crossing envelope, the study at every combination of varied conditions on the same robots
(``--vary``, issue 25): :mod:`.crossing_envelope`, with its grid and limits in :mod:`.envelope_grid`
and its heat maps in :mod:`.envelope_plots`.

Examples
--------
>>> from decoupled_rrr.robustness import clopper_pearson_upper, parse_spec
>>> spec = parse_spec({"seed": 1, "seeds": 10, "controllers": [{"kind": "joint_pd", "kp": 100.0}]})
>>> [(c.name, c.kp) for c in spec.controllers], spec.conditions.rate_hz
([('joint_pd', 100.0)], 1000.0)
>>> round(clopper_pearson_upper(0, 10), 4)
0.2589
"""

from __future__ import annotations

from ..lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(
    __name__,
    {
        ".spec": "SpecError RobustnessSpec DEFAULT_SEEDS DEFAULT_KINDS CONTROLLER_GAINS default_controllers "
        "parse_spec load_spec",
        ".plans": "StudyPlan load_plans",
        ".seeding": "plan_digest run_seed run_seeds",
        ".stats": "clopper_pearson_upper summarise envelope",
        ".task": "RUN_COLUMNS PART_COLUMNS run_part",
        ".results": "OUTPUT_FILES runs_table envelope_table",
        ".plots": "plot_success plot_envelopes",
        ".study": "DEFAULT_CHUNK RobustnessResult run_robustness read_robustness",
        ".envelope_grid": "EnvelopeGrid parse_vary envelope_limits",
        ".crossing_envelope": "EnvelopeResult run_envelope read_envelope",
    },
)
