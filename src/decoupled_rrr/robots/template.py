"""The commented template of a robot file (``decoupled-rrr robot --template``): a five-bar.

``TEMPLATE`` is a complete robot file, every key commented with its unit and meaning, the
optional ones shown commented out: the Scherbot of ``examples/robots/scherbot.toml`` (the five-bar
of Bordalba, Porta and Ros in a vertical plane, gravity, friction, torque limits, a load at P)
under the name ``my_five_bar``. It reads back to that robot (a test), so a user edits numbers of a
robot that is known to load.

Examples
--------
>>> from decoupled_rrr.io.toml_schema import parse_toml
>>> from decoupled_rrr.robots.robot_file import parse_description
>>> d = parse_description(parse_toml(TEMPLATE, "the template"))
>>> d.name, d.dof, [j.name for j in d.actuated], [j.name for j in d.loops]
('my_five_bar', 2, ['q11', 'q12'], ['P'])
"""

from __future__ import annotations

__all__ = ["TEMPLATE"]

TEMPLATE = """\
# A robot description file (docs/robots.md): a planar parallel robot as data, read by
# `decoupled-rrr ... --robot FILE` and by decoupled_rrr.robots.load_robot(path).
# Check it with `decoupled-rrr robot --check FILE` (one line: OK and a summary, or the fault).
#
# This template is a five-bar in a vertical plane: the Scherbot of Bordalba, Porta and Ros
# (their repository collocation_constrained_systems, model Scherbot2). Edit the numbers, keep the
# structure, or add bodies and joints for another mechanism (a 3-RRR: examples/robots/).
#
# SI units everywhere: m, kg, kg m^2, s, N, N m. An angle names its unit in its key (_deg, _rad).
# Each body has its own frame (x, y in m); its points, centre of mass and axes are given in it.
# Angles are counter-clockwise from the x axis of the base frame.
#
#        P                 the task point, where the two distal links meet (a loop closed there)
#       / \\
#   A1 /   \\ A2           the elbows (passive joints q21, q22)
#      |   |
#     O1---O2             the motors (actuated joints q11, q12) on the base

[robot]
name = "my_five_bar"                     # required: the robot's name (no file path)
source = "Bordalba, Porta, Ros: model Scherbot2"   # optional: the citation of the numbers

[gravity]
vector = [0.0, -9.81]                    # m/s^2 in the base frame: [0, 0] for a horizontal robot

[base]                                   # the fixed body; its frame is the base frame
points = { O1 = [0.0, 0.0], O2 = [0.12, 0.0] }   # m: the base joints (the motors' axes)

[bodies.proximal1]                       # a moving body; the key is its name (no dots)
length = 0.2                             # m: a slender link, points 'start' [0, 0] and 'end' [L, 0]
                                         # (or: points = { A = [0, 0], B = [0.2, 0] }, any shape)
mass = 1.2093                            # kg, >= 0
com = [0.11, 0.0]                        # m, the centre of mass in the body's frame
inertia = 7e-3                           # kg m^2, axial, about the centre of mass, >= 0

[bodies.distal1]
length = 0.15
mass = 0.8925
com = [0.0746, 0.0]
inertia = 2.3e-3

[bodies.proximal2]
length = 0.2
mass = 1.2093
com = [0.11, 0.0]
inertia = 7e-3

[bodies.distal2]
length = 0.15
mass = 0.8925
com = [0.0746, 0.0]
inertia = 2.3e-3

[bodies.load]                            # a 0.5 kg load at P: a solid sphere of radius 0.06 m
points = { centre = [0.0, 0.0] }         # m: a body given by named points
mass = 0.5
com = [0.0, 0.0]
inertia = 7.2e-4                         # 2/5 m r^2

[joints.q11]                             # a joint; the key is its name
type = "revolute"                        # "revolute", "prismatic" (axis = [ux, uy]) or "fixed"
parent = "base.O1"                       # BODY.POINT on the parent ...
child = "proximal1.start"                # ... where this point of the child is placed
actuated = true                          # a motor: as many as task coordinates
viscous = 0.0176                         # N m s/rad: friction tau_f = viscous qd + coulomb sign(qd)
coulomb = 0.0                            # N m
effort_limit = 2.0                       # N m: |tau| limit (optional)
# speed_limit = 10.0                     # rad/s: |qd| limit (optional)

[joints.q21]                             # a passive joint: q21 is distal1's angle to proximal1 (rad)
type = "revolute"
parent = "proximal1.end"
child = "distal1.start"

[joints.q12]
type = "revolute"
parent = "base.O2"
child = "proximal2.start"
actuated = true
viscous = 0.0176
coulomb = 0.0
effort_limit = 2.0

[joints.q22]
type = "revolute"
parent = "proximal2.end"
child = "distal2.start"

[joints.P]                               # the joint that closes the loop (not in the tree)
type = "revolute"
parent = "distal1.end"
child = "distal2.end"
closes_loop = true                       # a cut joint: its two points must coincide (2 equations)

[joints.load]                            # a rigid attachment: no coordinate
type = "fixed"
parent = "distal1.end"
child = "load.centre"
# angle_deg = 0.0                        # the child frame's angle to the parent's (optional)

[task]
point = "distal1.end"                    # x, y of this point (m): P
# angle = "platform"                     # a 3-DOF robot: phi, the angle of this body's frame (rad)

[home]                                   # a regular pose where the robot is assembled in its
                                         # default modes (phi_deg or phi_rad too for a 3-DOF robot)
x = 0.06                                 # m
y = 0.08                                 # m

[working_modes]                          # branches of the inverse geometry: the sign of sin of the
default = "elbows_out"                   # relative angle at each named joint (the elbows)
elbows_out = { q21 = -1, q22 = 1 }       # A1 left of O1 -> P, A2 right of O2 -> P
elbows_in = { q21 = 1, q22 = -1 }        # both elbows folded inwards

[assembly_modes]                         # branches of the direct geometry: the sign of sin of the
default = "down"                         # angle at P (distal2's to distal1's); the default is home's
down = { P = -1 }                        # P below the line A1 A2
up = { P = 1 }                           # P above it; the forward singularity (A1, P, A2 aligned) between
# (a 3-RRR: NAME = { det_Phi_p = 1 }, the sign of det Phi_p, changes only on a Type 2 singularity)
"""
"""A complete robot file, every key commented with its unit: the Scherbot five-bar as ``my_five_bar``."""
