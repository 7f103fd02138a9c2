"""The structural checks of a robot description (no geometry solved): one line per fault.

:class:`~.description.RobotDescription` runs :func:`validate` when it is made. Each fault raises a
:class:`~decoupled_rrr.robots.parts.RobotFileError` naming the key of the file (``joints.q21.child``): a joint
whose point is not on its body, a body outside the spanning tree or with two parents, a loop
that cannot close (its longest side longer than the sum of the others), a mobility n - m that is
not the number of actuators, a negative mass, an inertia no rigid body has (negative; for a
slender link, more than m c (L - c), the bound of all its mass at its two ends), friction or
limits on a passive joint, a mode at a joint that is not a revolute one. The model
(:mod:`decoupled_rrr.robots.model`) checks the rest at the home pose: the rank of the closure Jacobian, the
assembly.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from .parts import BASE, DET_PHI_P, Body, Joint, JointType

if TYPE_CHECKING:
    from .description import RobotDescription  # which runs validate: the type alone here

__all__ = ["validate"]

_SLENDER_TOL = 1e-12
"""Relative slack of the slender-link checks (a centre of mass on the link, its inertia bound)."""


def validate(d: RobotDescription) -> None:
    """Raise :class:`~decoupled_rrr.robots.parts.RobotFileError` at the first structural fault of ``d``."""
    if not d.name.strip():
        d.fail("robot.name", "is empty: give the robot a name (it names its MJCF and URDF models)")
    bodies = {}
    for b in d.bodies:
        if b.name in bodies:
            d.fail(f"bodies.{b.name}", "is given twice")
        bodies[b.name] = b
    if BASE not in bodies:
        d.fail("[base]", "is missing: the fixed body's points (the base joints)")
    for b in d.bodies:
        if b.name != BASE:
            _check_body(d, b)
    names = set()
    for j in d.joints:
        if j.name in names:
            d.fail(f"joints.{j.name}", "is given twice")
        names.add(j.name)
        _check_joint(d, j, bodies)
    _check_tree(d, bodies)
    _check_task(d, bodies)
    _check_counts(d)
    _check_loops_can_close(d, bodies)
    _check_modes(d)
    if len(d.home) != d.dof:
        d.fail("[home]", f"must give the {d.dof} task coordinates {', '.join(d.task.names)}, got {d.home!r}")
    if len(d.gravity) != 2 or not all(math.isfinite(g) for g in d.gravity):
        d.fail("gravity.vector", f"must be 2 finite numbers (m/s^2), got {d.gravity!r}")


def _check_body(d: RobotDescription, b: Body) -> None:
    key = f"bodies.{b.name}"
    if "." in b.name or not b.name:
        d.fail(key, "is not a valid body name (no dots)")
    if not math.isfinite(b.mass) or b.mass < 0.0:
        d.fail(f"{key}.mass", f"must be >= 0 (kg), got {b.mass:g}")
    if not math.isfinite(b.inertia) or b.inertia < 0.0:
        d.fail(
            f"{key}.inertia",
            f"must be >= 0 (kg m^2, about the centre of mass), got {b.inertia:g}: no rigid body has a "
            "negative axial inertia",
        )
    if b.length is not None:
        L = b.length
        if not L > 0.0:
            d.fail(f"{key}.length", f"must be > 0 (m), got {L:g}")
        cx, cy = b.com
        slack = _SLENDER_TOL * L
        if abs(cy) > slack or not -slack <= cx <= L + slack:
            d.fail(
                f"{key}.com",
                f"= [{cx:g}, {cy:g}] m is not on the slender link, which lies from [0, 0] to [{L:g}, 0] "
                "in its frame (give the body as points = {...} if it is not a slender link)",
            )
        bound = b.mass * cx * (L - cx)
        if b.inertia > bound * (1.0 + 1e-9) + 1e-300:
            d.fail(
                f"{key}.inertia",
                f"= {b.inertia:g} kg m^2 is more than a slender link of length {L:g} m, mass {b.mass:g} kg "
                f"and centre of mass at {cx:g} m can have, m c (L - c) = {bound:g} kg m^2 (all its mass at "
                "its ends); give the body as points = {...} (a body of any shape) if it is not slender",
            )
    for p, xy in b.points:
        if len(xy) != 2 or not all(math.isfinite(v) for v in xy):
            d.fail(f"{key}.points.{p}", f"must be [x, y] in m, got {xy!r}")


def _split_point(d: RobotDescription, key: str, body: str, point: str, bodies: dict) -> Body:
    if body not in bodies:
        known = ", ".join(bodies)
        d.fail(key, f"names the body {body!r}, which is not in the file (bodies: {known})")
    b = bodies[body]
    if point not in b.point_names:
        d.fail(
            key,
            f"= '{body}.{point}' is not on its body: body {body!r} has the points "
            f"{', '.join(b.point_names) or '(none)'}",
        )
    return b


def _check_joint(d: RobotDescription, j: Joint, bodies: dict) -> None:
    key = f"joints.{j.name}"
    if "." in j.name or not j.name:
        d.fail(key, "is not a valid joint name (no dots)")
    if j.name == DET_PHI_P:
        d.fail(key, f"is a reserved name: {DET_PHI_P} in a mode is the sign of det Phi_p")
    _split_point(d, f"{key}.parent", j.parent, j.parent_point, bodies)
    _split_point(d, f"{key}.child", j.child, j.child_point, bodies)
    if j.parent == j.child:
        d.fail(key, f"joins the body {j.parent!r} to itself")
    if j.child == BASE and not j.closes_loop:
        d.fail(f"{key}.child", "is the base: the base is the root of the tree (swap parent and child)")
    if j.closes_loop and j.type is not JointType.REVOLUTE:
        d.fail(f"{key}.type", f"= {j.type.value!r}: a loop-closing joint must be revolute")
    if j.actuated and (j.closes_loop or j.type is JointType.FIXED):
        why = "a loop-closing joint" if j.closes_loop else "a fixed joint"
        d.fail(f"{key}.actuated", f"is true on {why}: only a tree joint with a coordinate can be actuated")
    if not j.actuated:
        for what, v in (("viscous", j.viscous), ("coulomb", j.coulomb)):
            if v != 0.0:
                d.fail(
                    f"{key}.{what}",
                    "is given on a passive joint (no actuated = true): friction is modelled at actuators",
                )
        for what, v in (("effort_limit", j.effort_limit), ("speed_limit", j.speed_limit)):
            if v != math.inf:
                d.fail(
                    f"{key}.{what}",
                    "is given on a passive joint (no actuated = true): limits are the actuators'",
                )
    for what, v in (("viscous", j.viscous), ("coulomb", j.coulomb)):
        if not math.isfinite(v) or v < 0.0:
            d.fail(f"{key}.{what}", f"must be a finite number >= 0, got {v:g}")
    for what, v in (("effort_limit", j.effort_limit), ("speed_limit", j.speed_limit)):
        if not v > 0.0:
            d.fail(f"{key}.{what}", f"must be > 0, got {v:g}")
    if j.type is JointType.PRISMATIC:
        n = math.hypot(*j.axis)
        if not abs(n - 1.0) < 1e-9:
            d.fail(f"{key}.axis", f"must be a unit vector in the parent's frame, got {list(j.axis)!r}")


def _check_tree(d: RobotDescription, bodies: dict) -> None:
    parent_of: dict[str, Joint] = {}
    for j in d.joints:
        if j.closes_loop:
            continue
        if j.child in parent_of:
            d.fail(
                f"joints.{j.name}.child",
                f"= {j.child!r} already hangs from joint {parent_of[j.child].name!r}: a body has one parent "
                "in the spanning tree; mark one of the two closes_loop = true",
            )
        parent_of[j.child] = j
    for b in bodies:
        if b == BASE:
            continue
        seen = [b]
        while seen[-1] != BASE:
            j = parent_of.get(seen[-1])
            if j is None:
                d.fail(
                    f"bodies.{b}",
                    "is not connected to the base: no tree joint has it (or a body it hangs from) "
                    "as its child",
                )
            if j.parent in seen:
                d.fail(
                    f"joints.{j.name}",
                    f"closes a cycle of tree joints through {j.parent!r}: mark it closes_loop",
                )
            seen.append(j.parent)


def _check_task(d: RobotDescription, bodies: dict) -> None:
    t = d.task
    _split_point(d, "task.point", t.body, t.point, bodies)
    if t.body == BASE:
        d.fail("task.point", "is on the base: the task point must move")
    if t.angle_body is not None and t.angle_body not in bodies:
        d.fail("task.angle", f"names the body {t.angle_body!r}, which is not in the file")
    if t.angle_body == BASE:
        d.fail("task.angle", "is the base: phi must be the angle of a moving body")


def _check_counts(d: RobotDescription) -> None:
    n, m, a = len(d.coordinates), 2 * len(d.loops), len(d.actuated)
    if a != d.dof:
        d.fail(
            "joints",
            f"have {a} actuated joint(s) ({', '.join(j.name for j in d.actuated) or 'none'}) but the task "
            f"has {d.dof} coordinates ({', '.join(d.task.names)}): a parallel robot has one actuator per "
            "task coordinate",
        )
    if n - m != a:
        d.fail(
            "joints",
            f"give a mobility of n - m = {n} - {m} = {n - m} ({n} tree coordinates, {len(d.loops)} loop(s) "
            f"of 2 closure equations) but {a} actuated joints: the mechanism's mobility must be the number "
            "of actuators",
        )


def _loop_sides(d: RobotDescription, cut: Joint) -> list[tuple[str, float]] | None:
    """The loop of a cut joint as (what, length) sides when every joint on it is revolute or fixed
    (a polygon of rigid sides); None when a prismatic joint is on it."""
    by_child = {j.child: j for j in d.joints if not j.closes_loop}

    def path(body):  # joints from body up to the base
        out = []
        while body != BASE:
            j = by_child[body]
            out.append(j)
            body = j.parent
        return out

    pa, pc = path(cut.parent), path(cut.child)
    common = {j.name for j in pa} & {j.name for j in pc}
    pa = [j for j in pa if j.name not in common]
    pc = [j for j in pc if j.name not in common]
    if any(j.type is JointType.PRISMATIC for j in pa + pc):
        return None
    # the cycle: cut.parent's point, up pa to the common body, down pc to cut.child's point
    sides = []

    def side(body: str, p1: str, p2: str):
        b = d.body(body)
        (x1, y1), (x2, y2) = b.point(p1), b.point(p2)
        return (body, math.hypot(x2 - x1, y2 - y1))

    point = cut.parent_point
    for j in pa:
        sides.append(side(j.child, point, j.child_point))
        point = j.parent_point
    top = pa[-1].parent if pa else cut.parent
    point_c = cut.child_point
    sides_c = []
    for j in pc:
        sides_c.append(side(j.child, point_c, j.child_point))
        point_c = j.parent_point
    sides.append(side(top, point, point_c))
    return sides + sides_c[::-1]


def _check_loops_can_close(d: RobotDescription, bodies: dict) -> None:
    for cut in d.loops:
        sides = _loop_sides(d, cut)
        if not sides:
            continue
        longest = max(sides, key=lambda s: s[1])
        rest = sum(s[1] for s in sides) - longest[1]
        if longest[1] > rest * (1.0 + 1e-12):
            others = " + ".join(f"{s[1]:g}" for s in sides if s is not longest)
            d.fail(
                f"joints.{cut.name}",
                f"closes a loop that cannot close: its side on body {longest[0]!r} is {longest[1]:g} m, "
                f"longer than the sum of the others, {rest:g} m ({others})",
            )


def _check_modes(d: RobotDescription) -> None:
    joints = {j.name: j for j in d.joints}
    for kind, modes in (("working_modes", d.working_modes), ("assembly_modes", d.assembly_modes)):
        seen = set()
        for m in modes:
            if m.name in seen:
                d.fail(f"{kind}.{m.name}", "is given twice")
            seen.add(m.name)
            for jn, s in m.signs:
                key = f"{kind}.{m.name}.{jn}"
                if jn == DET_PHI_P:
                    if kind == "working_modes":
                        d.fail(
                            key,
                            "is the sign of det Phi_p, a branch of the direct geometry: an assembly mode's",
                        )
                    if not d.loops:
                        d.fail(key, "is the sign of det Phi_p, but the robot has no loop (no Phi)")
                    if s not in (1, -1):
                        d.fail(key, f"must be +1 or -1 (the sign of det Phi_p), got {s!r}")
                    continue
                if jn not in joints:
                    d.fail(key, f"names no joint of the file (joints: {', '.join(joints)})")
                if joints[jn].type is not JointType.REVOLUTE:
                    d.fail(
                        key, f"names a {joints[jn].type.value} joint: a mode is a sign at a revolute joint"
                    )
                if s not in (1, -1):
                    d.fail(
                        key, f"must be +1 or -1 (the sign of sin of the joint's relative angle), got {s!r}"
                    )
