"""A robot description: bodies, joints, loops, task, gravity, friction, limits, modes, checked.

A planar parallel robot is data. A TOML file (``docs/robots.md``; ``examples/robots/*.toml``)
lists its rigid bodies and the joints between them; :func:`.robot_file.read_description` parses
it with the one TOML reader (:class:`~decoupled_rrr.io.toml_schema.Table`) into the frozen
:class:`RobotDescription` of this module, which checks what can be checked without solving any geometry (the
model, :mod:`decoupled_rrr.robots.model`, checks the rest: a loop that cannot close at the home pose, the
mobility
from the rank of the closure Jacobian). Every error is one :class:`RobotFileError` line naming
the key and the file: ``scherbot.toml: bodies.distal1.mass must be >= 0, got -1``.

The layout, in brief (SI units: m, kg, kg m^2, s; an angle names its unit in its key)::

    [robot]        name, source (the citation)
    [gravity]      vector = [gx, gy]                     m/s^2, in the base frame
    [base]         points = { O1 = [0, 0], ... }         the fixed joints' positions, m
    [bodies.NAME]  length = L  (a slender link from 'start' (0, 0) to 'end' (L, 0) in its frame)
                   or points = { NAME = [x, y], ... }   (a body with named points in its frame)
                   mass, com = [x, y], inertia (axial, about the centre of mass)
    [joints.NAME]  type = "revolute" | "prismatic" | "fixed", parent = "BODY.POINT",
                   child = "BODY.POINT", actuated, closes_loop, axis (prismatic),
                   angle_deg/angle_rad (fixed, prismatic: child frame's angle to the parent's),
                   viscous, coulomb, effort_limit, speed_limit (actuated joints only)
    [task]         point = "BODY.POINT" (x, y), angle = "BODY" (phi, for a 3-DOF robot)
    [home]         x, y (m), phi_deg or phi_rad: a task pose where the robot is assembled
    [working_modes], [assembly_modes]
                   default = "NAME", NAME = { JOINT = +1 | -1, ... }: the sign of the sine of
                   the relative angle at each named revolute joint; an assembly mode may give
                   det_Phi_p = +1 | -1, the sign of det Phi_p, instead

Joint conventions: a tree joint places its child body so that the child's point coincides with
the parent's point (revolute: theta_child = theta_parent + q, q counter-clockwise in rad;
prismatic: the child's point is the parent's point + q * axis, axis a unit vector in the parent's
frame, q in m; fixed: no coordinate). A joint with ``closes_loop = true`` is the cut joint of a
loop: a revolute joint whose two points must coincide, two closure equations Phi = p_child -
p_parent = 0; its relative angle is theta_child - theta_parent.

Examples
--------
>>> from pathlib import Path
>>> from decoupled_rrr.robots.robot_file import read_description
>>> d = read_description(Path(__file__).parents[3] / "examples" / "robots" / "scherbot.toml")
>>> d.name, d.dof, [j.name for j in d.actuated]
('scherbot', 2, ['q11', 'q12'])
>>> [j.name for j in d.loops]
['P']
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NoReturn

from ..errors import InputError
from .parts import (
    BASE,
    DET_PHI_P,
    TASK_NAMES,
    TASK_UNITS,
    Body,
    Joint,
    JointType,
    Mode,
    RobotFileError,
    Task,
)
from .validation import validate

__all__ = [
    "RobotFileError",
    "JointType",
    "Body",
    "Joint",
    "Task",
    "Mode",
    "RobotDescription",
    "BASE",
    "DET_PHI_P",
    "TASK_NAMES",
    "TASK_UNITS",
]
"""``RobotDescription`` is defined here; its parts (``Body``, ``Joint``, ``JointType``, ``Task``,
``Mode``, ``RobotFileError`` and the reserved names) in :mod:`decoupled_rrr.robots.parts`, below
:mod:`decoupled_rrr.robots.validation`, and named here too for callers."""


@dataclass(frozen=True)
class RobotDescription:
    """A planar parallel robot as its file describes it (frozen; nothing computed is stored).

    Attributes
    ----------
    name, source : str
        The robot's name and the citation of its parameters.
    bodies : tuple of Body
        The base first, then the moving bodies in file order.
    joints : tuple of Joint
        In file order.
    task : Task
    gravity : (float, float)
        The gravity vector in the base frame, m/s^2 ((0, 0) for a robot in a horizontal plane).
    home : tuple of float
        A task pose (d,) where the robot is assembled in its default modes (m, m[, rad]).
    working_modes, assembly_modes : tuple of Mode
        The named modes; the first is the default.
    file : str or None
        The file it was read from (named in errors), None when built in code.
    """

    name: str
    bodies: tuple
    joints: tuple
    task: Task
    gravity: tuple = (0.0, 0.0)
    home: tuple = ()
    working_modes: tuple = ()
    assembly_modes: tuple = ()
    source: str = ""
    file: str | None = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        validate(self)

    # --- look-ups ----------------------------------------------------------------------------
    def body(self, name: str) -> Body:
        """The body named ``name`` (KeyError if the file has none)."""
        return {b.name: b for b in self.bodies}[name]

    def joint(self, name: str) -> Joint:
        """The joint named ``name`` (KeyError if the file has none)."""
        return {j.name: j for j in self.joints}[name]

    @property
    def dof(self) -> int:
        """d, the number of task coordinates (2 or 3), equal to the number of actuators."""
        return self.task.dof

    @property
    def coordinates(self) -> tuple[Joint, ...]:
        """The spanning tree's joints that carry a coordinate, in file order: q (n,)."""
        return tuple(j for j in self.joints if j.has_coordinate)

    @property
    def actuated(self) -> tuple[Joint, ...]:
        """The actuated joints in file order: q_a (d,), tau (d,)."""
        return tuple(j for j in self.joints if j.actuated)

    @property
    def passive(self) -> tuple[Joint, ...]:
        """The tree's passive joints with a coordinate, in file order: q_p (m,)."""
        return tuple(j for j in self.coordinates if not j.actuated)

    @property
    def loops(self) -> tuple[Joint, ...]:
        """The loop-closing (cut) joints, each two closure equations of Phi (m,)."""
        return tuple(j for j in self.joints if j.closes_loop)

    def mode(self, kind: str, name: str | None = None) -> Mode | None:
        """The working (``kind="working"``) or assembly mode ``name`` (None: the default)."""
        modes = self.working_modes if kind == "working" else self.assembly_modes
        if not modes:
            return None
        if name is None:
            return modes[0]
        for m in modes:
            if m.name == name:
                return m
        known = ", ".join(m.name for m in modes)
        raise InputError(f"robot {self.name!r} has no {kind} mode {name!r}; its {kind} modes: {known}")

    def where(self) -> str:
        """Where the description came from, for messages: its file, else ``robot 'NAME'``."""
        return self.file or f"robot {self.name!r}"

    def fail(self, key: str, message: str) -> NoReturn:
        """Raise ``FILE: KEY message`` as a :class:`RobotFileError`."""
        raise RobotFileError(f"{self.where()}: {key} {message}")
