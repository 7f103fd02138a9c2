"""The robot description file: the three example robots read, round-trip, and every bad file refused
in one line naming the key (docs/robots.md's table of faults)."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

from decoupled_rrr.design import PAPER_DESIGN
from decoupled_rrr.errors import InputError
from decoupled_rrr.robots import load_robot, robot_from_design
from decoupled_rrr.robots.description import RobotFileError
from decoupled_rrr.robots.paper import design_of
from decoupled_rrr.robots.robot_file import description_to_toml, parse_description, read_description

ROBOTS = Path(__file__).resolve().parents[1] / "examples" / "robots"
SCHERBOT = (ROBOTS / "scherbot.toml").read_text()


def test_examples_read_with_their_published_values():
    """The Scherbot's parameters as issue 22 gives them from Bordalba et al.'s Scherbot2.m."""
    d = read_description(ROBOTS / "scherbot.toml")
    assert d.body("base").point("O2") == (0.12, 0.0)
    p, q = d.body("proximal1"), d.body("distal2")
    assert (p.length, p.mass, p.com, p.inertia) == (0.2, 1.2093, (0.11, 0.0), 7e-3)
    assert (q.length, q.mass, q.com, q.inertia) == (0.15, 0.8925, (0.0746, 0.0), 2.3e-3)
    assert d.body("load").mass == 0.5 and d.body("load").inertia == pytest.approx(0.4 * 0.5 * 0.06**2)
    assert d.gravity == (0.0, -9.81)
    assert [(j.viscous, j.effort_limit) for j in d.actuated] == [(0.0176, 2.0), (0.0176, 2.0)]
    assert [j.name for j in d.coordinates] == ["q11", "q21", "q12", "q22"]
    s = read_description(ROBOTS / "symmetric_3rrr.toml")
    assert s.gravity == (0.0, 0.0) and s.dof == 3 and len(s.loops) == 2


@pytest.mark.parametrize("name", ["scherbot", "symmetric_3rrr", "decoupled_3rrr"])
def test_toml_round_trip(name):
    d = read_description(ROBOTS / f"{name}.toml")
    assert parse_description(tomllib.loads(description_to_toml(d))) == d


def test_the_paper_file_is_the_paper_design():
    """examples/robots/decoupled_3rrr.toml is robot_from_design(PAPER_DESIGN), and is recognised as it."""
    d = read_description(ROBOTS / "decoupled_3rrr.toml")
    assert d == robot_from_design(PAPER_DESIGN)
    assert design_of(d) == PAPER_DESIGN
    assert design_of(read_description(ROBOTS / "scherbot.toml")) is None


def _bad(tmp_path, text: str) -> str:
    """The one-line message of loading a modified Scherbot file."""
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(InputError) as err:
        load_robot(path)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(str(path)), msg
    return msg


def _edit(old: str, new: str, text: str = SCHERBOT) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


DISTAL1 = (
    "[bodies.distal1]                         # A1 P\nlength = 0.15\nmass = 0.8925\ncom = [0.0746, 0.0]\n"
    "inertia = 2.3e-3"
)
MOTOR2 = 'child = "proximal2.start"\nactuated = true\nviscous = 0.0176\ncoulomb = 0.0\neffort_limit = 2.0'
DANGLE = (
    "\n[bodies.dangle]\nlength = 0.1\nmass = 0.1\ncom = [0.05, 0.0]\ninertia = 1e-5\n"
    '[joints.qd]\ntype = "revolute"\nparent = "proximal1.end"\nchild = "dangle.start"\n'
)
STRUTS = (  # a two-link chain from O1 to A1 of total length |O1 A1|: always stretched, its closure redundant
    "\n[bodies.strut_a]\nlength = 0.1\nmass = 0.1\ncom = [0.05, 0.0]\ninertia = 1e-5\n"
    "[bodies.strut_b]\nlength = 0.1\nmass = 0.1\ncom = [0.05, 0.0]\ninertia = 1e-5\n"
    '[joints.qa]\ntype = "revolute"\nparent = "base.O1"\nchild = "strut_a.start"\n'
    '[joints.qb]\ntype = "revolute"\nparent = "strut_a.end"\nchild = "strut_b.start"\n'
    '[joints.A1]\ntype = "revolute"\nparent = "proximal1.end"\nchild = "strut_b.end"\ncloses_loop = true\n'
)
PRISMATIC = 'type = "prismatic"\naxis = [1.0, 1.0]\nparent = "distal1.end"'

BAD = {  # fault: (the file's text, what the one line must say)
    "negative mass": (_edit("mass = 0.8925", "mass = -1.0"), r"bodies\.distal1\.mass must be >= 0"),
    "negative inertia": (
        _edit("inertia = 2.3e-3", "inertia = -1e-3"),
        r"bodies\.distal1\.inertia must be >= 0",
    ),
    "inertia beyond a slender link": (
        _edit("inertia = 2.3e-3", "inertia = 0.01"),
        r"bodies\.distal1\.inertia = 0\.01 kg m\^2 is more than a slender link",
    ),
    "centre of mass off the link": (
        _edit("com = [0.0746, 0.0]", "com = [0.2, 0.0]"),
        r"bodies\.distal1\.com .* not on",
    ),
    "joint not on its body": (
        _edit('child = "distal1.start"', 'child = "distal1.middle"'),
        r"joints\.q21\.child = 'distal1\.middle' is not on its body",
    ),
    "unknown body": (
        _edit('child = "distal1.start"', 'child = "distal9.start"'),
        r"joints\.q21\.child names the body",
    ),
    "loop that cannot close": (
        _edit("O2 = [0.12, 0.0]", "O2 = [0.8, 0.0]"),
        r"joints\.P closes a loop that cannot close: its side on body 'base' is 0\.8 m",
    ),
    "home where it cannot assemble": (
        _edit("y = 0.08", "y = 0.5"),
        r"\[home\] the robot cannot be assembled",
    ),
    "too few actuators": (
        _edit(MOTOR2, 'child = "proximal2.start"'),
        r"joints have 1 actuated joint\(s\) \(q11\) but the task has 2",
    ),
    "mobility is not the actuators": (
        SCHERBOT + DANGLE,
        r"mobility of n - m = 5 - 2 = 3 .* but 2 actuated joints",
    ),
    "redundant closure (rank at home)": (
        _edit("elbows_out = { q21 = -1, q22 = 1 }", "elbows_out = { q21 = -1, q22 = 1, qb = 1 }") + STRUTS,
        r"the closure Jacobian has rank 3 < 4 at the home pose",
    ),
    "two parents": (
        _edit(
            'parent = "proximal2.end"\nchild = "distal2.start"',
            'parent = "proximal2.end"\nchild = "distal1.start"',
        ),
        r"joints\.q22\.child = 'distal1' already hangs from joint 'q21'",
    ),
    "unknown key": (
        _edit("inertia = 2.3e-3", "inertia = 2.3e-3\ncolour = 'red'"),
        r"unknown key bodies\.distal1\.colour",
    ),
    "missing key": (_edit("mass = 0.8925\n", ""), r"bodies\.distal1\.mass is missing"),
    "a mode at an unknown joint": (
        _edit("elbows_in = { q21 = 1, q22 = -1 }", "elbows_in = { q21 = 1, q99 = -1 }"),
        r"working_modes\.elbows_in\.q99 names no joint",
    ),
    "a sign that is not +-1": (
        _edit("up = { P = 1 }", "up = { P = 2 }"),
        r"assembly_modes\.up\.P must be \+1 or -1",
    ),
    "default mode not the home's": (
        _edit('default = "down"', 'default = "up"'),
        r"assembly_modes\.up\.P = \+1 is not the home",
    ),
    "friction on a passive joint": (
        _edit('child = "distal1.start"', 'child = "distal1.start"\nviscous = 0.1'),
        r"joints\.q21\.viscous is given on a passive joint \(no actuated = true\)",
    ),
    "an actuated joint whose flag is missing": (
        _edit(MOTOR2, MOTOR2.replace("actuated = true\n", "")),
        r"joints\.q12\.viscous is given on a passive joint \(no actuated = true\)",
    ),
    "a limit on a passive joint": (
        _edit('child = "distal1.start"', 'child = "distal1.start"\neffort_limit = 2.0'),
        r"joints\.q21\.effort_limit is given on a passive joint",
    ),
    "a prismatic joint with a zero axis": (
        _edit('type = "fixed"\nparent = "distal1.end"', PRISMATIC.replace("[1.0, 1.0]", "[0.0, 0.0]")),
        r"joints\.load\.axis must be a unit vector in the parent's frame, got \[0\.0, 0\.0\]",
    ),
    "a point name with a dot": (
        _edit("O1 = [0.0, 0.0]", '"O.1" = [0.0, 0.0]'),
        r"base\.points\.O\.1 is not a valid point name",
    ),
    "det_Phi_p in a working mode": (
        _edit("elbows_in = { q21 = 1, q22 = -1 }", "elbows_in = { q21 = 1, det_Phi_p = -1 }"),
        r"working_modes\.elbows_in\.det_Phi_p is the sign of det Phi_p, a branch of the direct geometry",
    ),
    "det_Phi_p not +-1": (
        _edit("up = { P = 1 }", "up = { det_Phi_p = 0 }"),
        r"assembly_modes\.up\.det_Phi_p must be \+1 or -1",
    ),
    "a joint named det_Phi_p": (
        _edit("[joints.q22]", "[joints.det_Phi_p]")
        .replace("q22 = 1", "det_Phi_p = 1")
        .replace("q22 = -1", "det_Phi_p = -1"),
        r"joints\.det_Phi_p is a reserved name",
    ),
    "a default assembly mode by det_Phi_p that is not the home's": (
        _edit("down = { P = -1 }", "down = { det_Phi_p = -1 }").replace(
            "up = { P = 1 }", "up = { det_Phi_p = 1 }"
        ),
        r"assembly_modes\.down\.det_Phi_p = -1 is not the home pose's: .* where det Phi_p has the sign \+1",
    ),
    "a task angle on a 2-DOF robot": (
        _edit('point = "distal1.end"', 'point = "distal1.end"\nangle = "distal1"'),
        r"task\.angle = 'distal1' makes phi a third task coordinate, but the file has 2 actuated joints",
    ),
    "an empty robot name": (_edit('name = "scherbot"', 'name = ""'), r"robot\.name is empty"),
    "an unknown section": (SCHERBOT + "\n[colours]\nlink = 'red'\n", r"unknown section \[colours\]"),
    "an actuated loop joint": (
        _edit("closes_loop = true", "closes_loop = true\nactuated = true"),
        r"joints\.P\.actuated is true on a loop",
    ),
    "a prismatic axis that is not unit": (
        _edit('type = "fixed"\nparent = "distal1.end"', PRISMATIC),
        r"joints\.load\.axis must be a unit vector",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_file_one_line_naming_the_key(tmp_path, case):
    text, pattern = BAD[case]
    msg = _bad(tmp_path, text)
    assert re.search(pattern, msg), msg


@pytest.mark.parametrize(
    ("old", "new", "what"),
    [
        ("[bodies.distal2]", "[bodies.distal1]", "'bodies', 'distal1'"),
        ("[joints.q22]", "[joints.q21]", "'joints', 'q21'"),
    ],
)
def test_a_name_given_twice_is_one_line_naming_it(tmp_path, old, new, what):
    """Two bodies or two joints of one name: TOML itself refuses the file, naming the table and its line."""
    path = tmp_path / "twice.toml"
    path.write_text(_edit(old, new))
    with pytest.raises(RobotFileError) as err:
        load_robot(path)
    msg = str(err.value)
    assert "\n" not in msg and str(path) in msg and f"Cannot declare ({what}) twice" in msg, msg


def test_description_errors_are_robot_file_errors(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(_edit("mass = 0.8925", "mass = -1.0"))
    with pytest.raises(RobotFileError):
        read_description(path)


def test_inertia_bound_is_the_slender_links():
    """A slender link with I exactly m c (L - c) (its mass at its two ends) is accepted; 1 % more is not."""
    c, L, m = 0.0746, 0.15, 0.8925
    bound = m * c * (L - c)
    ok = _edit(DISTAL1, DISTAL1.replace("inertia = 2.3e-3", f"inertia = {bound!r}"))
    assert parse_description(tomllib.loads(ok)).body("distal1").inertia == bound
    with pytest.raises(RobotFileError, match="slender link"):
        parse_description(tomllib.loads(ok.replace(f"inertia = {bound!r}", f"inertia = {1.01 * bound!r}")))
