"""The robot file (TOML, ``docs/robots.md``): read into a ``RobotDescription``, written back.

:func:`read_description` parses a file with the one TOML reader
(:class:`~decoupled_rrr.io.toml_schema.Table`: every key's type checked, unknown keys refused,
each error naming the key and the file); the description's own checks (:mod:`.description`)
follow. :func:`description_to_toml` writes a description in the same layout, and it reads back
equal.

Examples
--------
>>> from decoupled_rrr.io.toml_schema import parse_toml
>>> from decoupled_rrr.robots.paper import robot_from_design
>>> d = robot_from_design()
>>> parse_description(parse_toml(description_to_toml(d), "a description")) == d
True
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

from ..io.toml_schema import Table, read_toml
from .description import BASE, Body, Joint, JointType, Mode, RobotDescription, RobotFileError, Task

__all__ = ["read_description", "parse_description", "description_to_toml"]


def read_description(path: str | os.PathLike) -> RobotDescription:
    """Read and check a robot description file (TOML, ``docs/robots.md``).

    Raises
    ------
    RobotFileError
        One line naming the key and the file: an unknown or missing key, a wrong type, a joint
        whose point is not on its body, a loop that cannot close, a mobility that is not the
        number of actuators, a negative mass, an inertia no rigid body has.
    """
    path = Path(path)
    return parse_description(read_toml(path, "robot file", RobotFileError), file=str(path))


def _point_pair(t: Table, key: str) -> tuple[str, str]:
    v = t.string(key)
    if v.count(".") != 1 or not all(v.split(".")):
        t.fail(key, f"must be 'BODY.POINT' (a body's name and one of its points), got {v!r}")
    body, point = v.split(".")
    return body, point


def _xy(t: Table, key: str) -> tuple[float, float]:
    return tuple(t.numbers(key, 2))


def _points(t: Table, key: str) -> tuple:
    table = t.section(key, required=True)
    out = []
    for p in list(table.data):
        if not p or "." in p:
            table.fail(p, "is not a valid point name (no dots: a joint names it as BODY.POINT)")
        out.append((p, _xy(table, p)))
    table.finish()
    if not out:
        t.fail(key, "must name at least one point")
    return tuple(out)


def _body(t: Table, name: str) -> Body:
    if t.has("length") and t.has("points"):
        t.fail("points", "and length are both given: a body is a slender link (length) or has named points")
    if t.has("length"):
        L = t.number("length")
        points = (("start", (0.0, 0.0)), ("end", (L, 0.0)))
    elif t.has("points"):
        L = None
        points = _points(t, "points")
    else:
        t.fail(None, "needs length = L (a slender link) or points = { NAME = [x, y], ... }")
    body = Body(
        name=name,
        points=points,
        mass=t.number("mass"),
        com=_xy(t, "com"),
        inertia=t.number("inertia"),
        length=L,
    )
    t.finish()
    return body


def _joint(t: Table, name: str) -> Joint:
    kind = t.choice("type", JointType)
    parent, parent_point = _point_pair(t, "parent")
    child, child_point = _point_pair(t, "child")
    kw: dict[str, Any] = {}  # the optional fields of Joint
    if kind is JointType.PRISMATIC:
        kw["axis"] = _xy(t, "axis")
    if kind is not JointType.REVOLUTE:
        kw["angle"] = t.angle("angle", 0.0)
    actuated = t.boolean("actuated", False)
    # read on every joint, so that friction or a limit on a passive joint gets its own message
    # (validation: "is given on a passive joint") rather than "unknown key"
    kw.update(
        viscous=t.number("viscous", 0.0, minimum=0.0),
        coulomb=t.number("coulomb", 0.0, minimum=0.0),
        effort_limit=t.number("effort_limit", math.inf, above=0.0),
        speed_limit=t.number("speed_limit", math.inf, above=0.0),
    )
    joint = Joint(
        name=name,
        type=kind,
        parent=parent,
        parent_point=parent_point,
        child=child,
        child_point=child_point,
        actuated=actuated,
        closes_loop=t.boolean("closes_loop", False),
        **kw,
    )
    t.finish()
    return joint


def _modes(root: Table, key: str) -> tuple:
    if not root.has(key):
        return ()
    t = root.section(key)
    default = t.string("default", None)
    modes = []
    for name in t.data:
        if name == "default":
            continue
        mt = t.section(name)
        signs = []
        for jn in list(mt.data):
            s = mt.integer(jn)
            if s not in (1, -1):
                mt.fail(jn, f"must be +1 or -1 (the sign of sin of the joint's relative angle), got {s!r}")
            signs.append((jn, s))
        mt.finish()
        modes.append(Mode(name, tuple(signs)))
    t.finish()
    if default is not None:
        names = [m.name for m in modes]
        if default not in names:
            t.fail("default", f"= {default!r} is not one of the modes given ({', '.join(names)})")
        modes.sort(key=lambda m: m.name != default)
    return tuple(modes)


def parse_description(data: dict, *, file: str | None = None) -> RobotDescription:
    """A :class:`RobotDescription` from a parsed TOML document (``read_description`` reads the file)."""
    root = Table(data, file=file or "robot description", error=RobotFileError)
    robot = root.section("robot", required=True)
    name = robot.string("name")
    source = robot.string("source", "")
    robot.finish()
    gravity = root.section("gravity")
    g = tuple(gravity.numbers("vector", 2, [0.0, 0.0]))
    gravity.finish()
    base = root.section("base", required=True)
    bodies = [Body(BASE, _points(base, "points"))]
    base.finish()
    bt = root.section("bodies", required=True)
    for bname in list(bt.data):
        if bname == BASE:
            bt.fail(bname, "is the fixed body: give its points in [base]")
        bodies.append(_body(bt.section(bname), bname))
    bt.finish()
    jt = root.section("joints", required=True)
    joints = [_joint(jt.section(jname), jname) for jname in list(jt.data)]
    jt.finish()
    task_t = root.section("task", required=True)
    tb, tp = _point_pair(task_t, "point")
    angle_body = task_t.string("angle", None)
    task_t.finish()
    task = Task(tb, tp, angle_body)
    actuated = [j.name for j in joints if j.actuated]
    if angle_body is not None and len(actuated) == 2:  # before [home] asks for a phi the robot lacks
        task_t.fail(
            "angle",
            f"= {angle_body!r} makes phi a third task coordinate, but the file has 2 actuated joints "
            f"({', '.join(actuated)}): a 2-DOF robot's task is x, y alone",
        )
    home_t = root.section("home", required=True)
    home = [home_t.number("x"), home_t.number("y")]
    if task.dof == 3:
        home.append(home_t.angle("phi"))
    home_t.finish()
    working = _modes(root, "working_modes")
    assembly = _modes(root, "assembly_modes")
    root.finish()
    return RobotDescription(
        name=name,
        bodies=tuple(bodies),
        joints=tuple(joints),
        task=task,
        gravity=g,
        home=tuple(home),
        working_modes=working,
        assembly_modes=assembly,
        source=source,
        file=file,
    )


# --- writing -------------------------------------------------------------------------------------


def _key(name: str) -> str:
    return name if name.replace("_", "").replace("-", "").isalnum() else f'"{name}"'


def _num(v: float) -> str:
    return repr(float(v))


def _pair(v) -> str:
    return f"[{_num(v[0])}, {_num(v[1])}]"


def description_to_toml(d: RobotDescription, *, header: str = "") -> str:
    """The TOML text of a description in the layout of ``docs/robots.md``; it reads back
    (:func:`parse_description`) to an equal description. ``header`` is written first, as comments."""
    out = [f"# {line}".rstrip() for line in header.splitlines()] if header else []
    out += ["", "[robot]", f"name = {_toml_string(d.name)}"]
    if d.source:
        out.append(f"source = {_toml_string(d.source)}")
    out += ["", "[gravity]", f"vector = {_pair(d.gravity)}                  # m/s^2, base frame"]
    base = d.body(BASE)
    out += [
        "",
        "[base]",
        "points = { " + ", ".join(f"{_key(p)} = {_pair(xy)}" for p, xy in base.points) + " }",
    ]
    for b in d.bodies:
        if b.name == BASE:
            continue
        out += ["", f"[bodies.{_key(b.name)}]"]
        if b.length is not None:
            out.append(
                f"length = {_num(b.length)}                       # m, slender link: start [0, 0], end [L, 0]"
            )
        else:
            out.append("points = { " + ", ".join(f"{_key(p)} = {_pair(xy)}" for p, xy in b.points) + " }")
        out += [
            f"mass = {_num(b.mass)}                         # kg",
            f"com = {_pair(b.com)}                  # m, in the body's frame",
            f"inertia = {_num(b.inertia)}                    # kg m^2, about the centre of mass",
        ]
    for j in d.joints:
        out += [
            "",
            f"[joints.{_key(j.name)}]",
            f'type = "{j.type.value}"',
            f'parent = "{j.parent}.{j.parent_point}"',
            f'child = "{j.child}.{j.child_point}"',
        ]
        if j.type is JointType.PRISMATIC:
            out.append(f"axis = {_pair(j.axis)}")
        if j.type is not JointType.REVOLUTE and j.angle != 0.0:
            out.append(f"angle_rad = {_num(j.angle)}")
        if j.actuated:
            out.append("actuated = true")
            unit = "N m s/rad" if j.type is JointType.REVOLUTE else "N s/m"
            if j.viscous:
                out.append(f"viscous = {_num(j.viscous)}   # {unit}")
            if j.coulomb:
                out.append(f"coulomb = {_num(j.coulomb)}   # {j.effort_unit}")
            if j.effort_limit != math.inf:
                out.append(f"effort_limit = {_num(j.effort_limit)}   # {j.effort_unit}")
            if j.speed_limit != math.inf:
                out.append(f"speed_limit = {_num(j.speed_limit)}   # {j.unit}/s")
        if j.closes_loop:
            out.append("closes_loop = true")
    out += ["", "[task]", f'point = "{d.task.body}.{d.task.point}"']
    if d.task.angle_body is not None:
        out.append(f'angle = "{d.task.angle_body}"')
    out += ["", "[home]", f"x = {_num(d.home[0])}", f"y = {_num(d.home[1])}"]
    if d.dof == 3:
        out.append(f"phi_rad = {_num(d.home[2])}")
    for kind, modes in (("working_modes", d.working_modes), ("assembly_modes", d.assembly_modes)):
        if not modes:
            continue
        out += ["", f"[{kind}]", f'default = "{modes[0].name}"']
        for m in modes:
            out.append(f"{_key(m.name)} = {{ " + ", ".join(f"{_key(jn)} = {s}" for jn, s in m.signs) + " }")
    return "\n".join(out).lstrip("\n") + "\n"


def _toml_string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'
