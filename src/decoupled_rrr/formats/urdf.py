"""A robot's spanning tree as URDF, its loop closures as the sidecar YAML of Gepetto's parallel robots.

:func:`robot_urdf` writes the URDF of a :class:`~decoupled_rrr.robots.Robot` (``docs/robots.md``,
Exporting), with no code per robot:

* **links**: the base and every moving body, with the file's names. A URDF link's frame sits at
  the joint that carries it (a revolute joint turns about its own origin), so link b's frame is
  the file's body frame moved by r_c, the child point of its tree joint (the base's is the base
  frame); a body point p of the file is at p - r_c in its link;
* **inertial**: the file's mass, the centre of mass at com - r_c, the inertia about it with the
  file's axial value as ``izz``. The robot is planar: every joint turns about z or slides in the
  plane, so ``ixx`` and ``iyy`` never enter its dynamics; they are given as a thin rod along the
  link's x (``ixx`` = :data:`INERTIA_EPS`, ``iyy`` = ``izz``, as the MJCF writer does), which
  keeps the tensor positive and within the triangle inequality that URDF consumers such as
  MuJoCo's importer check (two tiny values would break it: izz > ixx + iyy);
* **joints**: a revolute tree joint is ``continuous`` about z (a revolute joint with no position
  limit: the file has none), a prismatic one ``prismatic`` along its axis (the child frame's
  ``angle`` as ``rpy``; the stroke as +-:data:`PRISMATIC_STROKE` m, the file gives none), a fixed
  one ``fixed``. At q = 0 the child's frame is turned by the parent's plus ``angle``, so
  Pinocchio's joint values are the file's q (relative angles, rad; slides, m). ``<limit>``
  holds the file's ``effort_limit`` and ``speed_limit`` (:data:`NO_LIMIT` for one not given),
  ``<dynamics>`` its viscous (``damping``) and Coulomb (``friction``) friction;
* **actuated joints**: each has a ``ros_control`` ``<transmission>`` (a ``SimpleTransmission``,
  ``EffortJointInterface``, reduction 1), and they are the sidecar's ``name_mot``;
* **closure frames**: per cut joint J, two massless links welded to its bodies at its two points,
  ``J_child`` (on the child body) and ``J_parent`` (on the parent body), which Pinocchio keeps as
  frames; the loop closes when their origins coincide.

:func:`closures_yaml` writes the sidecar in the form of Gepetto's ``toolbox-parallel-robots``
(``example-parallel-robots``' ``robot.yaml``): ``closed_loop`` (the frame pairs), ``type`` (per
pair ``3D``: a point contact, ``pinocchio.ContactType.CONTACT_3D``, which is what a planar
revolute closure is: its z row is identically zero in plane motion, and its angle is free),
``name_mot`` (the actuated joints, in the file's order), ``joint_name``/``joint_type`` (empty: no
joint of the URDF is to be replaced), and this toolkit's ``gravity`` (the file's, in the plane:
URDF has no gravity and Pinocchio's default is -9.81 along z, normal to the robot's plane).

Examples
--------
>>> from pathlib import Path
>>> from decoupled_rrr.robots import load_robot
>>> robot = load_robot(Path(__file__).parents[3] / "examples" / "robots" / "scherbot.toml")
>>> text = robot_urdf(robot)
>>> text.count("<link "), text.count('type="continuous"'), text.count("<transmission ")
(8, 4, 2)
>>> closures(robot)["closed_loop"], closures(robot)["name_mot"]
([['P_child', 'P_parent']], ['q11', 'q12'])
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING
from xml.sax.saxutils import quoteattr

from ..errors import InputError
from ..io.atomic import atomic_write_text
from ..robots.description import BASE, JointType

if TYPE_CHECKING:
    from ..robots.robot import Robot

__all__ = [
    "robot_urdf",
    "closures",
    "closures_yaml",
    "write_urdf",
    "closure_frames",
    "sidecar_path",
    "INERTIA_EPS",
    "PRISMATIC_STROKE",
    "NO_LIMIT",
]

INERTIA_EPS = 1e-12
"""ixx (kg m^2) of every link: out of the plane, it never enters the planar dynamics."""

NO_LIMIT = sys.float_info.max
"""An effort or speed limit the file does not give: URDF needs both in ``<limit>`` and has no
infinity (urdfdom refuses ``inf``), so the largest double stands for it."""

PRISMATIC_STROKE = 1e3
"""The position limit (m, +-) of a prismatic joint: the robot file gives no stroke."""


def _f(v: float) -> str:
    return repr(float(v))


def _limit(v: float) -> str:
    return _f(min(v, NO_LIMIT))


def closure_frames(joint_name: str) -> tuple[str, str]:
    """The names of a cut joint's two closure frames: (on its child body, on its parent body)."""
    return f"{joint_name}_child", f"{joint_name}_parent"


def _check_names(robot: Robot) -> None:
    d = robot.description
    links = [b.name for b in d.bodies]
    for j in d.loops:
        for name in closure_frames(j.name):
            if name in links:
                raise InputError(
                    f"{d.where()}: body {name!r} has the name of loop {j.name!r}'s closure frame in the "
                    "URDF; rename the body"
                )


def _origin(x: float, y: float, yaw: float = 0.0) -> str:
    return f'<origin xyz="{_f(x)} {_f(y)} 0" rpy="0 0 {_f(yaw)}"/>'


def robot_urdf(robot: Robot) -> str:
    """The URDF text of a robot's spanning tree (module docstring).

    Parameters
    ----------
    robot : Robot
        From :func:`~decoupled_rrr.robots.load_robot`, or ``Robot(robot_from_design(design))``.

    Returns
    -------
    str
        The URDF document (SI units: m, kg, kg m^2, rad, N m or N, rad/s or m/s): links named as
        the file's bodies, joints as its tree joints, closure frames ``J_child``/``J_parent``.
    """
    _check_names(robot)
    d, tree = robot.description, robot.model.tree
    offset = {BASE: (0.0, 0.0)}  # body -> its link frame's origin in the body frame (r_c)
    for link in tree.links:
        offset[tree.names[link.body]] = tuple(link.r_child)
    lines = [f"<robot name={quoteattr(d.name)}>", f'  <link name="{BASE}"/>']
    for link in tree.links:
        name = tree.names[link.body]
        body, joint = d.body(name), d.joint(link.joint)
        ox, oy = offset[name]
        lines += [
            f"  <link name={quoteattr(name)}>",
            "    <inertial>",
            f"      {_origin(body.com[0] - ox, body.com[1] - oy)}",
            f'      <mass value="{_f(body.mass)}"/>',
            f'      <inertia ixx="{_f(INERTIA_EPS)}" ixy="0" ixz="0" iyy="{_f(body.inertia)}" iyz="0" '
            f'izz="{_f(body.inertia)}"/>',
            "    </inertial>",
            "  </link>",
        ]
        parent = tree.names[link.parent]
        px, py = offset[parent]
        rx, ry = link.r_parent
        kind = {JointType.REVOLUTE: "continuous", JointType.PRISMATIC: "prismatic", JointType.FIXED: "fixed"}
        yaw = 0.0 if link.kind is JointType.REVOLUTE else link.angle
        lines += [
            f'  <joint name={quoteattr(joint.name)} type="{kind[link.kind]}">',
            f"    <parent link={quoteattr(parent)}/>",
            f"    <child link={quoteattr(name)}/>",
            f"    {_origin(rx - px, ry - py, yaw)}",
        ]
        if link.kind is JointType.REVOLUTE:
            lines.append('    <axis xyz="0 0 1"/>')
        elif link.kind is JointType.PRISMATIC:
            c, s = math.cos(link.angle), math.sin(link.angle)
            ax, ay = link.axis  # in the parent's frame; URDF gives it in the joint's (child's) frame
            lines.append(f'    <axis xyz="{_f(c * ax + s * ay)} {_f(-s * ax + c * ay)} 0"/>')
        if link.kind is not JointType.FIXED:
            limit = []
            if link.kind is JointType.PRISMATIC:
                limit += [f'lower="{_f(-PRISMATIC_STROKE)}"', f'upper="{_f(PRISMATIC_STROKE)}"']
            if limit or math.isfinite(joint.effort_limit) or math.isfinite(joint.speed_limit):
                limit += [f'effort="{_limit(joint.effort_limit)}"', f'velocity="{_limit(joint.speed_limit)}"']
            if limit:
                lines.append(f"    <limit {' '.join(limit)}/>")
            if joint.viscous or joint.coulomb:
                lines.append(f'    <dynamics damping="{_f(joint.viscous)}" friction="{_f(joint.coulomb)}"/>')
        lines.append("  </joint>")
    for j in d.loops:
        for frame, holder, point in zip(
            closure_frames(j.name), (j.child, j.parent), (j.child_point, j.parent_point), strict=True
        ):
            ox, oy = offset[holder]
            x, y = d.body(holder).point(point)
            lines += [
                f"  <link name={quoteattr(frame)}/>",
                f'  <joint name={quoteattr(frame + "_weld")} type="fixed">',
                f"    <parent link={quoteattr(holder)}/>",
                f"    <child link={quoteattr(frame)}/>",
                f"    {_origin(x - ox, y - oy)}",
                "  </joint>",
            ]
    for i, j in enumerate(d.actuated, 1):
        lines += [
            f'  <transmission name="tau{i}_transmission">',
            "    <type>transmission_interface/SimpleTransmission</type>",
            f"    <joint name={quoteattr(j.name)}>",
            "      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>",
            "    </joint>",
            f'    <actuator name="tau{i}">',
            "      <mechanicalReduction>1</mechanicalReduction>",
            "    </actuator>",
            "  </transmission>",
        ]
    src = f" ({d.source})".replace("--", "- -") if d.source else ""  # no '--' inside an XML comment
    head = (
        '<?xml version="1.0"?>\n'
        f"<!-- robot {d.name!r}{src}: its spanning tree, written by decoupled_rrr.formats.urdf.\n"
        "     SI units. Planar: joints about z, gravity in the plane (the sidecar's 'gravity', not\n"
        "     Pinocchio's default along z); loop closures in the sidecar .closures.yaml. -->\n"
    )
    return head + "\n".join(lines) + "\n</robot>\n"


def closures(robot: Robot) -> dict:
    """The sidecar's content (module docstring): ``closed_loop`` (list of [frame, frame]), ``type``
    (list of ``"3D"``), ``name_mot`` (the actuated joints), ``joint_name``, ``joint_type`` (empty)
    and ``gravity`` ([gx, gy, 0], m/s^2)."""
    d = robot.description
    return {
        "closed_loop": [list(closure_frames(j.name)) for j in d.loops],
        "type": ["3D" for _ in d.loops],
        "name_mot": [j.name for j in d.actuated],
        "joint_name": [],
        "joint_type": [],
        "gravity": [float(d.gravity[0]), float(d.gravity[1]), 0.0],
    }


def closures_yaml(robot: Robot) -> str:
    """The sidecar YAML text of :func:`closures` (flow lists, one key a line, as Gepetto's files)."""
    c = closures(robot)

    def flow(v) -> str:
        if isinstance(v, list):
            return "[" + ", ".join(flow(x) for x in v) + "]"
        return _f(v) if isinstance(v, float) else f"'{v}'"

    head = (
        f"# Loop closures of robot {robot.name!r} for its URDF, in the form of Gepetto's\n"
        "# toolbox-parallel-robots (closed_loop: frame pairs; type: 3D, a point contact; name_mot:\n"
        "# the actuated joints). gravity (m/s^2): the robot's, in its plane (URDF has none).\n"
    )
    return head + "".join(f"{k}: {flow(v)}\n" for k, v in c.items())


def sidecar_path(urdf_path: str | os.PathLike) -> Path:
    """The sidecar's path beside a URDF: ``robot.urdf`` -> ``robot.closures.yaml``."""
    p = Path(urdf_path)
    return p.with_name((p.stem if p.suffix == ".urdf" else p.name) + ".closures.yaml")


def write_urdf(robot: Robot, path: str | os.PathLike) -> tuple[Path, Path]:
    """Write the URDF (:func:`robot_urdf`) at ``path`` and its sidecar (:func:`closures_yaml`) at
    :func:`sidecar_path`, each atomically. Returns the two paths."""
    path = Path(path)
    urdf, sidecar = robot_urdf(robot), closures_yaml(robot)
    atomic_write_text(path, urdf)
    side = sidecar_path(path)
    atomic_write_text(side, sidecar)
    return path, side
