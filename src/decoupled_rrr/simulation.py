"""Validation by simulation in MuJoCo: the planned torques drive the robot through its singularities.

The paper validated its plans in ADAMS; here the same check runs in MuJoCo, an engine nobody on
this project wrote. Three pieces:

* :func:`build_mjcf` writes the MJCF of any :class:`~decoupled_rrr.design.Design`;
* :func:`simulate` drives the model with a plan's torques (feedforward, optional PD on q) and
  records q, phi, C, the loop-closure error and the torques applied;
* :func:`kkt_torques` computes the torques implied by MuJoCo's own model (mass matrix, bias
  forces, constraint Jacobian) by a KKT solve, to check :func:`~decoupled_rrr.dynamics.inverse_dynamics`.

The model
---------
The closed chains are cut into a kinematic tree of 7 hinges, all about z0 (motion in the plane)::

    world -(q11 at O1)-> link11 -(q21 - q11 at A1)-> link21 -(phi - q21 at C)-> platform
    world -(q12 at O2)-> link12 -(q22 - q12 at A2)-> link22          (its end must be C)
    world -(q13 at O3)-> link13 -(q23 - q13 at A3)-> link23          (its end must be B3)

Every body frame has its x axis along its link (O_i A_i, A_i B_i, C B3), so the hinge values are
relative angles and MuJoCo's ``qpos`` of q11, q12, q13 are the paper's absolute actuated angles;
the platform angle is qpos[q11] + qpos[q21] + qpos[phi], unwrapped by construction. The bodies are
placed at the assembled pose given to :func:`build_mjcf` (joint angles from the package's
:func:`~decoupled_rrr.geometry.inverse_geometry`) and each hinge's ``ref`` is its angle there, so
``qpos0`` is that assembled pose. The two cuts are closed by site-based ``connect`` equality
constraints (site ``leg2_end`` on ``C``, site ``leg3_end`` on ``B3``); the z rows of those
constraints are identically zero in plane motion.

Masses and inertias (Section 3.2 conventions): link 1i has mass m1_i with its centre of mass at
r1_i L1_i along the link and axial inertia I1_i about it; link 2i likewise; the platform has mass
mp at rp R along C B3 and inertia about its own centre of mass Ip - mp (rp R)^2 (the design's Ip
is about C; a design with Ip < mp (rp R)^2 is not a rigid body and is refused). MuJoCo requires a
3-D inertia that satisfies the triangle inequality (A + B >= C), so ``diaginertia`` is
``[INERTIA_EPS, Izz, Izz]`` (a thin rod along its x axis), not ``[eps, eps, Izz]``, which MuJoCo
4.0.1 rejects; with every hinge about z the x and y entries never enter the dynamics.
Gravity is along -z0, normal to the plane: it does no work (the paper's convention).

Numerical settings
------------------
* Integrator RK4. The system has no contact, friction, passive damping or stiff actuators, which
  are what ``implicitfast`` is for; with feedforward only, the tracking error is pure integration
  error, and RK4 (4th order) keeps it orders of magnitude below the 1st-order semi-implicit
  scheme at the same step (paper's Case 2 at dt = 2e-4 s: peak phi error 1.5e-4 rad with RK4,
  0.46 rad with implicitfast, which loses the plan). Its constraint stabilisation is a critically
  damped spring with time constant 2 dt, inside RK4's stability region.
* ``DEFAULT_TIMESTEP`` = 2e-4 s. The closure error stays below 1e-6 m on the paper's motions at
  every step up to 1e-3 s (Case 2: 6.7e-8 m at 1e-3 s, 2.7e-9 m at 2e-4 s); the phi tracking
  error of Case 2 is 3.8e-3, 9.6e-4, 1.5e-4, 3.3e-5 rad at 1e-3, 5e-4, 2e-4, 1e-4 s (second order;
  we attribute it to the constraints' compliance, whose time constant is 2 dt: making them softer,
  solimp 0.99, multiplies it by ~100).
  2e-4 s leaves a factor of ~300 below :data:`PHI_TOLERANCE` (``benchmarks/bench_simulation.py``).
* Constraints: ``solref = (2 dt, 1)`` (the smallest time constant MuJoCo accepts without its
  ``refsafe`` clamp) and ``solimp = (0.9999, 0.9999, ...)``, so that only 1e-4 of the unconstrained
  violating acceleration leaks through before the stabilising spring acts.
* The torque: MuJoCo's RK4 keeps ``ctrl`` constant over a step unless a control callback sets it
  at each stage. By default (:attr:`ControlHold.STAGE`) the planned torque, interpolated in time,
  and the PD term (on the stage's state) are set at every RK4 stage; :attr:`ControlHold.STEP`
  holds the torque at its value at the step's midpoint and evaluates PD at the step start, which
  makes the phi error 60x larger at 2e-4 s (9e-3 rad).
* Contacts are disabled; there is no geometry mass (``inertiafromgeom="false"``): the capsules in
  the file are for viewing only.
"""

from __future__ import annotations

import argparse
import csv
import enum
import json
import math
import sys
import time as _time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .files.atomic import atomic_path, atomic_write_text
from .design import PAPER_DESIGN, PAPER_START_POSE, Design, load_design
from .errors import InputError
from .geometry import inverse_geometry
from .trajectory import Trajectory

__all__ = [
    "Integrator",
    "Interpolation",
    "ControlHold",
    "DEFAULT_TIMESTEP",
    "PHI_TOLERANCE",
    "CROSSING_WINDOW",
    "JOINTS",
    "ACTUATED",
    "build_mjcf",
    "load_model",
    "assembled_state",
    "closure_errors",
    "KKTTorques",
    "kkt_torques",
    "SimulationResult",
    "simulate",
    "PlanFiles",
    "read_plan",
    "write_simulation_csv",
    "simulation_summary",
    "parse_feedback",
    "add_parser",
]

DEFAULT_TIMESTEP = 2e-4
"""MuJoCo time step (s) used unless told otherwise; see the module docstring."""

INERTIA_EPS = 1e-12
"""Out-of-plane inertia entry and floor of the in-plane one (kg m^2); MuJoCo needs them > 0."""

PHI_TOLERANCE = 0.05
"""Peak |phi_sim - phi_plan| (rad, about 2.9 deg) above which a simulated motion does not track."""

CROSSING_WINDOW = 0.02
"""Largest gap (s) between a planned and a simulated flip of the platform assembly mode."""

JOINTS = ("q11", "q21", "phi", "q12", "q22", "q13", "q23")
"""Hinge names in qpos order: q11, q12, q13 absolute; the others relative to their parent link."""

ACTUATED = (0, 3, 5)
"""qpos / qvel indices of q11, q12, q13."""

_SITES = ("C", "B3", "leg2_end", "leg3_end", "A3")
_GRAVITY = 9.81


class Integrator(str, enum.Enum):
    """MuJoCo integrators offered (RK4 is the default, see the module docstring)."""

    RK4 = "RK4"
    IMPLICITFAST = "implicitfast"


class ControlHold(str, enum.Enum):
    """How the torque varies within one MuJoCo step.

    ``STAGE`` (default): the torque is evaluated at the time (and, with feedback, the state) of
    every RK4 stage through MuJoCo's control callback ``mjcb_control``, so the input is integrated
    to the integrator's order. ``STEP``: ``ctrl`` is set once per step to the planned torque at the
    step's midpoint (plain ``mj_step`` loop, no callback); the held input makes the tracking error
    second order in dt, about 60 times larger than ``STAGE`` at dt = 2e-4 s on the paper's Case 2
    (measured: 9e-3 rad against 1.5e-4 rad).
    """

    STAGE = "stage"
    STEP = "step"


class Interpolation(str, enum.Enum):
    """How the planned torque samples are interpolated in time."""

    CUBIC = "cubic"  # scipy CubicSpline (not-a-knot), C2
    LINEAR = "linear"  # no overshoot (for clipped or spiky torques)


def _mujoco():
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - the CLI reports the missing extra
        raise ImportError("MuJoCo is needed for simulation: pip install 'decoupled-rrr[sim]'") from exc
    return mujoco


# ----------------------------------------------------------------------------------------------
# MJCF
# ----------------------------------------------------------------------------------------------


def _f(v: float) -> str:
    return repr(float(v))


def _quat(theta: float) -> str:
    return f"{_f(math.cos(theta / 2))} 0 0 {_f(math.sin(theta / 2))}"


def _assembly_angles(design: Design, pose) -> np.ndarray:
    """Hinge values (7,) in :data:`JOINTS` order at ``pose`` (rad), from the inverse geometry."""
    pose = np.asarray(pose, dtype=float)
    if pose.shape != (3,) or not np.all(np.isfinite(pose)):
        raise InputError(f"pose must be 3 finite numbers [x, y, phi], got {pose.tolist()}")
    j = inverse_geometry(design, pose)
    q, q2 = j.q, j.q2
    return np.array([q[0], q2[0] - q[0], pose[2] - q2[0], q[1], q2[1] - q[1], q[2], q2[2] - q[2]])


def _platform_inertia(design: Design) -> float:
    Izz = design.Ip - design.mp * (design.rp * design.R) ** 2
    if Izz < -1e-15:
        raise InputError(
            f"the platform's inertia about C, Ip = {design.Ip:.6g} kg m^2, is below mp (rp R)^2 = "
            f"{design.mp * (design.rp * design.R) ** 2:.6g} kg m^2: no rigid body has that (its inertia about its "
            "own centre of mass would be negative)"
        )
    return Izz


def _inertial(mass: float, com: float, Izz: float) -> str:
    Izz = max(float(Izz), INERTIA_EPS)
    return (f'<inertial pos="{_f(com)} 0 0" mass="{_f(mass)}" '
            f'diaginertia="{_f(INERTIA_EPS)} {_f(Izz)} {_f(Izz)}"/>')


def build_mjcf(
    design: Design = PAPER_DESIGN,
    pose=None,
    *,
    torque_limit: float | None = None,
    timestep: float = DEFAULT_TIMESTEP,
    integrator: Integrator = Integrator.RK4,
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
    pose = PAPER_START_POSE if pose is None else pose
    qa = _assembly_angles(design, pose)
    timestep = float(timestep)
    if not (timestep > 0 and math.isfinite(timestep)):
        raise InputError(f"timestep must be a positive number of seconds, got {timestep}")
    integrator = Integrator(integrator)
    if torque_limit is not None:
        torque_limit = float(torque_limit)
        if not (torque_limit > 0 and math.isfinite(torque_limit)):
            raise InputError(f"torque limit must be a positive number (N m), got {torque_limit}")
    Izz_p = _platform_inertia(design)
    O = design.base
    L1, L2 = design.L1, design.L2
    solref = f"{_f(2 * timestep)} 1"
    solimp = "0.9999 0.9999 0.001 0.5 2"
    rgba = ("0.85 0.3 0.2 1", "0.2 0.5 0.85 1", "0.25 0.7 0.3 1")
    width = 0.004

    def link(name, L, rgba_i):
        return (f'<geom name="{name}_geom" type="capsule" fromto="0 0 0 {_f(L)} 0 0" size="{width}" '
                f'rgba="{rgba_i}"/>')

    legs = []
    for i in range(3):
        n = i + 1
        q_abs, q_rel = (qa[0], qa[1]) if i == 0 else ((qa[3], qa[4]) if i == 1 else (qa[5], qa[6]))
        inner = []
        if i == 0:
            inner.append(
                f"""        <body name="platform" pos="{_f(L2[0])} 0 0" quat="{_quat(qa[2])}">
          <joint name="phi" type="hinge" axis="0 0 1" ref="{_f(qa[2])}"/>
          {_inertial(design.mp, design.rp * design.R, Izz_p)}
          <geom name="platform_geom" type="capsule" fromto="0 0 0 {_f(design.R)} 0 0" size="{1.5 * width}" rgba="0.9 0.75 0.1 1"/>
          <site name="C" pos="0 0 0" size="0.006"/>
          <site name="B3" pos="{_f(design.R)} 0 0" size="0.006"/>
        </body>"""
            )
        elif i == 1:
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
    ctrl = "" if torque_limit is None else f' ctrllimited="true" ctrlrange="{_f(-torque_limit)} {_f(torque_limit)}"'
    motors = "\n".join(f'    <motor name="tau{n}" joint="q1{n}" gear="1"{ctrl}/>' for n in (1, 2, 3))
    sensors = "\n".join(f'    <framepos name="{s}_pos" objtype="site" objname="{s}"/>' for s in _SITES)
    src = f" from {design.source}" if design.source else ""
    return f"""<mujoco model="decoupled_rrr">
  <!-- 3-RRR decoupled planar robot{src}, assembled at x = {_f(pose[0])} m, y = {_f(pose[1])} m,
       phi = {_f(pose[2])} rad. Written by decoupled_rrr.simulation.build_mjcf. SI units. -->
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="{_f(timestep)}" integrator="{integrator.value}" gravity="0 0 {-_GRAVITY}" jacobian="dense"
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


def load_model(design: Design = PAPER_DESIGN, pose=None, **options):
    """Compiled ``mujoco.MjModel`` of :func:`build_mjcf` (same arguments)."""
    mujoco = _mujoco()
    return mujoco.MjModel.from_xml_string(build_mjcf(design, pose, **options))


# ----------------------------------------------------------------------------------------------
# Kinematics from MuJoCo's own Jacobians
# ----------------------------------------------------------------------------------------------


def _site_ids(model):
    mujoco = _mujoco()
    return {s: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, s) for s in _SITES}


def _constraint_jacobian(model, data):
    """Planar rows (4, nv) of the loop-closure Jacobian, taken from ``efc_J`` (x, y of each connect)."""
    mujoco = _mujoco()
    eq = np.nonzero(data.efc_type[: data.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)[0]
    if len(eq) != 6:
        raise RuntimeError(f"expected 6 equality rows (2 connects), MuJoCo made {len(eq)}")
    J = np.asarray(data.efc_J).reshape(-1, model.nv)[eq]
    return J.reshape(2, 3, model.nv)[:, :2].reshape(4, model.nv)


def _site_jacobians(model, data, site_id):
    mujoco = _mujoco()
    jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jp, jr, site_id)
    return jp, jr


def _site_jacobian_rates(model, data, site_id):
    mujoco = _mujoco()
    jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    mujoco.mj_jacDot(model, data, jp, jr, data.site_xpos[site_id], model.site_bodyid[site_id])
    return jp, jr


def _task_and_constraint(model, data, sites):
    """J_c (4, nv), J_c_dot (4, nv), task Jacobian J_t (3, nv) = [v_C; phid] and J_t_dot (3, nv)."""
    jp, jr, jpd, jrd = {}, {}, {}, {}
    for s in ("C", "B3", "leg2_end", "leg3_end"):
        jp[s], jr[s] = _site_jacobians(model, data, sites[s])
        jpd[s], jrd[s] = _site_jacobian_rates(model, data, sites[s])
    Jc = np.vstack([(jp["leg2_end"] - jp["C"])[:2], (jp["leg3_end"] - jp["B3"])[:2]])
    Jcd = np.vstack([(jpd["leg2_end"] - jpd["C"])[:2], (jpd["leg3_end"] - jpd["B3"])[:2]])
    Jt = np.vstack([jp["C"][:2], jr["C"][2:3]])
    Jtd = np.vstack([jpd["C"][:2], jrd["C"][2:3]])
    return Jc, Jcd, Jt, Jtd


def assembled_state(model, data, design: Design, x, xd):
    """Set ``data`` to the assembled state at pose ``x`` with platform twist ``xd``.

    Joint angles come from the inverse geometry; joint RATES from MuJoCo's Jacobians alone:
    ``[J_c; J_t] v = [0; t]`` with J_c the loop-closure Jacobian and J_t the Jacobian of
    [v_C, phid]. Calls ``mj_forward``. Returns ``(qpos, qvel)``, each shape (7,).
    """
    mujoco = _mujoco()
    data.qpos[:] = _assembly_angles(design, x)
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    sites = _site_ids(model)
    Jc, _, Jt, _ = _task_and_constraint(model, data, sites)
    K = np.vstack([Jc, Jt])
    v = np.linalg.solve(K, np.concatenate([np.zeros(4), np.asarray(xd, dtype=float)]))
    data.qvel[:] = v
    mujoco.mj_forward(model, data)
    return data.qpos.copy(), data.qvel.copy()


def closure_errors(model, data) -> np.ndarray:
    """Distances (m) between the two pairs of connect sites, shape (2,): |leg2_end - C|, |leg3_end - B3|."""
    s = _site_ids(model)
    xp = data.site_xpos
    return np.array([np.linalg.norm(xp[s["leg2_end"]] - xp[s["C"]]), np.linalg.norm(xp[s["leg3_end"]] - xp[s["B3"]])])


@dataclass(frozen=True)
class KKTTorques:
    """Result of :func:`kkt_torques`.

    Attributes
    ----------
    tau : ndarray, shape (3,)
        Actuator torques on q11, q12, q13 (N m).
    qacc : ndarray, shape (7,)
        Joint accelerations in :data:`JOINTS` order (rad/s^2).
    qvel : ndarray, shape (7,)
        Joint rates (rad/s).
    force : ndarray, shape (4,)
        Cut forces (N): on site ``leg2_end`` (x, y), then on ``leg3_end`` (x, y), world frame.
    residual : float
        Inf-norm of the KKT system's residual.
    """

    tau: np.ndarray
    qacc: np.ndarray
    qvel: np.ndarray
    force: np.ndarray
    residual: float


def kkt_torques(model, data, design: Design, x, xd, xdd) -> KKTTorques:
    """Torques implied by MuJoCo's own model at a regular state, by one KKT solve.

    With M = ``mj_fullM`` (7 x 7), c = ``qfrc_bias`` (Coriolis, centrifugal; gravity is normal to
    the plane and gives none), J_c the 4 planar rows of the connect constraints' ``efc_J``, S the
    selection of q11, q12, q13, and J_t the Jacobian of [v_C, phid]::

        [ M    -S^T  -J_c^T ] [ a   ]   [ -c                 ]
        [ J_c   0     0     ] [ tau ] = [ -Jdot_c v          ]
        [ J_t   0     0     ] [ f   ]   [ td - Jdot_t v      ]

    The first block row is Lagrange's equations with multipliers f; the others fix the joint
    accelerations a from the platform acceleration td = xdd. Joint rates v come from
    :func:`assembled_state` (MuJoCo's Jacobians), the drifts Jdot v from ``mj_jacDot``. Only the
    joint angles come from the package (its inverse geometry). Singular where det A = 0 (Type 2).

    Parameters
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
        A model from :func:`build_mjcf` (any assembly pose) and a data to work in (overwritten).
    design : Design
        The design the model was built from (for the joint angles at ``x``).
    x, xd, xdd : array_like, shape (3,)
        Pose, twist and its derivative.
    """
    mujoco = _mujoco()
    assembled_state(model, data, design, x, xd)
    sites = _site_ids(model)
    nv = model.nv
    Jc_efc = _constraint_jacobian(model, data)
    Jc, Jcd, Jt, Jtd = _task_and_constraint(model, data, sites)
    if not np.allclose(Jc_efc, Jc, rtol=0, atol=1e-12):
        raise RuntimeError("MuJoCo's efc_J differs from the site Jacobians of the connect constraints")
    M = np.zeros((nv, nv))
    mujoco.mj_fullM(model, data, M)
    c = data.qfrc_bias.copy()
    v = data.qvel.copy()
    S = np.zeros((3, nv))
    S[np.arange(3), ACTUATED] = 1.0
    n = nv + 3 + 4
    K = np.zeros((n, n))
    K[:nv, :nv] = M
    K[:nv, nv:nv + 3] = -S.T
    K[:nv, nv + 3:] = -Jc_efc.T
    K[nv:nv + 4, :nv] = Jc_efc
    K[nv + 4:, :nv] = Jt
    rhs = np.concatenate([-c, -Jcd @ v, np.asarray(xdd, dtype=float) - Jtd @ v])
    z = np.linalg.solve(K, rhs)
    res = float(np.max(np.abs(K @ z - rhs)))
    return KKTTorques(tau=z[nv:nv + 3], qacc=z[:nv], qvel=v, force=z[nv + 3:], residual=res)


# ----------------------------------------------------------------------------------------------
# Simulation
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SimulationResult:
    """A simulated motion, sampled at every MuJoCo step. Time is the leading axis.

    Attributes
    ----------
    time : ndarray, shape (N,)
        s.
    q : ndarray, shape (N, 3)
        Actuated angles q11, q12, q13 (rad, continuous).
    phi : ndarray, shape (N,)
        Platform angle (rad, unwrapped).
    C : ndarray, shape (N, 2)
        Point C (m), the platform's site.
    closure_error : ndarray, shape (N,)
        Larger of the two connect-site distances (m).
    tau_applied : ndarray, shape (N, 3)
        Torque held over [t, t + dt) (N m), after the limit.
    phi_error : ndarray, shape (N,)
        phi - phi_plan (rad).
    sigma : ndarray, shape (N,)
        Platform assembly mode sign cross(C B3, A3 B3) of the simulated robot (+1, -1, 0).
    peak_phi_error : float
        max |phi_error| (rad).
    peak_closure_error : float
        max closure_error (m).
    crossings_made : bool
        Every planned flip of the platform assembly mode happened in the simulation, within
        :data:`CROSSING_WINDOW` of its planned instant and in the same direction, no other flip
        happened, and |phi_error| stayed below ``phi_tolerance`` (default :data:`PHI_TOLERANCE`)
        throughout.
    details : dict
        Everything else measured (JSON-ready): q and C errors, flip instants, saturation,
        settings, wall time, a one-line ``outcome``.
    """

    time: np.ndarray
    q: np.ndarray
    phi: np.ndarray
    C: np.ndarray
    closure_error: np.ndarray
    tau_applied: np.ndarray
    phi_error: np.ndarray
    sigma: np.ndarray
    peak_phi_error: float
    peak_closure_error: float
    crossings_made: bool
    details: dict = field(default_factory=dict)


def _flips(time, value):
    """Zero crossings of ``value`` (exact zeros skipped): list of (t, sign after), t interpolated linearly."""
    value = np.asarray(value, dtype=float)
    nz = np.nonzero(value != 0)[0]
    if len(nz) < 2:
        return []
    v = value[nz]
    k = np.nonzero(np.sign(v[1:]) != np.sign(v[:-1]))[0]
    out = []
    for i in k:
        a, b = nz[i], nz[i + 1]
        w = v[i] / (v[i] - v[i + 1])
        out.append((float(time[a] + w * (time[b] - time[a])), int(np.sign(v[i + 1]))))
    return out


def _platform_cross(C, B3, A3):
    """cross(C B3, A3 B3) for arrays of points (..., 2): its sign is the platform assembly mode."""
    e, u3 = B3 - C, B3 - A3
    return e[..., 0] * u3[..., 1] - e[..., 1] * u3[..., 0]


# power coefficients (rows: s^0..s^5) of the quintic Hermite basis on s in [0, 1], for the data
# [y0, h y0', h^2 y0'', y1, h y1', h^2 y1'']
_QUINTIC = np.array([
    [1, 0, 0, 0, 0, 0],
    [0, 1, 0, 0, 0, 0],
    [0, 0, 0.5, 0, 0, 0],
    [-10, -6, -1.5, 10, -4, 0.5],
    [15, 8, 1.5, -15, 7, -1],
    [-6, -3, -0.5, 6, -3, 0.5],
])


class _Hermite:
    """C2 piecewise quintic through values, first and second derivatives (each shape (N, k)).

    ``f(t, nu)`` is the nu-th derivative at times t, shape t.shape + (k,); t is clipped to the
    knots. (scipy's ``BPoly.from_derivatives`` gives the same curve but builds it in a Python loop
    over the intervals, 0.15 s for 1500 samples.)
    """

    def __init__(self, time, y, yd, ydd):
        self.t = np.asarray(time, dtype=float)
        h = np.diff(self.t)[:, None]
        y, yd, ydd = (np.asarray(v, dtype=float) for v in (y, yd, ydd))
        data = np.stack([y[:-1], h * yd[:-1], h * h * ydd[:-1], y[1:], h * yd[1:], h * h * ydd[1:]], axis=1)
        self.c = np.einsum("pj,njk->npk", _QUINTIC, data)  # (N-1, 6, k)
        self.h = h[:, 0]

    def __call__(self, t, nu: int = 0):
        t = np.clip(np.asarray(t, dtype=float), self.t[0], self.t[-1])
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.h) - 1)
        h = self.h[k]
        s = (t - self.t[k]) / h
        c = self.c[k]
        out = np.zeros(c.shape[:1] + c.shape[2:])
        for p in range(5, nu - 1, -1):  # Horner on the nu-th derivative
            f = math.factorial(p) / math.factorial(p - nu)
            out = out * s[..., None] + f * c[:, p]
        return out / (h[..., None] ** nu)


def _hermite(time, y, yd, ydd):
    return _Hermite(time, y, yd, ydd)


def _parse_feedback(feedback):
    if feedback is None:
        return None
    try:
        kp, kd = (float(v) for v in feedback)
    except (TypeError, ValueError):
        raise InputError(f"feedback must be a pair (kp, kd) of numbers, got {feedback!r}") from None
    if not (math.isfinite(kp) and math.isfinite(kd)) or kp < 0 or kd < 0:
        raise InputError(f"feedback gains must be finite and >= 0, got kp={kp}, kd={kd}")
    return kp, kd


_BAD = ("mjWARN_BADQPOS", "mjWARN_BADQVEL", "mjWARN_BADQACC", "mjWARN_BADCTRL")


def _warning_counter(data):
    """A function counting MuJoCo's warnings of a NaN/huge position, velocity, acceleration or
    control (after which MuJoCo resets the data or zeroes the control)."""
    mujoco = _mujoco()
    stats = [data.warning[int(getattr(mujoco.mjtWarning, w))] for w in _BAD]
    return lambda: stats[0].number + stats[1].number + stats[2].number + stats[3].number


def _progress_bar(progress, n):
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=n, desc="simulate", unit="step", unit_scale=True, leave=False)


def _record(model, data, n, progress, before_step=None):
    """Run n mj_steps, recording the state before each one and the final state.

    ``before_step(k)`` (optional) sets the controls of step k. Stops early when MuJoCo warns of a
    diverging state or control; the rows not reached stay NaN. Returns ``(qpos, qvel, sens, wall,
    diverged_at)``; sensors are evaluated at the start of each step (state k).
    """
    mujoco = _mujoco()
    qpos = np.full((n + 1, model.nq), np.nan)
    qvel = np.full((n + 1, model.nv), np.nan)
    sens = np.full((n + 1, model.nsensordata), np.nan)
    bar = _progress_bar(progress, n)
    warnings = _warning_counter(data)
    warn0 = warnings()
    diverged_at = None
    step = mujoco.mj_step
    wall0 = _time.perf_counter()
    for k in range(n):
        qpos[k] = data.qpos
        qvel[k] = data.qvel
        if before_step is not None:
            before_step(k)
        step(model, data)
        sens[k] = data.sensordata
        if bar is not None and (k + 1) % 1000 == 0:
            bar.update(1000)
        if warnings() > warn0:
            diverged_at = k
            break
    wall = _time.perf_counter() - wall0
    if diverged_at is None:
        qpos[n] = data.qpos
        qvel[n] = data.qvel
        mujoco.mj_forward(model, data)
        sens[n] = data.sensordata
    if bar is not None:
        bar.update(n - bar.n)
        bar.close()
    return qpos, qvel, sens, wall, diverged_at


def _feedback(table, qr, qdr, fb, qpos, qvel):
    """Feedforward plus PD on the actuated joints (no clipping); rows of table, qr, qdr, qpos, qvel."""
    if fb is None:
        return table
    kp, kd = fb
    act = np.array(ACTUATED)
    return table + kp * (qr - qpos[..., act]) + kd * (qdr - qvel[..., act])


def _run_step(model, data, tau_of, ref, fb, lim, time, dt, progress):
    """mj_step loop with ctrl held over each step at the planned torque of its midpoint."""
    n = len(time) - 1
    tau_ff = tau_of(time + 0.5 * dt)
    qr, qdr = ref(time), ref(time, 1)
    ctrl = data.ctrl

    def before_step(k):
        ctrl[:] = np.clip(_feedback(tau_ff[k], qr[k], qdr[k], fb, data.qpos, data.qvel), -lim, lim)

    qpos, qvel, sens, wall, diverged_at = _record(model, data, n, progress, before_step)
    applied = np.clip(_feedback(tau_ff, qr, qdr, fb, qpos, qvel), -lim, lim)
    applied[np.isnan(qpos[:, 0])] = np.nan
    return qpos, qvel, sens, applied, wall, diverged_at


def _run_stage(model, data, tau_of, ref, fb, lim, time, dt, progress):
    """mj_step loop with the torque set at every RK4 stage by MuJoCo's control callback.

    The stage times of RK4 are t, t + dt/2, t + dt/2, t + dt, so the feedforward (and the
    feedback reference) is tabulated on the half-step grid and the callback only looks it up.
    """
    mujoco = _mujoco()
    n = len(time) - 1
    t0 = float(time[0])
    h = 0.5 * dt
    th = t0 + h * np.arange(2 * n + 2)
    table = tau_of(th)
    qr, qdr = (ref(th), ref(th, 1)) if fb is not None else (None, None)
    last = len(th) - 1

    if fb is None:  # the callback runs at every RK4 stage: keep it a table look-up
        clipped = np.clip(table, -lim, lim)

        def control(m, d):
            d.ctrl[:] = clipped[min(int((d.time - t0) / h + 0.5), last)]
    else:

        def control(m, d):
            j = min(int((d.time - t0) / h + 0.5), last)
            d.ctrl[:] = np.clip(_feedback(table[j], qr[j], qdr[j], fb, d.qpos, d.qvel), -lim, lim)

    previous = mujoco.get_mjcb_control()
    mujoco.set_mjcb_control(control)
    try:
        qpos, qvel, sens, wall, diverged_at = _record(model, data, n, progress)
    finally:
        mujoco.set_mjcb_control(previous)
    # torque at the step instants t_k (the first RK4 stage), recomputed from the recorded states
    j = np.arange(0, 2 * n + 1, 2)
    applied = np.clip(_feedback(table[j], None if fb is None else qr[j], None if fb is None else qdr[j],
                                fb, qpos, qvel), -lim, lim)
    return qpos, qvel, sens, applied, wall, diverged_at


def simulate(
    design: Design,
    trajectory: Trajectory,
    tau,
    *,
    feedback=None,
    torque_limit: float | None = None,
    dt: float | None = None,
    progress: bool = False,
    q_ref=None,
    qd_ref=None,
    qdd_ref=None,
    integrator: Integrator = Integrator.RK4,
    interpolation: Interpolation = Interpolation.CUBIC,
    hold: ControlHold = ControlHold.STAGE,
    phi_tolerance: float = PHI_TOLERANCE,
    crossing_window: float = CROSSING_WINDOW,
) -> SimulationResult:
    """Drive the MuJoCo model with a plan's torques and record what it does.

    Parameters
    ----------
    design : Design
    trajectory : Trajectory
        The planned platform motion (its first sample is the start state).
    tau : array_like, shape (N, 3)
        Planned torques at the trajectory's samples (N m), e.g. ``inverse_dynamics(...).tau``.
        Infinite samples (Case 1 at a singular instant) need a ``torque_limit``.
    feedback : (kp, kd), optional
        PD on q added to the feedforward: tau + kp (q_ref - q) + kd (qd_ref - qd), in N m/rad and
        N m s/rad, the same for the three actuators.
    torque_limit : float, optional
        |tau_i| <= torque_limit (N m) for the applied torque (planned samples are clipped before
        interpolation, the applied torque after the feedback), also written as the motors'
        ``ctrlrange``.
    dt : float, optional
        MuJoCo step (s); default :data:`DEFAULT_TIMESTEP`.
    progress : bool
        Show a tqdm progress bar.
    q_ref, qd_ref, qdd_ref : array_like, shape (N, 3), optional
        The plan's actuated motion (``inverse_dynamics(...).q, .qd, .qdd``), the reference of the
        feedback; computed from the trajectory with the package's kinematics when not given.
    integrator, interpolation, hold
        See :class:`Integrator`, :class:`Interpolation`, :class:`ControlHold`. ``ControlHold.STAGE``
        installs a MuJoCo control callback for the duration of the call (restored afterwards): it
        is process-wide, so do not run two simulations at once in threads of one process.
    phi_tolerance, crossing_window : float
        Thresholds of ``crossings_made`` (rad, s).

    Returns
    -------
    SimulationResult
        Sampled at every step t_k = t_0 + k dt up to the trajectory's last instant.
    """
    mujoco = _mujoco()
    from scipy.interpolate import CubicSpline

    fb = _parse_feedback(feedback)
    dt = DEFAULT_TIMESTEP if dt is None else float(dt)
    if not (dt > 0 and math.isfinite(dt)):
        raise InputError(f"time step must be a positive number of seconds, got {dt}")
    tr = trajectory
    if len(tr) < 2:
        raise InputError("the trajectory needs at least 2 samples")
    tau = np.asarray(tau, dtype=float)
    if tau.shape != (len(tr), 3):
        raise InputError(f"tau has shape {tau.shape}, expected ({len(tr)}, 3) like the trajectory")
    if np.any(np.isnan(tau)):
        raise InputError(f"planned torque is NaN at sample {int(np.argwhere(np.isnan(tau))[0, 0])}")
    if torque_limit is not None:
        torque_limit = float(torque_limit)
        if not (torque_limit > 0 and math.isfinite(torque_limit)):
            raise InputError(f"torque limit must be a positive number (N m), got {torque_limit}")
        tau = np.clip(tau, -torque_limit, torque_limit)
    elif not np.all(np.isfinite(tau)):
        k = int(np.argwhere(~np.isfinite(tau))[0, 0])
        raise InputError(
            f"planned torque is infinite at sample {k} (t = {tr.time[k]:.6g} s), where the motion meets a singularity "
            "it cannot cross; give a torque limit to simulate it anyway"
        )
    interpolation = Interpolation(interpolation)
    hold = ControlHold(hold)

    # reference motion of the actuated joints (continuous angles)
    if q_ref is None or qd_ref is None or qdd_ref is None:
        from .kinematics import joint_motion

        jm = joint_motion(design, tr.x, tr.xd, tr.xdd)
        q_ref, qd_ref, qdd_ref = jm.q, jm.qd, jm.qdd
    q_ref = np.unwrap(np.asarray(q_ref, dtype=float), axis=0)
    qd_ref, qdd_ref = np.asarray(qd_ref, dtype=float), np.asarray(qdd_ref, dtype=float)

    t0, t1 = float(tr.time[0]), float(tr.time[-1])
    n = int(math.floor((t1 - t0) / dt + 1e-9))
    time = t0 + dt * np.arange(n + 1)
    if interpolation is Interpolation.CUBIC:
        spline = CubicSpline(tr.time, tau, axis=0)
    else:
        def spline(t):
            return np.stack([np.interp(t, tr.time, tau[:, i]) for i in range(3)], axis=-1)

    def tau_of(t):
        return spline(np.clip(t, t0, t1))

    ref = _hermite(tr.time, q_ref, qd_ref, qdd_ref)
    qr = ref(time)
    phi_plan = _hermite(tr.time, tr.x[:, 2:], tr.xd[:, 2:], tr.xdd[:, 2:])(time)[:, 0]
    C_plan = _hermite(tr.time, tr.x[:, :2], tr.xd[:, :2], tr.xdd[:, :2])(time)

    model = load_model(design, tr.x[0], torque_limit=torque_limit, timestep=dt, integrator=integrator)
    data = mujoco.MjData(model)
    assembled_state(model, data, design, tr.x[0], tr.xd[0])
    data.time = t0
    lim = np.inf if torque_limit is None else torque_limit
    run = _run_stage if hold is ControlHold.STAGE else _run_step
    out = run(model, data, tau_of, ref, fb, lim, time, dt, progress)
    qpos, qvel, sens, applied, wall, diverged_at = out
    if diverged_at is not None:
        # MuJoCo reset its data during step `diverged_at`: keep the states before that step
        n = max(diverged_at - 1, 0)
        time, qr, phi_plan, C_plan = (a[: n + 1] for a in (time, qr, phi_plan, C_plan))
        qpos, qvel, sens, applied = (a[: n + 1] for a in (qpos, qvel, sens, applied))

    act = np.array(ACTUATED)
    P = {s: sens[:, 3 * i: 3 * i + 2] for i, s in enumerate(_SITES)}
    closure = np.maximum(np.linalg.norm(P["leg2_end"] - P["C"], axis=1), np.linalg.norm(P["leg3_end"] - P["B3"], axis=1))
    cross_sim = _platform_cross(P["C"], P["B3"], P["A3"])
    sigma = np.sign(cross_sim)
    q = qpos[:, act]
    phi = qpos[:, 0] + qpos[:, 1] + qpos[:, 2]
    C = P["C"]
    phi_err = phi - phi_plan
    q_err = q - qr
    C_err = np.linalg.norm(C - C_plan, axis=1)

    # planned flips of the platform mode, from the planned samples
    jp = inverse_geometry(design, tr.x)
    planned = _flips(tr.time, _platform_cross(jp.B[:, 0], jp.B[:, 2], jp.A[:, 2]))
    simulated = _flips(time, cross_sim)
    peak_phi = float(np.max(np.abs(phi_err)))
    peak_closure = float(np.max(closure))
    matched = len(planned) == len(simulated) and all(
        abs(tp - ts) <= crossing_window and dp == ds for (tp, dp), (ts, ds) in zip(planned, simulated)
    )
    completed = diverged_at is None
    made = bool(matched and completed and peak_phi < phi_tolerance)
    saturated = float(np.mean(np.any(np.abs(applied) >= lim * (1 - 1e-12), axis=1))) if torque_limit else 0.0
    lost = np.nonzero(np.abs(phi_err) >= phi_tolerance)[0]
    t_lost = float(time[lost[0]]) if len(lost) else None
    if made:
        outcome = (f"tracked: {len(simulated)} crossing(s) made, peak phi error {peak_phi:.3g} rad, "
                   f"peak closure error {peak_closure:.3g} m")
    else:
        parts = []
        if not completed:
            parts.append(f"MuJoCo stopped on a NaN or huge state or control (its warning) after t = {time[-1]:.4g} s")
        if t_lost is not None:
            parts.append(f"phi error exceeded {phi_tolerance:g} rad at t = {t_lost:.4g} s")
        parts.append(f"{len(simulated)} platform-mode flip(s) vs {len(planned)} planned")
        parts.append(f"final phi {phi[-1]:.4g} rad vs planned {phi_plan[-1]:.4g} rad")
        outcome = "not tracked: " + "; ".join(parts)
    details = {
        "outcome": outcome,
        "completed": completed,
        "timestep": dt,
        "integrator": Integrator(integrator).value,
        "interpolation": interpolation.value,
        "hold": hold.value,
        "steps": int(n),
        "wall_seconds": wall,
        "sim_seconds_per_wall_second": float((time[-1] - time[0]) / wall) if wall > 0 else None,
        "feedback": None if fb is None else {"kp": fb[0], "kd": fb[1]},
        "torque_limit": torque_limit,
        "saturated_fraction": saturated,
        "peak_q_error": np.max(np.abs(q_err), axis=0).tolist(),
        "peak_C_error": float(np.max(C_err)),
        "rms_phi_error": float(np.sqrt(np.mean(phi_err**2))),
        "final_phi": float(phi[-1]),
        "final_phi_planned": float(phi_plan[-1]),
        "final_phi_error": float(phi_err[-1]),
        "phi_tolerance": phi_tolerance,
        "crossing_window": crossing_window,
        "time_phi_error_exceeded": t_lost,
        "planned_flips": [[t, s] for t, s in planned],
        "simulated_flips": [[t, s] for t, s in simulated],
        "peak_tau_applied": np.max(np.abs(applied), axis=0).tolist(),
    }
    return SimulationResult(
        time=time, q=q, phi=phi, C=C, closure_error=closure, tau_applied=applied, phi_error=phi_err, sigma=sigma,
        peak_phi_error=peak_phi, peak_closure_error=peak_closure, crossings_made=made, details=details,
    )


# ----------------------------------------------------------------------------------------------
# Plan files and the command line
# ----------------------------------------------------------------------------------------------

_JOINT = ("q1", "q2", "q3", "qd1", "qd2", "qd3", "qdd1", "qdd2", "qdd3")


@dataclass(frozen=True)
class PlanFiles:
    """A plan read back from its folder (``trajectory.csv`` and ``summary.json``).

    Attributes
    ----------
    trajectory : Trajectory
    tau : ndarray, shape (N, 3)
        Planned torques (N m; ``inf`` where the plan meets a singularity it cannot cross).
    q, qd, qdd : ndarray, shape (N, 3) or None
        Planned actuated motion, when the file has it.
    summary : dict
        ``summary.json``.
    folder : Path
    """

    trajectory: Trajectory
    tau: np.ndarray
    q: np.ndarray | None
    qd: np.ndarray | None
    qdd: np.ndarray | None
    summary: dict
    folder: Path


def read_plan(folder) -> PlanFiles:
    """Read ``folder/trajectory.csv`` (columns by header name) and ``folder/summary.json``.

    Required columns: t, x, y, phi, xd, yd, phid, xdd, ydd, phidd, tau1..tau3; optional xddd,
    yddd, phiddd and q1..q3, qd1..qd3, qdd1..qdd3; other columns are ignored. Raises
    :class:`InputError` naming the file, the column or the line (``plan_io`` does the reading).
    """
    from .files.plans import read_summary, read_trajectory_csv

    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"plan folder {folder} does not exist (or is not a folder)")
    for name in ("trajectory.csv", "summary.json"):
        if not (folder / name).is_file():
            raise InputError(f"plan folder {folder} has no {name}")
    traj, _, c = read_trajectory_csv(folder / "trajectory.csv", extra=("tau1", "tau2", "tau3"), optional=_JOINT)
    if len(traj) < 2:
        raise InputError(f"{folder / 'trajectory.csv'} needs at least 2 samples, has {len(traj)}")
    summary = read_summary(folder)
    if not isinstance(summary, dict):
        raise InputError(f"{folder / 'summary.json'} must hold a JSON object")

    def stack(*names):
        return np.stack([c[n] for n in names], axis=-1) if all(n in c for n in names) else None

    return PlanFiles(traj, stack("tau1", "tau2", "tau3"), stack("q1", "q2", "q3"), stack("qd1", "qd2", "qd3"),
                     stack("qdd1", "qdd2", "qdd3"), summary, folder)


def write_simulation_csv(path, result: SimulationResult) -> None:
    """Write a simulation's samples as CSV (atomically): one row per MuJoCo step."""
    header = ["t", "x", "y", "phi", "phi_error", "q1", "q2", "q3", "closure_error", "sigma", "tau1", "tau2", "tau3"]
    table = np.column_stack([result.time, result.C, result.phi, result.phi_error, result.q, result.closure_error,
                             result.sigma, result.tau_applied])
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            w.writerows([repr(v) for v in row] for row in table.tolist())


def _numbers(text: str, n: int, what: str):
    parts = [p.strip() for p in str(text).split(",")]
    if len(parts) != n:
        raise InputError(f"{what} must be {n} comma-separated numbers, got {text!r}")
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise InputError(f"{what} must be {n} comma-separated numbers, got {text!r}") from None
    if not all(math.isfinite(v) for v in vals):
        raise InputError(f"{what} must be finite, got {text!r}")
    return vals


def parse_feedback(text: str):
    """``"KP,KD"`` -> (kp, kd), both finite and >= 0; raises :class:`InputError` otherwise."""
    kp, kd = _numbers(text, 2, "--feedback KP,KD")
    if kp < 0 or kd < 0:
        raise InputError(f"--feedback gains must be >= 0, got {text!r}")
    return kp, kd


def _design_for(args, folder: Path | None = None):
    if args.design:
        return load_design(args.design)
    if folder is not None and (folder / "design.toml").is_file():
        return load_design(folder / "design.toml")
    return PAPER_DESIGN


def run_export(args) -> int:
    """``decoupled-rrr export-mjcf``."""
    design = _design_for(args)
    pose = None if args.pose is None else _numbers(args.pose, 3, "--pose X,Y,PHI")
    text = build_mjcf(design, pose, torque_limit=args.torque_limit, timestep=args.timestep)
    mujoco = _mujoco()
    try:
        mujoco.MjModel.from_xml_string(text)  # refuse to write a model MuJoCo cannot load
    except ValueError as exc:
        raise InputError(f"MuJoCo cannot compile the model of this design: {exc}") from None
    atomic_write_text(args.output, text)
    print(f"wrote {args.output}")
    return 0


def simulation_summary(result: SimulationResult, plan_summary: dict | None = None) -> dict:
    """The ``"simulation"`` entry of a plan's summary.json (JSON-ready)."""
    d = result.details
    out = {
        "peak_phi_error": result.peak_phi_error,
        "peak_closure_error": result.peak_closure_error,
        "crossings_made": result.crossings_made,
        "feedback": d["feedback"],
        "torque_limit": d["torque_limit"],
        "outcome": d["outcome"],
        "completed": d["completed"],
        "final_phi_error": d["final_phi_error"],
        "rms_phi_error": d["rms_phi_error"],
        "peak_q_error": d["peak_q_error"],
        "peak_C_error": d["peak_C_error"],
        "planned_flips": d["planned_flips"],
        "simulated_flips": d["simulated_flips"],
        "saturated_fraction": d["saturated_fraction"],
        "phi_tolerance": d["phi_tolerance"],
        "crossing_window": d["crossing_window"],
        "timestep": d["timestep"],
        "integrator": d["integrator"],
        "hold": d["hold"],
        "interpolation": d["interpolation"],
        "steps": d["steps"],
        "wall_seconds": d["wall_seconds"],
    }
    if plan_summary and "singular_times" in plan_summary:
        out["plan_singular_times"] = plan_summary["singular_times"]
    return out


def _json_safe(obj):
    """Non-finite floats -> None (JSON has no inf/NaN), numpy scalars -> Python numbers."""
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def run_simulate(args) -> int:
    """``decoupled-rrr simulate``."""
    fb = None if args.feedback is None else parse_feedback(args.feedback)
    folder = Path(args.plan)
    plan = read_plan(folder)
    design = _design_for(args, folder)
    progress = sys.stderr.isatty() if args.progress is None else args.progress
    result = simulate(design, plan.trajectory, plan.tau, feedback=fb, torque_limit=args.torque_limit, dt=args.dt,
                      progress=progress, q_ref=plan.q, qd_ref=plan.qd, qdd_ref=plan.qdd, hold=args.hold)
    write_simulation_csv(folder / "simulation.csv", result)
    summary = dict(plan.summary)
    summary["simulation"] = simulation_summary(result, plan.summary)
    summary["simulation"]["design"] = design.source or "paper (Section 3.2)"
    atomic_write_text(folder / "summary.json", json.dumps(_json_safe(summary), indent=2, allow_nan=False) + "\n")
    print(result.details["outcome"])
    print(f"wrote {folder / 'simulation.csv'} and the 'simulation' entry of {folder / 'summary.json'}")
    return 0


def add_parser(subparsers) -> None:
    """Register ``export-mjcf`` and ``simulate`` on the CLI's sub-parsers."""
    p = subparsers.add_parser(
        "export-mjcf", help="write the MuJoCo model (MJCF) of a design",
        description="Write the MJCF of a design, assembled at a pose, for use in MuJoCo.",
    )
    p.add_argument("--design", metavar="FILE", help="design TOML (default: the paper's robot)")
    p.add_argument("--output", "-o", metavar="FILE", required=True, help="MJCF file to write")
    p.add_argument("--pose", metavar="X,Y,PHI",
                   help="assembly pose in m, m, rad, e.g. --pose=-0.1,0.45,1.5708 (default: the paper's start pose)")
    p.add_argument("--torque-limit", type=float, metavar="N", help="actuator limit |tau| <= N (N m)")
    p.add_argument("--timestep", type=float, default=DEFAULT_TIMESTEP, metavar="S",
                   help=f"MuJoCo time step in s (default {DEFAULT_TIMESTEP})")
    p.set_defaults(func=run_export)

    s = subparsers.add_parser(
        "simulate", help="drive the MuJoCo model with a plan's torques",
        description="Simulate a plan (folder written by `decoupled-rrr plan`) in MuJoCo: writes DIR/simulation.csv "
        "and adds a 'simulation' entry to DIR/summary.json.",
    )
    s.add_argument("--plan", metavar="DIR", required=True, help="plan folder with trajectory.csv and summary.json")
    s.add_argument("--feedback", metavar="KP,KD", help="PD on q added to the feedforward (N m/rad, N m s/rad)")
    s.add_argument("--torque-limit", type=float, metavar="N", help="clip the applied torques at |tau| <= N (N m)")
    s.add_argument("--design", metavar="FILE", help="design TOML (default: DIR/design.toml, else the paper's robot)")
    s.add_argument("--dt", type=float, metavar="S", help=f"MuJoCo time step in s (default {DEFAULT_TIMESTEP})")
    s.add_argument("--hold", choices=[h.value for h in ControlHold], default=ControlHold.STAGE.value,
                   help="torque within a step: evaluated at every RK4 stage (default) or held at its midpoint value")
    s.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar (default: when stderr is a terminal)")
    s.set_defaults(func=run_simulate)
