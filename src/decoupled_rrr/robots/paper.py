"""The paper's robot (the 3-RRR decoupled robot of Briot et al., RoManSy 2012) as a description.

:func:`robot_from_design` writes a :class:`~decoupled_rrr.design.Design` as a robot description
(``examples/robots/decoupled_3rrr.toml`` is ``PAPER_DESIGN`` written so), in the conventions of
``docs/conventions.md``:

* bodies ``proximal1..3`` (O_i A_i), ``distal1..3`` (A_i B_i, B_1 = B_2 = C) and ``platform``
  (frame at C, x axis along C B3, so phi is the platform's angle);
* tree joints ``q11, q12, q13`` (actuated, absolute angles since the base frame is x0),
  ``q21, q22, q23`` (elbows, relative: q2_i - q1i), ``qp`` (the platform on distal1 at C,
  relative: phi - q2_1); cut joints ``C`` (distal2 on distal1 at C: the five-bar's loop, its
  relative angle q2_2 - q2_1) and ``B3`` (distal3 on the platform: leg 3's loop, relative angle
  q2_3 - phi);
* working modes named by the design's signs gamma_i (``"+-+"`` is (1, -1, 1), the default):
  gamma_i = sign cross(O_i B_i, O_i A_i) = sign sin(q1i - q2_i) = -sign sin(q2_i - q1i);
* assembly modes named by (mu, sigma) (``"++"``, ...): mu = sign cross(A_1 C, A_2 C) =
  sign sin(q2_2 - q2_1) at ``C``, sigma = sign cross(C B3, A3 B3) = sign sin(q2_3 - phi) at ``B3``.

Examples
--------
>>> from decoupled_rrr.design import PAPER_DESIGN
>>> d = robot_from_design(PAPER_DESIGN)
>>> [j.name for j in d.coordinates], [j.name for j in d.loops]
(['q11', 'q21', 'qp', 'q12', 'q22', 'q13', 'q23'], ['C', 'B3'])
>>> d.working_modes[0]
Mode(name='+-+', signs=(('q21', -1), ('q22', 1), ('q23', -1)))
"""

from __future__ import annotations

import itertools
from typing import TYPE_CHECKING

import numpy as np

from ..design import PAPER_DESIGN, PAPER_START_POSE, Design
from ..geometry import assembly_modes, inverse_geometry
from ..singularities import singularity_indicators
from .description import BASE, Body, Joint, JointType, Mode, RobotDescription, Task

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = ["robot_from_design", "PAPER_SOURCE", "design_of"]

PAPER_SOURCE = (
    "Briot, Arakelian, Chablat, Wenger, 'Optimal force generation of 3-RRR decoupled planar robots for "
    "ensuring unlimited platform rotation', RoManSy 19 (2012), Section 3.2"
)
"""The ``source`` of the paper's robot file (``[robot]``): the seed paper and its section."""

R = JointType.REVOLUTE


def _sign_name(signs) -> str:
    return "".join("+" if s > 0 else "-" for s in signs)


def _link(name: str, L: float, m: float, r: float, inertia: float) -> Body:
    """A slender link when a slender link can have its inertia (I <= m c (L - c)), else a body with
    the same two points (the description refuses a slender link with more)."""
    c = r * L
    if inertia <= m * c * (L - c):
        return Body(name, (("start", (0.0, 0.0)), ("end", (L, 0.0))), m, (c, 0.0), inertia, length=L)
    return Body(name, (("start", (0.0, 0.0)), ("end", (L, 0.0))), m, (c, 0.0), inertia)


def _regular_home(d: Design) -> np.ndarray:
    """The paper's start pose if the design reaches it away from every singularity, else the most
    regular pose of a grid (the largest smallest alignment sine)."""

    def margin(X):
        X = np.atleast_2d(X)
        ok = inverse_geometry(d, X, mask=True).reachable.all(-1)
        out = np.full(len(X), -1.0)
        if ok.any():
            s = singularity_indicators(d, X[ok])
            sines = np.column_stack([np.abs(s.type1), np.abs(s.fivebar), np.abs(s.orientation)])
            out[ok] = sines.min(-1)
        return out

    if margin(PAPER_START_POSE)[0] > 0.05:
        return PAPER_START_POSE.copy()
    reach = max(d.L1) + max(d.L2)
    g = np.linspace(-1.0, 1.0, 21) * reach
    phis = np.linspace(-np.pi, np.pi, 12, endpoint=False)
    X = np.array([[0.5 * d.xO2 + a, b, c] for a in g for b in g for c in phis])
    return X[int(np.argmax(margin(X)))]


def robot_from_design(design: Design = PAPER_DESIGN, *, home: ArrayLike | None = None) -> RobotDescription:
    """The robot description of a 3-RRR decoupled design (the paper's robot by default).

    Parameters
    ----------
    design : Design
    home : array_like (3,), optional
        The home pose [x, y, phi] (m, m, rad); default the paper's start pose (Section 3.2) where
        the design reaches it regularly, else the most regular pose of a grid. The default
        assembly mode is the home pose's.

    Returns
    -------
    RobotDescription
        Gravity (0, 0): the paper's robot is horizontal (gravity along z0).
    """
    d = design
    home = _regular_home(d) if home is None else np.asarray(home, dtype=float)
    mu, sigma = (int(v) for v in assembly_modes(d, home))
    bodies = [Body(BASE, (("O1", (0.0, 0.0)), ("O2", (d.xO2, 0.0)), ("O3", (d.xO3, d.yO3))))]
    for i in range(3):
        bodies.append(_link(f"proximal{i + 1}", d.L1[i], d.m1[i], d.r1[i], d.I1[i]))
        bodies.append(_link(f"distal{i + 1}", d.L2[i], d.m2[i], d.r2[i], d.I2[i]))
    c = d.rp * d.R
    bodies.append(
        Body("platform", (("C", (0.0, 0.0)), ("B3", (d.R, 0.0))), d.mp, (c, 0.0), max(d.Ip_com, 0.0))
    )

    def joint(name, parent, child, **kw):
        (pb, pp), (cb, cp) = parent.split("."), child.split(".")
        return Joint(name, R, pb, pp, cb, cp, **kw)

    joints = [
        joint("q11", "base.O1", "proximal1.start", actuated=True),
        joint("q21", "proximal1.end", "distal1.start"),
        joint("qp", "distal1.end", "platform.C"),
        joint("q12", "base.O2", "proximal2.start", actuated=True),
        joint("q22", "proximal2.end", "distal2.start"),
        joint("C", "distal1.end", "distal2.end", closes_loop=True),
        joint("q13", "base.O3", "proximal3.start", actuated=True),
        joint("q23", "proximal3.end", "distal3.start"),
        joint("B3", "platform.B3", "distal3.end", closes_loop=True),
    ]
    working = [tuple(d.working)] + [w for w in itertools.product((1, -1), repeat=3) if w != tuple(d.working)]
    working_modes = tuple(
        Mode(_sign_name(w), tuple((f"q2{i + 1}", -w[i]) for i in range(3))) for w in working
    )
    signs = [(mu, sigma)] + [p for p in itertools.product((1, -1), repeat=2) if p != (mu, sigma)]
    assembly = tuple(Mode(_sign_name(p), (("C", p[0]), ("B3", p[1]))) for p in signs)
    return RobotDescription(
        name="decoupled_3rrr",
        bodies=tuple(bodies),
        joints=tuple(joints),
        task=Task("platform", "C", "platform"),
        gravity=(0.0, 0.0),
        home=tuple(float(v) for v in home),
        working_modes=working_modes,
        assembly_modes=assembly,
        source=PAPER_SOURCE if design == PAPER_DESIGN else "a 3-RRR decoupled design (docs/conventions.md)",
    )


def design_of(description: RobotDescription) -> Design | None:
    """The :class:`Design` a description is the robot of (its bodies, joints, task and modes as
    :func:`robot_from_design` writes them, friction and limits aside), or None.

    The Robot of such a description runs the paper's hand-derived kernels (``dynamics``) as its fast
    path when its gravity is zero (the kernels have none; the paper's robot is horizontal).
    """
    d = description
    try:
        b = {body.name: body for body in d.bodies}
        prox = [b[f"proximal{i}"] for i in (1, 2, 3)]
        dist = [b[f"distal{i}"] for i in (1, 2, 3)]
        plat, base = b["platform"], b["base"]
        L1 = [p.point("end")[0] for p in prox]
        L2 = [p.point("end")[0] for p in dist]
        R = plat.point("B3")[0]
        working_mode = d.mode("working")
        if working_mode is None:  # no working mode: not the paper's robot
            return None
        working = tuple(-s for _, s in working_mode.signs)
        design = Design(
            R=R,
            L1=tuple(L1),
            L2=tuple(L2),
            xO2=base.point("O2")[0],
            xO3=base.point("O3")[0],
            yO3=base.point("O3")[1],
            m1=tuple(p.mass for p in prox),
            m2=tuple(p.mass for p in dist),
            I1=tuple(p.inertia for p in prox),
            I2=tuple(p.inertia for p in dist),
            r1=tuple(p.com[0] / L for p, L in zip(prox, L1, strict=True)),
            r2=tuple(p.com[0] / L for p, L in zip(dist, L2, strict=True)),
            mp=plat.mass,
            Ip=plat.inertia + plat.mass * plat.com[0] ** 2,
            rp=plat.com[0] / R,
            working=working,
        )
        ref = robot_from_design(design, home=d.home)
    except (KeyError, ValueError, TypeError, AttributeError):
        return None

    def plain(joints):
        return tuple(
            (j.name, j.type, j.parent, j.parent_point, j.child, j.child_point, j.actuated, j.closes_loop)
            for j in joints
        )

    def same_body(x: Body, y: Body) -> bool:
        return (
            x.name == y.name
            and dict(x.points) == dict(y.points)
            and abs(x.mass - y.mass) <= 1e-15 * max(1.0, x.mass)
            and abs(x.inertia - y.inertia) <= 1e-12 * max(1e-12, x.inertia, y.inertia)
            and x.com == y.com
        )

    same = (
        len(d.bodies) == len(ref.bodies)
        and all(same_body(x, y) for x, y in zip(d.bodies, ref.bodies, strict=True))
        and plain(d.joints) == plain(ref.joints)
        and d.task == ref.task
        and set(d.working_modes) <= set(ref.working_modes)
        and set(d.assembly_modes) <= set(ref.assembly_modes)
    )
    return design if same else None
