"""The state of a ``decoupled-rrr reproduce`` run and what it returns.

:class:`Run` holds one run's inputs, its plans, simulations, figures' SVG, files and timings, as
the steps of :mod:`decoupled_rrr.report.job` fill it; :mod:`decoupled_rrr.report.summary` and
:mod:`decoupled_rrr.report.html` read it.
:class:`ReproduceResult` is what :func:`decoupled_rrr.report.job.reproduce` returns.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..design import PAPER_START_POSE, Design
from ..planning import Plan
from ..singularities import FullRotation, OrientationSingularities
from .real_robot import RealRobotRuns

if TYPE_CHECKING:
    from ..figures.animation import AnimationResult
    from ..figures.workspace import Workspace

__all__ = ["ReproduceResult", "Run"]


@dataclass(frozen=True)
class ReproduceResult:
    """What :func:`reproduce` wrote.

    Attributes
    ----------
    output : Path
        The folder.
    summary : dict
        The content of ``summary.json``.
    files : tuple of str
        File names written into the folder.
    seconds : float
        Wall time of the run.
    """

    output: Path
    summary: dict
    files: tuple
    seconds: float


class Run:
    """Mutable state of one run: inputs, intermediate results, files, timings (the steps of
    :mod:`decoupled_rrr.report.job` fill it; :mod:`decoupled_rrr.report.summary` and
    :mod:`decoupled_rrr.report.html` read it)."""

    def __init__(
        self,
        design: Design,
        folder: Path,
        *,
        simulation: bool,
        progress: bool,
        frames: int,
        robustness_seeds: int = 0,
    ):
        self.design = design
        self.robustness_seeds = robustness_seeds
        self.real_robot: RealRobotRuns | None = None
        self.robustness: dict = {}
        self.inline: dict[str, str] = {}  # stem -> the figure's <svg> element for the report
        self.folder = folder
        self.simulation = simulation
        self.progress = progress
        self.frames = frames
        self.C = np.asarray(PAPER_START_POSE[:2], dtype=float)
        self.timings: dict[str, float] = {}
        self.files: list[str] = []
        self.plans: dict = {}
        self.sims: dict = {}
        self.sim_skipped: str | None = None
        self.sing: OrientationSingularities | None = None
        self.fullrot: FullRotation | None = None
        self.fivebar: Plan | None = (
            None  # the five-bar crossing plan (FIVEBAR_SPEC), or None with fivebar_skipped
        )
        self.fivebar_skipped: str | None = None
        self.workspace: Workspace | None = None  # of fig_workspace
        self.animation: AnimationResult | None = None
        self.summary: dict = {}

    def add(self, paths) -> None:
        """Record the files ``paths`` as written (their names, once each, in order)."""
        for p in paths:
            name = Path(p).name
            if name not in self.files:
                self.files.append(name)
