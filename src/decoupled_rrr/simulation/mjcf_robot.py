"""The MJCF of any robot from its file: the spanning tree as nested bodies, the loops as connects.

:func:`build_robot_mjcf` writes the MuJoCo model of a :class:`~decoupled_rrr.robots.Robot`
(``docs/robots.md``) the way :func:`.mjcf.build_mjcf` writes the paper's robot, with no code per
robot:

* **bodies**: every moving body of the file, nested as its spanning tree (each body inside the
  body its tree joint hangs from, children in file order), with the file's names; each body's
  frame is the file's (its points, centre of mass and axes are the file's numbers), placed at the
  assembled pose (default the file's ``[home]``, in its default working mode);
* **joints**: a revolute tree joint is a ``hinge`` about z at the child's point, a prismatic one a
  ``slide`` along its axis, a fixed one no joint (the child is welded); each has the file's name
  and ``ref`` = its coordinate at the assembled pose, so ``qpos0`` is that pose and MuJoCo's joint
  values are the file's q (relative angles, rad; slides, m);
* **inertias**: mass, centre of mass and axial inertia about it (``diaginertia`` =
  [INERTIA_EPS, I, I], a thin rod along x, as :mod:`.mjcf` explains; MuJoCo refuses a moving body
  with no mass, so a massless body gets :data:`MASS_EPS`);
* **loops**: each cut joint is an ``equality/connect`` named ``close_JOINT`` between two sites,
  site1 the child's point, site2 the parent's, so that MuJoCo's constraint residual is the file's
  Phi = p_child - p_parent (its z row is identically zero in plane motion);
* **motors**: one ``motor`` (gear 1) per actuated joint, named ``tau1, tau2, ...`` in the file's
  order (``ctrl`` is tau in the order of ``tau1_Nm, tau2_Nm, ...``), ``ctrlrange`` from the
  file's ``effort_limit`` when finite;
* **friction**: a joint's ``viscous`` friction is the hinge's or slide's ``damping`` (MuJoCo's
  passive force -b qd, which the model's tau_f = b qd_a overcomes), its ``coulomb`` friction
  MuJoCo's ``frictionloss`` (a regularised dry friction, not the model's exact sign(qd_a); the
  example robots have none). The paper's MJCF has neither: its design has no friction;
* **gravity**: the file's vector, in the plane (``gravity="gx gy 0"``; a horizontal robot has
  [0, 0]: gravity normal to the plane does no work on it);
* **sites**: every named point of every body, named ``BODY.POINT`` as in the file (the base's on
  the world body), and ``task`` at the task point; sensors ``framepos`` of ``task``.

The numerical settings are :mod:`.mjcf`'s (RK4, Newton, constraint time constant 2 dt,
``solimp`` 0.9999, contacts off); :mod:`decoupled_rrr.simulation` explains them.

Examples
--------
>>> from pathlib import Path
>>> import mujoco
>>> from decoupled_rrr.robots import load_robot
>>> robot = load_robot(Path(__file__).parents[3] / "examples" / "robots" / "scherbot.toml")
>>> m = mujoco.MjModel.from_xml_string(build_robot_mjcf(robot))
>>> m.nq, m.nu, m.neq, [float(g) for g in m.opt.gravity]
(4, 2, 1, [0.0, -9.81, 0.0])
>>> round(float(m.body_subtreemass[0]), 4)       # 2 x 1.2093 + 2 x 0.8925 + 0.5 kg
4.7036
"""

from __future__ import annotations

import copy
import functools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from ..errors import InputError
from ..robots import load_robot
from ..robots.description import BASE, JointType
from ..robots.tree import frames
from .settings import DEFAULT_TIMESTEP, INERTIA_EPS, Integrator, import_mujoco, model_options

if TYPE_CHECKING:
    import os

    from numpy.typing import ArrayLike

    from ..robots.robot import Robot

__all__ = [
    "build_robot_mjcf",
    "load_robot_model",
    "MujocoIndex",
    "mujoco_index",
    "MASS_EPS",
    "TASK_SITE",
    "compiled_robot_model",
    "as_robot",
]

MASS_EPS = 1e-12
"""Mass (kg) given to a moving body the file leaves massless (MuJoCo refuses a massless moving body)."""

TASK_SITE = "task"
"""The site at the file's task point."""


def _f(v: float) -> str:
    return repr(float(v))


def _quat(theta: float) -> str:
    return f"{_f(math.cos(theta / 2))} 0 0 {_f(math.sin(theta / 2))}"


def _inertial(body) -> str:
    mass = body.mass if body.mass > 0.0 else MASS_EPS
    Izz = max(float(body.inertia), INERTIA_EPS)
    return (
        f'<inertial pos="{_f(body.com[0])} {_f(body.com[1])} 0" mass="{_f(mass)}" '
        f'diaginertia="{_f(INERTIA_EPS)} {_f(Izz)} {_f(Izz)}"/>'
    )


def _sites(body, indent: str) -> list[str]:
    return [
        f'{indent}<site name="{body.name}.{p}" pos="{_f(x)} {_f(y)} 0" size="0.005"/>'
        for p, (x, y) in body.points
    ]


def as_robot(robot: Robot | str | os.PathLike) -> Robot:
    """A :class:`~decoupled_rrr.robots.Robot` as given, or the robot of a robot file's path."""
    if hasattr(robot, "description") and hasattr(robot, "model"):
        return cast("Robot", robot)  # duck-typed: a Robot (or one like it), not a path
    return load_robot(robot)


def _assembled_q(robot, pose, working) -> np.ndarray:
    """q (n,) of the tree at ``pose`` (the file's home by default) in a working mode."""
    d = robot.dof
    pose = np.asarray(robot.description.home if pose is None else pose, dtype=float)
    if pose.shape != (d,) or not np.all(np.isfinite(pose)):
        raise InputError(
            f"pose must be {d} finite numbers [{', '.join(robot.task_names)}] of robot {robot.name!r}, "
            f"got {pose.tolist()}"
        )
    return robot.inverse_geometry(pose, working=working)


def build_robot_mjcf(
    robot: Robot | str | os.PathLike,
    *,
    pose: ArrayLike | None = None,
    working: str | None = None,
    torque_limit: float | None = None,
    timestep: float = DEFAULT_TIMESTEP,
    integrator: Integrator = Integrator.RK4,
) -> str:
    """MJCF text of a robot from its file, assembled at ``pose`` (module docstring).

    Parameters
    ----------
    robot : Robot or path
        From :func:`~decoupled_rrr.robots.load_robot`, or a robot file's path.
    pose : array_like, shape (d,), optional
        Task pose of the assembly (m, m[, rad]); default the file's ``[home]``. ``qpos0`` is the
        tree's q there (the model's inverse geometry).
    working : str, optional
        The working mode of that assembly (default the file's).
    torque_limit : float, optional
        A symmetric limit |tau_i| <= torque_limit (N m, or N) on every motor, in place of the
        file's ``effort_limit``.
    timestep : float
        MuJoCo time step (s).
    integrator : Integrator

    Returns
    -------
    str
        The MJCF document: joints named as the file's tree joints (``MujocoIndex`` maps them to
        q), motors ``tau1..tau_d``, sites ``BODY.POINT`` and ``task``, equality constraints
        ``close_JOINT``.
    """
    robot = as_robot(robot)
    q = _assembled_q(robot, pose, working)
    timestep, integrator, torque_limit = model_options(timestep, integrator, torque_limit)
    d, tree = robot.description, robot.model.tree
    f = frames(tree, q[:, None])
    theta, ox, oy = ([float(np.ravel(v)[0]) for v in vs] for vs in (f.theta, f.ox, f.oy))
    children: dict[int, list] = {}
    for link in tree.links:
        children.setdefault(link.parent, []).append(link)

    def body_xml(link, depth: int) -> list[str]:
        ind = "  " * depth
        b, p = link.body, link.parent
        body = d.body(tree.names[b])
        joint = d.joint(link.joint)
        c, s = math.cos(theta[p]), math.sin(theta[p])
        dx, dy = ox[b] - ox[p], oy[b] - oy[p]
        pos = (c * dx + s * dy, -s * dx + c * dy)  # the body's origin in its parent's frame
        rel = theta[b] - theta[p]
        lines = [f'{ind}<body name="{body.name}" pos="{_f(pos[0])} {_f(pos[1])} 0" quat="{_quat(rel)}">']
        damping = f' damping="{_f(joint.viscous)}"' if joint.viscous else ""
        damping += f' frictionloss="{_f(joint.coulomb)}"' if joint.coulomb else ""
        if joint.type is JointType.REVOLUTE:
            (rx, ry), k = link.r_child, link.coordinate
            lines.append(
                f'{ind}  <joint name="{joint.name}" type="hinge" axis="0 0 1" pos="{_f(rx)} {_f(ry)} 0" '
                f'ref="{_f(q[k])}"{damping}/>'
            )
        elif joint.type is JointType.PRISMATIC:
            ca, sa = math.cos(link.angle), math.sin(link.angle)
            ax, ay = link.axis
            axis = (ca * ax + sa * ay, -sa * ax + ca * ay)  # the parent's axis in the child's frame
            lines.append(
                f'{ind}  <joint name="{joint.name}" type="slide" axis="{_f(axis[0])} {_f(axis[1])} 0" '
                f'ref="{_f(q[link.coordinate])}"{damping}/>'
            )
        lines.append(f"{ind}  {_inertial(body)}")
        lines += [
            f'{ind}  <geom name="{body.name}.{a}_{z}" type="capsule" fromto="{_f(pa[0])} {_f(pa[1])} 0 '
            f'{_f(pz[0])} {_f(pz[1])} 0" size="0.004" rgba="0.3 0.5 0.8 1"/>'
            for (a, pa), (z, pz) in zip(body.points, body.points[1:], strict=False)
        ]
        lines += _sites(body, ind + "  ")
        if b == tree.task_body:
            tx, ty = tree.task_point
            lines.append(f'{ind}  <site name="{TASK_SITE}" pos="{_f(tx)} {_f(ty)} 0" size="0.007"/>')
        for child in children.get(b, []):
            lines += body_xml(child, depth + 1)
        lines.append(f"{ind}</body>")
        return lines

    world = _sites(d.body(BASE), "    ")
    for link in children.get(0, []):
        world += body_xml(link, 2)
    solref = f"{_f(2 * timestep)} 1"
    solimp = "0.9999 0.9999 0.001 0.5 2"
    connects = [
        f'    <connect name="close_{j.name}" site1="{j.child}.{j.child_point}" '
        f'site2="{j.parent}.{j.parent_point}" solref="{solref}" solimp="{solimp}"/>'
        for j in d.loops
    ]
    motors = []
    for i, j in enumerate(d.actuated, 1):
        limit = torque_limit if torque_limit is not None else j.effort_limit
        rng = "" if math.isinf(limit) else f' ctrllimited="true" ctrlrange="{_f(-limit)} {_f(limit)}"'
        motors.append(f'    <motor name="tau{i}" joint="{j.name}" gear="1"{rng}/>')
    gx, gy = d.gravity
    src = f" ({d.source})" if d.source else ""
    pose_text = ", ".join(
        f"{n} = {_f(v)}" for n, v in zip(robot.task_names, robot.model.task(q[None])[0], strict=True)
    )
    return f"""<mujoco model="{d.name}">
  <!-- robot {d.name!r}{src} from its description file, assembled at {pose_text}
       (m, rad). Written by decoupled_rrr.simulation.build_robot_mjcf. SI units. -->
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="{_f(timestep)}" integrator="{integrator.value}" gravity="{_f(gx)} {_f(gy)} 0"
          jacobian="dense" solver="Newton" iterations="50" tolerance="1e-12">
    <flag contact="disable"/>
  </option>
  <default>
    <geom contype="0" conaffinity="0" group="1"/>
    <joint damping="0" armature="0" frictionloss="0" limited="false"/>
  </default>
  <worldbody>
{chr(10).join(world)}
  </worldbody>
  <equality>
{chr(10).join(connects)}
  </equality>
  <actuator>
{chr(10).join(motors)}
  </actuator>
  <sensor>
    <framepos name="{TASK_SITE}_pos" objtype="site" objname="{TASK_SITE}"/>
  </sensor>
</mujoco>
"""


def load_robot_model(
    robot: Robot | str | os.PathLike, *, pose: ArrayLike | None = None, **options: Any
) -> Any:
    """Compiled ``mujoco.MjModel`` of :func:`build_robot_mjcf` (same arguments): a fresh copy of
    the model compiled once per MJCF text."""
    return copy.copy(compiled_robot_model(build_robot_mjcf(robot, pose=pose, **options)))


@functools.lru_cache(maxsize=16)
def compiled_robot_model(xml: str):
    """The MuJoCo model (``mujoco.MjModel``) compiled from the MJCF text ``xml``."""
    return import_mujoco().MjModel.from_xml_string(xml)


@dataclass(frozen=True)
class MujocoIndex:
    """Where a robot's quantities are in its MuJoCo model (:func:`mujoco_index`).

    Attributes
    ----------
    qpos, dof : ndarray of int, shape (n,)
        ``qpos`` and ``qvel`` addresses of the tree's coordinates q, in the file's order.
    actuated : ndarray of int, shape (d,)
        ``qvel`` addresses of the actuated joints, in the file's order (= the motors' order).
    task_site : int
        The ``task`` site's id.
    angle_body : int or None
        The MuJoCo body id of the task's angle body (3-DOF robots), else None.
    cuts : tuple of (int, int)
        Per loop, the ids of its connect's site1 (child point) and site2 (parent point).
    """

    qpos: np.ndarray
    dof: np.ndarray
    actuated: np.ndarray
    task_site: int
    angle_body: int | None
    cuts: tuple


def mujoco_index(model: Any, robot: Robot) -> MujocoIndex:
    """The :class:`MujocoIndex` of a model built by :func:`build_robot_mjcf` for ``robot``."""
    mujoco = import_mujoco()
    obj = mujoco.mjtObj
    d = robot.description

    def jid(name):
        return mujoco.mj_name2id(model, obj.mjOBJ_JOINT, name)

    def sid(name):
        return mujoco.mj_name2id(model, obj.mjOBJ_SITE, name)

    joints = [jid(name) for name in robot.coordinate_names]
    angle = d.task.angle_body
    return MujocoIndex(
        qpos=np.array([model.jnt_qposadr[j] for j in joints], dtype=int),
        dof=np.array([model.jnt_dofadr[j] for j in joints], dtype=int),
        actuated=np.array([model.jnt_dofadr[jid(j.name)] for j in d.actuated], dtype=int),
        task_site=sid(TASK_SITE),
        angle_body=None if angle is None else mujoco.mj_name2id(model, obj.mjOBJ_BODY, angle),
        cuts=tuple((sid(f"{j.child}.{j.child_point}"), sid(f"{j.parent}.{j.parent_point}")) for j in d.loops),
    )
