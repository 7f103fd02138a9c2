"""The plans a study runs: plan folders read back (:class:`~decoupled_rrr.planning.Plan`), named and
identified by the digest of their samples."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..design import Design, design_to_toml, load_design
from ..errors import InputError
from ..formats.plans import read_plan
from ..planning.fivebar import FIVE_BAR
from ..planning.plan import Plan
from .seeding import plan_digest

if TYPE_CHECKING:
    from collections.abc import Iterable

    from ..design import Design
    from ..trajectory import Trajectory

__all__ = ["StudyPlan", "load_plans"]


@dataclass(frozen=True)
class StudyPlan:
    """One plan of the study.

    Attributes
    ----------
    name : str
        Its label in tables, plots and ``summary.json`` (the folder's name, with its parent's when
        two folders share a name).
    folder : Path
    plan : Plan
        The plan folder read back (:func:`~decoupled_rrr.formats.plans.read_plan`), on the study's design.
    digest : str
        :func:`~.seeding.plan_digest` of its samples.
    """

    name: str
    folder: Path
    plan: Plan
    digest: str

    @property
    def trajectory(self) -> Trajectory:
        """The plan's samples: time (N,), x, xd, xdd, xddd (N, 3)."""
        return self.plan.trajectory

    @property
    def tau(self) -> np.ndarray:
        """Planned torques (N m), finite, shape (N, 3)."""
        return self.plan.dynamics.tau

    @property
    def design(self) -> Design:
        """The design the plan was made for (the study's)."""
        return self.plan.design

    @property
    def method(self) -> str:
        """The planning method's name."""
        return self.plan.method.value

    @property
    def crossings(self) -> tuple:
        """Planned crossing instants of leg 3 (s)."""
        return tuple(float(t) for t in self.plan.singular_times)

    @property
    def fivebar_crossings(self) -> tuple:
        """Planned crossing instants of the five-bar's singularity (s)."""
        return tuple(float(c.time) for c in self.plan.crossings if c.kind == FIVE_BAR)

    def describe(self) -> dict:
        """The plan as a JSON-ready dict for a study's summary: folder, digest, method, samples,
        duration (s) and the crossing instants (s) of leg 3 and of the five-bar."""
        return {
            "folder": str(self.folder),
            "digest": self.digest,
            "method": self.method,
            "samples": len(self.trajectory.time),
            "duration": float(self.trajectory.time[-1] - self.trajectory.time[0]),
            "crossings": list(self.crossings),
            "fivebar_crossings": list(self.fivebar_crossings),
        }


def _names(folders: list[Path]) -> list[str]:
    """Each folder's label: its name, with its parent's when two share a name; refuses the same
    folder twice and folders that cannot be told apart."""
    if not folders:
        raise InputError("a robustness study needs at least one plan folder (--plan DIR)")
    seen: dict[str, Path] = {}
    for f in folders:
        key = os.path.realpath(f)
        if key in seen:
            raise InputError(f"plan folder {f} is given twice (also as {seen[key]})")
        seen[key] = f
    names = [f.resolve().name for f in folders]
    if len(set(names)) < len(names):
        names = ["/".join(f.resolve().parts[-2:]) for f in folders]
    if len(set(names)) < len(names):
        raise InputError(f"plan folders {[str(f) for f in folders]} cannot be told apart by name")
    return names


def _study_design(folders: list[Path], design: Design | None) -> Design | None:
    """The design every plan of the study was made for: ``design`` if given, else the first folder's
    ``design.toml``; a folder whose ``design.toml`` names another is refused."""
    study, text = design, None if design is None else design_to_toml(design)
    for f in folders:
        own_file = f / "design.toml"
        if not own_file.is_file():
            continue
        own = load_design(own_file)
        if study is None:
            study, text = own, design_to_toml(own)
        elif design_to_toml(own) != text:
            raise InputError(
                f"plan folder {f} was made for another design than the study's (its design.toml "
                f"differs); give --design {own_file} or plan it for this design"
            )
    if study is None:  # read_plan says which folder and what to do
        read_plan(folders[0])
    return study


def load_plans(
    folders: Iterable[str | os.PathLike], *, design: Design | None = None
) -> tuple[StudyPlan, ...]:
    """Read plan folders (``decoupled-rrr plan --output DIR``) for a study, each once.

    ``design`` is the robot the plans were made for (default: the first folder's ``design.toml``).
    Refuses (:class:`InputError`, naming the folder) none at all, the same folder twice, a folder
    whose ``design.toml`` names another design, a folder with no ``design.toml`` when ``design`` is
    not given, a plan whose torques are not finite (it meets a singularity it cannot cross) and
    whatever :func:`~decoupled_rrr.formats.plans.read_plan` refuses.
    """
    folders = [Path(f) for f in folders]
    names = _names(folders)
    study = _study_design(folders, design)
    out = []
    for name, f in zip(names, folders, strict=True):
        plan = read_plan(f, design=study)
        tau = plan.dynamics.tau
        if not np.isfinite(tau).all():
            row = int(np.argwhere(~np.isfinite(tau))[0][0])
            raise InputError(
                f"plan folder {f}: the planned torque is not finite at t = "
                f"{plan.trajectory.time[row]:.6g} s (a singularity the plan cannot cross); "
                "a closed-loop study needs a finite plan"
            )
        out.append(StudyPlan(name, f, plan, plan_digest(plan.trajectory, tau)))
    return tuple(out)
