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

import enum
import math
from dataclasses import dataclass, field
from typing import NoReturn

from ..errors import InputError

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
]

BASE = "base"
"""The name of the fixed body (its frame is the base frame)."""

DET_PHI_P = "det_Phi_p"
"""The key of an assembly mode that gives the sign of det Phi_p (the passive joints' closure
Jacobian, in the file's order) instead of a joint's: constant between Type 2 singularities, so it
tells a 3-RRR's assembly branches apart where no joint's angle does."""

TASK_NAMES = {2: ("x", "y"), 3: ("x", "y", "phi")}
"""Task coordinates by number of degrees of freedom: x, y of the task point (m), phi (rad)."""

TASK_UNITS = {"x": "m", "y": "m", "phi": "rad"}


class RobotFileError(InputError):
    """A robot description is malformed: names the key (``joints.q21.child``) and the file."""


class JointType(str, enum.Enum):
    """Kinds of planar joint."""

    REVOLUTE = "revolute"
    PRISMATIC = "prismatic"
    FIXED = "fixed"


@dataclass(frozen=True)
class Body:
    """A rigid body of the plane.

    Attributes
    ----------
    name : str
        Its key in ``[bodies]`` (``"base"`` for the fixed body).
    points : tuple of (str, (float, float))
        Named points in the body's frame, m. A slender link has exactly ``start`` (0, 0) and
        ``end`` (length, 0).
    mass : float
        kg, >= 0.
    com : (float, float)
        Centre of mass in the body's frame, m.
    inertia : float
        Axial moment of inertia about the centre of mass, kg m^2, >= 0.
    length : float or None
        The link's length (m) when the body is given as a slender link, else None.
    """

    name: str
    points: tuple
    mass: float = 0.0
    com: tuple = (0.0, 0.0)
    inertia: float = 0.0
    length: float | None = None

    def point(self, name: str) -> tuple[float, float]:
        """The point ``name`` in the body's frame (m); KeyError when it has none of that name."""
        return dict(self.points)[name]

    @property
    def point_names(self) -> tuple[str, ...]:
        """The names of the body's points, in the file's order."""
        return tuple(p for p, _ in self.points)


@dataclass(frozen=True)
class Joint:
    """A planar joint between two points of two bodies.

    Attributes
    ----------
    name : str
        Its key in ``[joints]``.
    type : JointType
    parent, parent_point, child, child_point : str
        The two bodies and their coinciding points (``parent = "BODY.POINT"`` in the file).
    actuated : bool
        A motor drives it (a tree joint, revolute or prismatic).
    closes_loop : bool
        The cut joint of a loop (revolute): two closure equations instead of a coordinate.
    axis : (float, float)
        Prismatic: the unit sliding direction in the parent's frame.
    angle : float
        Fixed and prismatic: the child frame's angle to the parent's, rad.
    viscous : float
        Viscous friction, N m s/rad (revolute) or N s/m (prismatic); actuated joints only.
    coulomb : float
        Coulomb friction, N m or N; actuated joints only.
    effort_limit, speed_limit : float
        |tau| (N m or N) and |qd| (rad/s or m/s) limits; inf when not given.
    """

    name: str
    type: JointType
    parent: str
    parent_point: str
    child: str
    child_point: str
    actuated: bool = False
    closes_loop: bool = False
    axis: tuple = (1.0, 0.0)
    angle: float = 0.0
    viscous: float = 0.0
    coulomb: float = 0.0
    effort_limit: float = math.inf
    speed_limit: float = math.inf

    @property
    def has_coordinate(self) -> bool:
        """A generalised coordinate of the spanning tree: a revolute or prismatic tree joint."""
        return not self.closes_loop and self.type is not JointType.FIXED

    @property
    def unit(self) -> str:
        """The unit of its coordinate: rad or m."""
        return "m" if self.type is JointType.PRISMATIC else "rad"

    @property
    def effort_unit(self) -> str:
        """The unit of its effort: N m, or N for a prismatic joint."""
        return "N" if self.type is JointType.PRISMATIC else "N m"


@dataclass(frozen=True)
class Task:
    """Task coordinates x = f(q): x, y of a point of a body (m), and for a 3-DOF robot phi, the
    absolute angle of a body's frame (rad)."""

    body: str
    point: str
    angle_body: str | None = None

    @property
    def dof(self) -> int:
        """2 (x, y) or 3 (x, y, phi)."""
        return 2 if self.angle_body is None else 3

    @property
    def names(self) -> tuple[str, ...]:
        """The task coordinates' names: ("x", "y") or ("x", "y", "phi")."""
        return TASK_NAMES[self.dof]


@dataclass(frozen=True)
class Mode:
    """A named sign pattern: the sign (+1, -1) of sin of the relative angle at each named revolute
    joint (a tree joint's q, or a cut joint's theta_child - theta_parent)."""

    name: str
    signs: tuple  # of (joint name, +1 or -1)

    def sign(self, joint: str) -> int | None:
        """The sign (+1 or -1) the mode gives at ``joint``, None if it names no sign there."""
        return dict(self.signs).get(joint)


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
        from .validation import validate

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
