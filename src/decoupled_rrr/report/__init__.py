"""``decoupled-rrr reproduce``: the paper's example end to end, written as figures, summary.json and
report.html.

:mod:`.job` runs the steps (:func:`reproduce`) on the run's state (:mod:`.state`),
:mod:`decoupled_rrr.report.summary`
turns the run into data (the paper comparison, ``summary.json``) and :mod:`.html` renders
``report.html`` from its Jinja2 template, with the numbers formatted by :mod:`.text`, the
interactive player's data and script from :mod:`.player` and the section "Will it cross on a real
robot?" run by :mod:`.real_robot`.
The paper's printed values live in :mod:`decoupled_rrr.paper`; the command line in
:mod:`decoupled_rrr.cli.reproduce`.
"""

from __future__ import annotations

from ..lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(
    __name__,
    {
        "..paper": "PAPER_CITATION PAPER_SINGULAR_DEG PAPER_S_COEFFICIENTS segment_coefficients "
        "implied_singular_angles",
        ".job": "reproduce STEPS",
        ".state": "ReproduceResult",
        ".": "job",
    },
)
