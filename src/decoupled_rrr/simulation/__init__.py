"""Validation by simulation in MuJoCo: the planned torques drive the robot through its singularities.

The paper validated its plans in ADAMS; here the same check runs in MuJoCo, an engine nobody on
this project wrote. Three pieces:

* :func:`build_mjcf` writes the MJCF of any :class:`~decoupled_rrr.design.Design`;
* :func:`simulate` drives the model with a plan's torques (feedforward, optional PD on q) and
  records q, phi, C, the loop-closure error and the torques applied: ``simulate(plan)`` takes a
  ``Plan`` or a plan folder read by ``read_plan`` (or ``design, trajectory, tau``); the
  :class:`SimulationResult` says in one line whether it ``tracked`` the plan (``outcome``);
* :func:`kkt_torques` computes the torques implied by MuJoCo's own model (mass matrix, bias
  forces, constraint Jacobian) by a KKT solve, to check :func:`~decoupled_rrr.dynamics.inverse_dynamics`;
* any robot from its file (``docs/robots.md``): :func:`build_robot_mjcf` (:mod:`.mjcf_robot`),
  :func:`robot_kkt_torques` (:mod:`.robot_kkt`) and :func:`simulate_robot` (:mod:`.robot_run`).

Modules: :mod:`.settings` (constants, option enums, the lazy MuJoCo import), :mod:`.mjcf` (the
model), :mod:`.kkt` (MuJoCo's Jacobians, the assembled state, the KKT torques), :mod:`.reference`
(torque interpolation, joint reference, PD law), :mod:`.recording` (the step loop's recorder),
:mod:`.engine` (the default run's control table and rollout), :mod:`.run` (:func:`simulate`),
:mod:`.result` (:class:`SimulationResult`, flips, the verdict),
:mod:`.folder` (a simulation folder read back as its :class:`SimulationResult`).
Plan folders are read by :mod:`decoupled_rrr.formats.plans`, ``simulation.csv`` is written by
:mod:`decoupled_rrr.formats.simulation_csv`; the commands ``export-mjcf`` and ``simulate`` are
:mod:`decoupled_rrr.cli.simulate`.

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
mp at rp R along C B3 and inertia about its own centre of mass ``Design.Ip_com`` = Ip - mp (rp R)^2
(the design's Ip is about C; a design with Ip < mp (rp R)^2 is not a rigid body and is refused).
MuJoCo requires a 3-D inertia that satisfies the triangle inequality (A + B >= C), so ``diaginertia`` is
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
  and the PD term (on the stage's state) are set at every RK4 stage (without feedback from MuJoCo's
  own control table, the loop in its ``rollout``: :mod:`.engine`, at the bare engine's pace);
  :attr:`ControlHold.STEP` holds the torque at its value at the step's midpoint and evaluates PD at
  the step start, which makes the phi error 60x larger at 2e-4 s (9e-3 rad).
* Contacts are disabled; there is no geometry mass (``inertiafromgeom="false"``): the capsules in
  the file are for viewing only.
"""

from __future__ import annotations

from ..lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(
    __name__,
    {
        ".settings": "Integrator Interpolation ControlHold DEFAULT_TIMESTEP PHI_TOLERANCE CROSSING_WINDOW "
        "JOINTS ACTUATED INERTIA_EPS import_mujoco",
        ".mjcf": "build_mjcf load_model",
        ".mjcf_robot": "build_robot_mjcf load_robot_model mujoco_index MujocoIndex",
        ".robot_kkt": "RobotKKT robot_kkt_torques robot_assembled_state robot_closure_errors",
        ".robot_run": "simulate_robot RobotSimulation",
        ".kkt": "assembled_state closure_errors KKTTorques kkt_torques",
        ".result": "SimulationResult simulation_summary",
        ".run": "simulate",
        ".folder": "read_simulation_folder simulated_plan",
        "..formats.plans": "read_plan",
        "..formats.simulation_csv": "write_simulation_csv",
    },
)
