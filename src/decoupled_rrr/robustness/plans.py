"""The plans a study runs: plan folders read back, named and identified by the digest of their samples."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..files.plans import read_plan
from .seeding import plan_digest

__all__ = ["StudyPlan", "load_plans", "check_designs"]


@dataclass(frozen=True)
class StudyPlan:
    """One plan of the study.

    Attributes
    ----------
    name : str
        Its label in tables, plots and ``summary.json`` (the folder's name, with its parent's when
        two folders share a name).
    folder : Path
    trajectory : Trajectory
        time (N,), x, xd, xdd, xddd (N, 3).
    tau : ndarray, shape (N, 3)
        Planned torques (N m), finite.
    crossings : tuple of float
        Planned crossing instants of leg 3 (s), from the plan's ``summary.json`` (``singular_times``).
    method : str
        The planning method of its summary ('' if absent).
    digest : str
        :func:`~.seeding.plan_digest` of its samples.
    design : Design or None
        The design the folder says the plan was made for (its ``design.toml``), if it says.
    fivebar_crossings : tuple of float
        Planned crossing instants of the five-bar's singularity (s): the ``"five-bar"`` entries of
        the summary's ``crossings`` (none in a folder written before issue 14).
    """

    name: str
    folder: Path
    trajectory: object
    tau: np.ndarray
    crossings: tuple
    method: str
    digest: str
    design: object = None
    fivebar_crossings: tuple = ()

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


def _crossings(summary: dict, folder: Path) -> tuple:
    times = summary.get("singular_times", [])
    if not isinstance(times, list) or not all(
        isinstance(t, (int, float)) and not isinstance(t, bool) for t in times
    ):
        raise InputError(
            f"{folder / 'summary.json'}: singular_times must be a list of numbers, got {times!r}"
        )
    return tuple(float(t) for t in times)


def _fivebar_crossings(summary: dict, folder: Path) -> tuple:
    entries = summary.get("crossings", [])
    bad = InputError(
        f"{folder / 'summary.json'}: crossings must be a list of objects with a kind and a numeric time"
    )
    if not isinstance(entries, list):
        raise bad
    out = []
    for c in entries:
        if (
            not isinstance(c, dict)
            or not isinstance(c.get("time"), (int, float))
            or isinstance(c.get("time"), bool)
        ):
            raise bad
        if c.get("kind") == "five-bar":
            out.append(float(c["time"]))
    return tuple(out)


def load_plans(folders) -> tuple[StudyPlan, ...]:
    """Read plan folders (``decoupled-rrr plan --output DIR``) for a study.

    Refuses (:class:`InputError`, naming the folder) none at all, the same folder twice, a plan
    whose torques are not finite (it meets a singularity it cannot cross) and whatever
    :func:`~decoupled_rrr.files.plans.read_plan` refuses.
    """
    folders = [Path(f) for f in folders]
    if not folders:
        raise InputError("a robustness study needs at least one plan folder (--plan DIR)")
    seen = {}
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
    out = []
    for name, f in zip(names, folders):
        plan = read_plan(f)
        tau = np.asarray(plan.tau, dtype=float)
        if not np.isfinite(tau).all():
            row = int(np.argwhere(~np.isfinite(tau))[0][0])
            raise InputError(
                f"plan folder {f}: the planned torque is not finite at t = "
                f"{plan.trajectory.time[row]:.6g} s (a singularity the plan cannot cross); "
                "a closed-loop study needs a finite plan"
            )
        method = plan.summary.get("method", "")
        out.append(
            StudyPlan(
                name,
                f,
                plan.trajectory,
                tau,
                _crossings(plan.summary, f),
                method if isinstance(method, str) else "",
                plan_digest(plan.trajectory, tau),
                getattr(plan, "design", None),
                _fivebar_crossings(plan.summary, f),
            )
        )
    return tuple(out)


def check_designs(plans, design) -> None:
    """Refuse (:class:`InputError`) a plan whose folder names another design than ``design``."""
    from ..design import design_to_toml

    text = design_to_toml(design)
    for p in plans:
        if p.design is not None and design_to_toml(p.design) != text:
            raise InputError(
                f"plan folder {p.folder} was made for another design than the study's (its design.toml "
                f"differs); give --design {p.folder / 'design.toml'} or plan it for this design"
            )
