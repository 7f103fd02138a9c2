"""The parts a robot description is made of: :class:`~decoupled_rrr.robots.parts.Body`, joints, task, modes.

:class:`Body`, :class:`Joint` (:class:`JointType`), :class:`Task` and :class:`Mode` are the frozen
records of a robot file's ``[bodies]``, ``[joints]``, ``[task]`` and mode tables, with the reserved
names (:data:`BASE`, :data:`DET_PHI_P`) and :class:`RobotFileError`. The whole description,
:class:`~decoupled_rrr.robots.description.RobotDescription`, holds them and is checked by
:mod:`decoupled_rrr.robots.validation`, which reads them from here (so the two import one way).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from ..errors import InputError

__all__ = [
    "RobotFileError",
    "JointType",
    "Body",
    "Joint",
    "Task",
    "Mode",
    "BASE",
    "DET_PHI_P",
    "TASK_NAMES",
    "TASK_UNITS",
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
"""The task coordinates' units: m for x, y, rad for phi."""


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
