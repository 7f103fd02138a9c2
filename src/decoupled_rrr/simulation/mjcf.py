"""The MJCF of a design: bodies, hinges, inertias, the two connect constraints, motors and sensors.

See :mod:`decoupled_rrr.simulation` for the model (the kinematic tree, the frames, the inertia
conventions) and the numerical settings written into the file.
"""

from __future__ import annotations

import copy
import functools
import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ..design import PAPER_DESIGN, PAPER_START_POSE, Design
from ..errors import InputError
from ..geometry import inverse_geometry
from .engine import table_delay, table_samples
from .settings import (
    DEFAULT_TIMESTEP,
    GRAVITY,
    INERTIA_EPS,
    JOINTS,
    SITES,
    Integrator,
    import_mujoco,
    model_options,
)

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = ["build_mjcf", "load_model", "assembly_angles", "compiled_model"]


def _f(v: float) -> str:
    return repr(float(v))


def _quat(theta: float) -> str:
    return f"{_f(math.cos(theta / 2))} 0 0 {_f(math.sin(theta / 2))}"


def assembly_angles(design: Design, pose: ArrayLike) -> np.ndarray:
    """Hinge values (7,) in :data:`JOINTS` order at ``pose`` (rad), from the inverse geometry."""
    pose = np.asarray(pose, dtype=float)
    if pose.shape != (3,) or not np.all(np.isfinite(pose)):
        raise InputError(f"pose must be 3 finite numbers [x, y, phi], got {pose.tolist()}")
    j = inverse_geometry(design, pose)
    q, q2 = j.q, j.q2
    return np.array([q[0], q2[0] - q[0], pose[2] - q2[0], q[1], q2[1] - q[1], q[2], q2[2] - q[2]])


def _inertial(mass: float, com: float, Izz: float) -> str:
    Izz = max(float(Izz), INERTIA_EPS)
    return (
        f'<inertial pos="{_f(com)} 0 0" mass="{_f(mass)}" '
        f'diaginertia="{_f(INERTIA_EPS)} {_f(Izz)} {_f(Izz)}"/>'
    )


def build_mjcf(
    design: Design = PAPER_DESIGN,
    pose: ArrayLike | None = None,
    *,
    torque_limit: float | None = None,
    timestep: float = DEFAULT_TIMESTEP,
    integrator: Integrator = Integrator.RK4,
    ctrl_table: int = 0,
) -> str:
    """MJCF text of a design, assembled at ``pose``.

    Parameters
    ----------
    design : Design
    pose : array_like, shape (3,), optional
        Assembly pose [x, y, phi] (m, m, rad); default :data:`~decoupled_rrr.design.PAPER_START_POSE`.
        ``qpos0`` of the model is this pose (joint angles from the inverse geometry, in the
        design's working modes).
    torque_limit : float, optional
        Symmetric actuator limit |tau_i| <= torque_limit (N m), as ``ctrlrange``; none by default.
    timestep : float
        MuJoCo time step (s).
    integrator : Integrator
    ctrl_table : int
        If > 0, each motor reads its control from MuJoCo's time-stamped control history instead of
        ``ctrl``: ``nsample`` = :func:`.engine.table_samples` (``ctrl_table``) samples, read
        :func:`.engine.table_delay` late with linear interpolation; :mod:`.engine` fills it with the
        torques of every half step of the next ``ctrl_table`` steps (the default run, no callback).
        Such a model also has ``jointpos`` and ``jointvel`` sensors of every hinge after the
        ``framepos`` ones.

    Returns
    -------
    str
        The MJCF document. Joints :data:`JOINTS`; motors ``tau1..tau3`` (gear 1) on q11, q12, q13;
        sites ``C``, ``B3`` on the platform, ``leg2_end``, ``leg3_end``, ``A3``; sensors
        ``framepos`` of every site (m).

    Examples
    --------
    >>> import mujoco
    >>> m = mujoco.MjModel.from_xml_string(build_mjcf())
    >>> m.nq, m.nu, m.neq
    (7, 3, 2)
    >>> round(float(m.body_subtreemass[0]), 12)   # 6 links of 1 kg and a 0.5 kg platform
    6.5
    """
    pose = np.asarray(PAPER_START_POSE if pose is None else pose, dtype=float)
    qa = assembly_angles(design, pose)
    timestep, integrator, torque_limit = model_options(timestep, integrator, torque_limit)
    Izz_p = design.Ip_com  # >= -1e-15 (Design refuses less); _inertial floors it at INERTIA_EPS
    O = design.base
    L1, L2 = design.L1, design.L2
    solref = f"{_f(2 * timestep)} 1"
    solimp = "0.9999 0.9999 0.001 0.5 2"
    rgba = ("0.85 0.3 0.2 1", "0.2 0.5 0.85 1", "0.25 0.7 0.3 1")
    width = 0.004

    def link(name, L, rgba_i):
        return (
            f'<geom name="{name}_geom" type="capsule" fromto="0 0 0 {_f(L)} 0 0" size="{width}" '
            f'rgba="{rgba_i}"/>'
        )

    platform_geom = (
        f'<geom name="platform_geom" type="capsule" fromto="0 0 0 {_f(design.R)} 0 0" size="{1.5 * width}" '
        'rgba="0.9 0.75 0.1 1"/>'
    )
    legs = []
    for i in range(3):
        n = i + 1
        q_abs, q_rel = (qa[0], qa[1]) if i == 0 else ((qa[3], qa[4]) if i == 1 else (qa[5], qa[6]))
        inner = []
        if i == 0:
            inner.append(
                f"""        <body name="platform" pos="{_f(L2[0])} 0 0" quat="{_quat(qa[2])}">
          <!-- the platform's hinge at C, relative to link 21: its angle is phi - q11 - q21 -->
          <joint name="platform" type="hinge" axis="0 0 1" ref="{_f(qa[2])}"/>
          {_inertial(design.mp, design.rp * design.R, Izz_p)}
          {platform_geom}
          <site name="C" pos="0 0 0" size="0.006"/>
          <site name="B3" pos="{_f(design.R)} 0 0" size="0.006"/>
        </body>"""
            )
            inner.append('        <site name="A1" pos="0 0 0" size="0.005"/>')
        elif i == 1:
            inner.append('        <site name="A2" pos="0 0 0" size="0.005"/>')
            inner.append(f'        <site name="leg2_end" pos="{_f(L2[1])} 0 0" size="0.005"/>')
        else:
            inner.append('        <site name="A3" pos="0 0 0" size="0.005"/>')
            inner.append(f'        <site name="leg3_end" pos="{_f(L2[2])} 0 0" size="0.005"/>')
        legs.append(
            f"""    <body name="link1{n}" pos="{_f(O[i, 0])} {_f(O[i, 1])} 0" quat="{_quat(q_abs)}">
      <joint name="q1{n}" type="hinge" axis="0 0 1" ref="{_f(q_abs)}"/>
      {_inertial(design.m1[i], design.r1[i] * L1[i], design.I1[i])}
      {link(f"link1{n}", L1[i], rgba[i])}
      <body name="link2{n}" pos="{_f(L1[i])} 0 0" quat="{_quat(q_rel)}">
        <joint name="q2{n}" type="hinge" axis="0 0 1" ref="{_f(q_rel)}"/>
        {_inertial(design.m2[i], design.r2[i] * L2[i], design.I2[i])}
        {link(f"link2{n}", L2[i], rgba[i])}
{chr(10).join(inner)}
      </body>
    </body>"""
        )
    ctrl = (
        ""
        if torque_limit is None
        else f' ctrllimited="true" ctrlrange="{_f(-torque_limit)} {_f(torque_limit)}"'
    )
    if ctrl_table:
        ctrl += (
            f' nsample="{table_samples(int(ctrl_table))}"'
            f' delay="{_f(table_delay(timestep, int(ctrl_table)))}" interp="linear"'
        )
    motors = "\n".join(f'    <motor name="tau{n}" joint="q1{n}" gear="1"{ctrl}/>' for n in (1, 2, 3))
    sensors = "\n".join(f'    <framepos name="{s}_pos" objtype="site" objname="{s}"/>' for s in SITES)
    if ctrl_table:  # the state of each step, recorded by rollout as sensors (cheaper than its whole state)
        sensors += "".join(f'\n    <jointpos name="{j}_pos" joint="{j}"/>' for j in JOINTS)
        sensors += "".join(f'\n    <jointvel name="{j}_vel" joint="{j}"/>' for j in JOINTS)
    src = f" from {design.source}" if design.source else ""
    return f"""<mujoco model="decoupled_rrr">
  <!-- 3-RRR decoupled planar robot{src}, assembled at x = {_f(pose[0])} m, y = {_f(pose[1])} m,
       phi = {_f(pose[2])} rad. Written by decoupled_rrr.simulation.build_mjcf. SI units. -->
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="{_f(timestep)}" integrator="{integrator.value}" gravity="0 0 {-GRAVITY}" jacobian="dense"
          solver="Newton" iterations="50" tolerance="1e-12">
    <flag contact="disable"/>
  </option>
  <default>
    <geom contype="0" conaffinity="0" group="1"/>
    <joint damping="0" armature="0" frictionloss="0" limited="false"/>
  </default>
  <worldbody>
    <site name="O1" pos="{_f(O[0, 0])} {_f(O[0, 1])} 0" size="0.008" rgba="0.3 0.3 0.3 1"/>
    <site name="O2" pos="{_f(O[1, 0])} {_f(O[1, 1])} 0" size="0.008" rgba="0.3 0.3 0.3 1"/>
    <site name="O3" pos="{_f(O[2, 0])} {_f(O[2, 1])} 0" size="0.008" rgba="0.3 0.3 0.3 1"/>
{chr(10).join(legs)}
  </worldbody>
  <equality>
    <connect name="close_C" site1="leg2_end" site2="C" solref="{solref}" solimp="{solimp}"/>
    <connect name="close_B3" site1="leg3_end" site2="B3" solref="{solref}" solimp="{solimp}"/>
  </equality>
  <actuator>
{motors}
  </actuator>
  <sensor>
{sensors}
  </sensor>
</mujoco>
"""


def load_model(design: Design = PAPER_DESIGN, pose: ArrayLike | None = None, **options: Any) -> Any:
    """Compiled ``mujoco.MjModel`` of :func:`build_mjcf` (same arguments): a fresh copy of the
    model compiled once per MJCF text (the last few are kept), so changing it changes no other."""
    return copy.copy(compiled_model(build_mjcf(design, pose, **options)))


@functools.lru_cache(maxsize=256)  # a study worker's robots x plans (about 20 KB each)
def compiled_model(xml: str):
    """The ``mujoco.MjModel`` compiled from an MJCF text, cached (the same object for the same text:
    copy it before changing it, as :func:`load_model` does)."""
    return import_mujoco().MjModel.from_xml_string(xml)
