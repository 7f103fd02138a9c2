"""``decoupled-rrr export-urdf``, ``export-trajectory`` and ``export-controller``: a robot as URDF with
its loop closures' sidecar (:mod:`decoupled_rrr.formats.urdf`), a plan as a ROS 2 ``JointTrajectory``
(:mod:`decoupled_rrr.formats.ros2`), and a plan as the C crossing controller's plan file
(:func:`decoupled_rrr.simulation.c_controller.export_plan`)."""

from __future__ import annotations

from .common import (
    OUTPUT_HELP,
    STDOUT_HELP,
    add_robot_option,
    command_parser,
    design_from,
    output_path,
    read_plan_folder,
    robot_from,
    write_output,
)

__all__ = ["add_parser", "run_export_urdf", "run_export_trajectory", "run_export_controller", "FORMATS"]

FORMATS = ("ros2",)
"""The trajectory formats of ``export-trajectory --format``."""


def add_parser(subparsers) -> None:
    """Register ``export-urdf`` and ``export-trajectory`` on the CLI's sub-parsers."""
    p = command_parser(
        subparsers,
        "export-urdf",
        description="Write a robot's spanning tree as URDF (links with their mass, centre of mass and "
        "inertia; revolute joints about z as 'continuous', prismatic ones along their axis; the file's "
        "effort and speed limits and friction; a ros_control transmission per actuated joint) and its loop "
        "closures beside it in FILE.closures.yaml, in the form of Gepetto's toolbox-parallel-robots "
        "(closed_loop frame pairs, type 3D, name_mot, and the robot's in-plane gravity). Pinocchio loads "
        "both (docs/robots.md, Exporting). Without --robot: the paper's robot (--design FILE for other "
        "numbers).",
        examples="decoupled-rrr export-urdf --robot examples/robots/scherbot.toml --output scherbot.urdf\n"
        "decoupled-rrr export-urdf --output paper.urdf",
    )
    p.add_argument("--design", metavar="FILE", help="design TOML of the paper's robot (default: the paper's)")
    add_robot_option(p)
    p.add_argument(
        "--output",
        "-o",
        metavar="FILE",
        required=True,
        help=f"URDF file to write; its sidecar is FILE's name with .closures.yaml for .urdf; {OUTPUT_HELP}",
    )
    p.set_defaults(func=run_export_urdf)

    p = command_parser(
        subparsers,
        "export-trajectory",
        description="Write the actuated joints' motion of a plan folder as a ROS 2 JointTrajectory "
        "(YAML: joint_names, and points with positions, velocities, accelerations, effort, time_from_start "
        "{sec, nanosec}) for a ros2_control joint_trajectory_controller. SI units: rad, rad/s, rad/s^2, "
        "N m (m, m/s, m/s^2, N for a prismatic joint). The plan folder is the paper's robot's (decoupled-rrr "
        "plan) or any robot's (plan --robot FILE).",
        examples="decoupled-rrr export-trajectory --plan case2 --format ros2 --output case2.yaml\n"
        "decoupled-rrr export-trajectory --plan case2 --format ros2 --output - | ros2 topic pub --once "
        '/joint_trajectory_controller/joint_trajectory trajectory_msgs/msg/JointTrajectory "$(cat)"',
    )
    p.add_argument("--plan", metavar="DIR", required=True, help="a plan folder")
    p.add_argument("--format", choices=FORMATS, default="ros2", help="the trajectory format (default ros2)")
    p.add_argument(
        "--design", metavar="FILE", help="design TOML of a paper robot's plan (default: the folder's)"
    )
    p.add_argument("--output", "-o", metavar="FILE", required=True, help=f"YAML file to write; {STDOUT_HELP}")
    p.set_defaults(func=run_export_trajectory)

    p = command_parser(
        subparsers,
        "export-controller",
        description="Write a plan folder of the paper's robot as the plan file of the C crossing controller "
        "(controller/controller.h, crossing_load): the design's constants, the controller's kind and gains, "
        "the rate and delay, and the reference at every control instant of the plan and its hold (t_a, x, "
        "xd, xdd, q, qd, tau; SI: s, m, rad, N m), the table the simulator's controller reads. The "
        "controller "
        "is computed torque with its default gains under the default conditions (1 kHz, one period of "
        "delay, the platform sensor), or a robustness study's (--spec, --controller). docs/control.md, "
        "The C library.",
        examples="decoupled-rrr export-controller --plan case2 --output case2.plan\n"
        "decoupled-rrr export-controller --plan case2 --spec examples/robustness.toml --controller "
        "computed_torque --output case2.plan",
    )
    p.add_argument("--plan", metavar="DIR", required=True, help="a plan folder (decoupled-rrr plan)")
    p.add_argument("--design", metavar="FILE", help="design TOML of the plan (default: the folder's)")
    p.add_argument("--spec", metavar="FILE", help="a robustness study's TOML: its conditions and controllers")
    p.add_argument(
        "--controller", metavar="NAME", default="computed_torque", help="the --spec controller to write"
    )
    p.add_argument("--output", "-o", metavar="FILE", required=True, help=f"plan file to write; {OUTPUT_HELP}")
    p.set_defaults(func=run_export_controller)


def run_export_urdf(args) -> int:
    """``decoupled-rrr export-urdf``."""
    from ..formats.urdf import sidecar_path, write_urdf

    out = output_path(args.output, folder=False)
    output_path(sidecar_path(out), folder=False, option="--output's sidecar")
    robot = robot_from(args)
    if robot is None:
        from ..robots import Robot, robot_from_design

        robot = Robot(robot_from_design(design_from(args)))
    urdf, sidecar = write_urdf(robot, out)
    print(f"wrote {urdf}\nwrote {sidecar}")
    return 0


def run_export_trajectory(args) -> int:
    """``decoupled-rrr export-trajectory``."""
    from ..design import load_design
    from ..formats.ros2 import read_plan_trajectory, write_trajectory_yaml

    out = output_path(args.output, folder=False, stdout=True)
    design = load_design(args.design) if args.design else None
    traj = read_plan_trajectory(args.plan, design=design)
    write_output(out, lambda path: write_trajectory_yaml(traj, path))
    return 0


def run_export_controller(args) -> int:
    """``decoupled-rrr export-controller``."""
    from ..errors import InputError
    from ..simulation.c_controller import export_plan
    from ..simulation.conditions import Conditions, ControllerKind, ControllerSpec

    out = output_path(args.output, folder=False)
    plan = read_plan_folder(args, args.plan)
    spec, conditions = ControllerSpec(kind=ControllerKind.COMPUTED_TORQUE), Conditions()
    if args.spec:
        from ..robustness.spec import load_spec

        study = load_spec(args.spec)
        named = {c.name: c for c in study.controllers}
        if args.controller not in named:
            raise InputError(
                f"--controller {args.controller!r}: {args.spec} has no such controller ({sorted(named)})"
            )
        spec, conditions = named[args.controller], study.conditions
        from ..robustness.spec import default_controllers
        from ..simulation.plan_checks import check_controller_rate, check_plan_conditions

        i, where = study.controllers.index(spec), f"{args.spec}: "
        default = study.controllers == default_controllers()  # named as robustness names them

        def gain(n: str) -> str:
            return f"the default {spec.name} controller's {n}" if default else f"controllers[{i}].{n}"

        check_plan_conditions(
            plan.design, plan.trajectory, conditions, key=lambda n: f"conditions.{n}", where=where
        )
        check_controller_rate(spec, conditions, key=gain, where=where)
    elif args.controller != "computed_torque":
        raise InputError("--controller names a controller of --spec: give --spec FILE")
    rows = export_plan(out, plan.design, plan.trajectory, plan.dynamics.tau, spec, conditions)
    print(f"wrote {out}: {rows} rows, the {spec.name} controller at {conditions.rate_hz:g} Hz")
    return 0
