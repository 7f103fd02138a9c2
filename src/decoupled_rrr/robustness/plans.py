"""The plans a study runs: plan folders read back, named and identified by the digest of their samples: the
paper robot's (:class:`~decoupled_rrr.robustness.plans.StudyPlan`, a :class:`~decoupled_rrr.planning.Plan` on
the study's design) or a robot's from its file (:class:`~decoupled_rrr.robustness.plans.RobotStudyPlan`,
``decoupled-rrr plan --robot FILE``: the folder's ``trajectory.csv`` on the folder's ``robot.toml``). A
study's plans are all of one kind and, for robots, of one robot file."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..design import Design, design_to_toml, load_design
from ..errors import InputError
from ..formats.folders import FolderKind, folder_kind
from ..formats.plans import read_plan
from ..formats.robot_plans import read_robot_plan
from ..planning.fivebar import FIVE_BAR
from ..planning.plan import Plan
from ..planning.robot_result import RobotPlan
from ..sweep.store import digest
from .seeding import plan_digest

if TYPE_CHECKING:
    from collections.abc import Iterable

    from ..design import Design
    from ..trajectory import Trajectory

__all__ = [
    "StudyPlan",
    "RobotStudyPlan",
    "load_plans",
    "read_robot_study_plan",
    "ROBOT_UNUSED_CONDITIONS",
    "check_robot_study",
]

ROBOT_UNUSED_CONDITIONS = {
    "sensors": "a robot from its file is measured by its actuated joints' encoders and the task "
    "coordinates of conditions.task_sensors",
    "com_error": "its centres of mass are kept",
    "viscous": "its friction is its file's",
    "coulomb": "its friction is its file's",
    "ripple": "its motors have no ripple model",
    "torque_factor": "its efforts are limited by its file's effort_limit",
    "hold": "its runs end at the plan's end",
}
"""The fields of :class:`~decoupled_rrr.simulation.conditions.Conditions` a study of a robot from its
file does not use, and why: a spec that changes one from its default is refused (``sensors`` may
also be ``["actuators"]``: a robot's other sensors are ``conditions.task_sensors``)."""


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


@dataclass(frozen=True)
class RobotStudyPlan:
    """One plan of a study of a robot from its file (module docstring).

    Attributes
    ----------
    name : str
        Its label (as :class:`StudyPlan`'s).
    folder : Path
    plan : RobotPlan
        The folder read back (:func:`~decoupled_rrr.formats.robot_plans.read_robot_plan`).
    robot_text : str
        The folder's ``robot.toml``, the nominal robot.
    method : str
        The planning method (``crossing``, ``optimal``, ``time``).
    crossings : tuple of float
        The planned crossing instants of Type 2 singularities (s).
    mode_changes : int
        How many of them change the assembly mode (the changes a run must make).
    digest : str
        SHA-256 of the robot file and the samples.
    """

    name: str
    folder: Path
    plan: RobotPlan
    robot_text: str
    method: str
    crossings: tuple
    mode_changes: int
    digest: str

    design = None  # no paper design: the robot is robot_text
    fivebar_crossings: tuple = ()  # the paper robot's five-bar crossings: none here

    @property
    def robot_file(self) -> Path:
        """The folder's robot file."""
        return self.folder / "robot.toml"

    def describe(self) -> dict:
        """The plan as a JSON-ready dict for a study's summary (as :meth:`StudyPlan.describe`), with
        ``robot`` (its file), ``error``: what the study's error columns hold for it, and
        ``envelope``: what its envelope (``envelopes.parquet``, the ``phi_error`` plot) is of."""
        return {
            "folder": str(self.folder),
            "digest": self.digest,
            "method": self.method,
            "robot": str(self.robot_file),
            "samples": len(self.plan.time),
            "duration": float(self.plan.time[-1] - self.plan.time[0]),
            "crossings": list(self.crossings),
            "fivebar_crossings": [],
            "error": "|P - P_plan| of the task point (m) in the *_C_error columns; "
            + (
                "|phi - phi_plan| of the task angle (rad) in the *_phi_error columns"
                if self.plan.x.shape[1] == 3
                else "the *_phi_error columns NaN (a 2-DOF robot has no phi)"
            ),
            "envelope": "|P - P_plan| of the task point (m)",
        }


def read_robot_study_plan(folder: Path, name: str) -> RobotStudyPlan:
    """A robot plan folder (``decoupled-rrr plan --robot FILE --output DIR``) read for a study:
    its ``trajectory.csv`` (time, the task coordinates and three derivatives, the efforts),
    ``summary.json`` (method, crossings) and ``robot.toml``. Refuses (:class:`InputError`, naming
    the folder and the column) a missing column and non-finite efforts."""
    plan = read_robot_plan(folder)  # the kind, the columns and the numbers checked
    tau = plan.tau
    if not np.isfinite(tau).all():
        row = int(np.argwhere(~np.isfinite(tau))[0][0])
        raise InputError(
            f"plan folder {folder}: the planned effort is not finite at t = {plan.time[row]:.6g} s "
            "(a singularity the plan cannot cross); a closed-loop study needs a finite plan"
        )
    robot_text = (folder / "robot.toml").read_text(encoding="utf-8")
    crossings = tuple(float(t) for t in plan.crossing_times)
    h = digest(
        "robot plan",
        robot_text,
        *(np.asarray(a) for a in (plan.time, plan.x, plan.xd, plan.xdd, plan.xddd, tau)),
    )
    return RobotStudyPlan(name, folder, plan, robot_text, plan.method, crossings, plan.mode_changes, h)


def _load_robot_plans(folders: list[Path], names: list[str]) -> tuple[RobotStudyPlan, ...]:
    """Robot plan folders, all of one robot file (the same text), read by :func:`read_robot_study_plan`."""
    out = [read_robot_study_plan(f, n) for n, f in zip(names, folders, strict=True)]
    for p in out[1:]:
        if p.robot_text != out[0].robot_text:
            raise InputError(
                f"plan folder {p.folder} is for another robot than {out[0].folder} (their robot.toml "
                "differ); "
                "a study runs plans of one robot"
            )
    return tuple(out)


def load_plans(
    folders: Iterable[str | os.PathLike], *, design: Design | None = None
) -> tuple[StudyPlan, ...] | tuple[RobotStudyPlan, ...]:
    """Read plan folders (``decoupled-rrr plan --output DIR``) for a study, each once.

    ``design`` is the robot the plans were made for (default: the first folder's ``design.toml``).
    Robot plan folders (``decoupled-rrr plan --robot``) are read by :func:`read_robot_study_plan`
    (``design`` must then be None), all of one robot file. Refuses (:class:`InputError`, naming the
    folder) a mix of robot and paper plan folders, none at all, the same folder twice, a folder
    whose ``design.toml`` names another design, a folder with no ``design.toml`` when ``design`` is
    not given, a plan whose torques are not finite (it meets a singularity it cannot cross) and
    whatever :func:`~decoupled_rrr.formats.plans.read_plan` refuses.
    """
    folders = [Path(f) for f in folders]
    names = _names(folders)
    robot = [folder_kind(f) == FolderKind.ROBOT_PLAN for f in folders]
    if any(robot):
        if not all(robot):
            paper = folders[robot.index(False)]
            raise InputError(
                f"plan folder {paper} is not a robot plan folder but {folders[robot.index(True)]} is: a "
                "study "
                "runs plans of one robot, give the paper robot's plans or one robot file's"
            )
        if design is not None:
            raise InputError(
                f"--design does not apply to {folders[0]}: a robot plan folder holds its robot.toml"
            )
        return _load_robot_plans(folders, names)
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


def check_robot_study(spec, plans: tuple[RobotStudyPlan, ...]) -> None:
    """Refuse, before any run, a spec a study of robot plans cannot honour: a condition of
    :data:`ROBOT_UNUSED_CONDITIONS` changed from its default, a ``conditions.task_sensors`` the
    robot has not (phi on a 2-DOF robot), a controller kind that
    :class:`~decoupled_rrr.simulation.robot_control.RobotControllerKind` does not have, a rate the
    physics step does not divide. Each :class:`~decoupled_rrr.robustness.spec.SpecError` names the
    key and the spec's file."""
    from dataclasses import fields

    from ..simulation.conditions import Conditions
    from ..simulation.robot_control import RobotControllerKind
    from .spec import TASK_COORDINATES, SpecError

    where = f"{spec.source}: " if spec.source else ""
    c = spec.conditions
    from ..simulation.conditions import Sensor

    for f in fields(Conditions):
        if f.name == "sensors" and c.sensors == (Sensor.ACTUATORS,):
            continue  # the encoders alone: what a robot has without task_sensors
        if f.name in ROBOT_UNUSED_CONDITIONS and getattr(c, f.name) != f.default:
            raise SpecError(
                f"{where}conditions.{f.name} does not apply to the robot plan {plans[0].name} "
                f"({ROBOT_UNUSED_CONDITIONS[f.name]}); leave it out"
            )
    names = TASK_COORDINATES[: plans[0].plan.x.shape[1]]
    for coordinate in spec.robot.task_sensors:
        if coordinate not in names:
            raise SpecError(
                f"{where}conditions.task_sensors names {coordinate!r}, not a task coordinate of the robot "
                f"of plan {plans[0].name} (its task coordinates: {list(names)})"
            )
    kinds = {k.value for k in RobotControllerKind}
    for i, ctrl in enumerate(spec.controllers):
        if ctrl.kind.value not in kinds:
            raise SpecError(
                f"{where}controllers[{i}].kind = {ctrl.kind.value!r} is not a controller of robots from "
                f"files (one of {sorted(kinds)})"
            )
    steps = c.rate_hz * c.timestep
    if abs(1.0 / steps - round(1.0 / steps)) > 1e-9:
        raise SpecError(
            f"{where}conditions.rate_hz = {c.rate_hz:g} Hz and conditions.timestep = {c.timestep:g} s: "
            "the control period must be a whole number of physics steps"
        )
    from ..simulation.plan_checks import MIN_PERIODS_BETWEEN_EVENTS, too_short_gap

    for p in plans:  # a rate too slow for the plan, as the paper's plans' (check_plan_conditions)
        t = p.plan.time
        events = np.array([float(t[0]), *sorted(p.crossings), float(t[-1])])
        if short := too_short_gap(events, c.period):
            gap, first, last = short
            raise SpecError(
                f"{where}conditions.rate_hz = {c.rate_hz:g} Hz is too slow for plan {p.name}: its control "
                f"period of {c.period:g} s is more than 1/{MIN_PERIODS_BETWEEN_EVENTS} of the "
                f"{gap:.6g} s between {first} and {last}; give conditions.rate_hz >= "
                f"{MIN_PERIODS_BETWEEN_EVENTS / gap:.4g} Hz"
            )
