"""The command line of robots from files (issue 22): ``robot --template/--check`` and ``--robot FILE``
on ``singularities``, ``torques``, ``export-mjcf`` and ``simulate``, run as a user runs them (a
subprocess): ``--help``, exit codes, one-line errors, the files written and what they hold,
checked against the library (the same Robot, the same MJCF, the same torques).
"""

from __future__ import annotations

import csv
import json
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from decoupled_rrr.formats.robot_csv import input_columns, output_columns, simulation_columns
from decoupled_rrr.formats.trajectory_csv import write_csv_table
from decoupled_rrr.robots import load_robot
from decoupled_rrr.robots.robot_file import parse_description, read_description

EXE = shutil.which("decoupled-rrr", path=str(Path(sys.executable).parent)) or "decoupled-rrr"
ROBOTS = Path(__file__).resolve().parents[1] / "examples" / "robots"
SCHERBOT = ROBOTS / "scherbot.toml"
CIRCLE = ROBOTS / "scherbot_circle.csv"


def run(*args, cwd=None, timeout=300):
    return subprocess.run([EXE, *map(str, args)], capture_output=True, text=True, timeout=timeout, cwd=cwd)


def one_error(p, command: str, *words) -> str:
    """The single stderr line of a refused command (exit 2), holding ``words``."""
    assert p.returncode == 2, (p.returncode, p.stdout, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"decoupled-rrr {command}: error: "), p.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def read_csv(path) -> tuple[list[str], np.ndarray]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def scherbot_circle(n=201, duration=2.0, centre=(0.06, 0.09), radius=0.02):
    """examples/robots/scherbot_circle.csv: P once round a circle of 0.02 m from (0.06, 0.09) m, rest to
    rest in 2 s (the angle 2 pi s(t), s the quintic 10 u^3 - 15 u^4 + 6 u^5, u = t / T)."""
    t = np.linspace(0.0, duration, n)
    u = t / duration
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    sd = (30 * u**2 - 60 * u**3 + 30 * u**4) / duration
    sdd = (60 * u - 180 * u**2 + 120 * u**3) / duration**2
    th, thd, thdd = 2 * np.pi * s, 2 * np.pi * sd, 2 * np.pi * sdd
    c, r = centre, radius
    x = np.column_stack([c[0] + r * np.cos(th) - r, c[1] + r * np.sin(th)])
    xd = np.column_stack([-r * np.sin(th) * thd, r * np.cos(th) * thd])
    xdd = np.column_stack(
        [-r * (np.cos(th) * thd**2 + np.sin(th) * thdd), r * (-np.sin(th) * thd**2 + np.cos(th) * thdd)]
    )
    return t, x, xd, xdd


# ---- --help -------------------------------------------------------------------------------------
def test_help_names_the_robot_file_everywhere():
    p = run("robot", "--help")
    assert p.returncode == 0 and "--template" in p.stdout and "--check FILE" in p.stdout
    assert "decoupled-rrr robot --template > my_robot.toml" in p.stdout
    for command in ("singularities", "torques", "export-mjcf", "simulate"):
        p = run(command, "--help")
        assert p.returncode == 0 and "--robot FILE" in p.stdout, command
        assert f"decoupled-rrr {command} --robot examples/robots/scherbot.toml" in p.stdout, command
    p = run("--help")
    assert p.returncode == 0 and "robot " in p.stdout


# ---- robot --template, --check -------------------------------------------------------------------
def test_the_template_is_a_valid_five_bar_the_scherbot(tmp_path):
    """The template (stdout, or --output) reads back to a robot: the Scherbot's bodies, joints, task,
    gravity, home and modes; every line with a key has a comment or is a table's name."""
    p = run("robot", "--template")
    assert p.returncode == 0 and p.stderr == ""
    d = parse_description(tomllib.loads(p.stdout))
    ref = read_description(SCHERBOT)
    assert (d.bodies, d.joints, d.task, d.gravity, d.home) == (
        ref.bodies,
        ref.joints,
        ref.task,
        ref.gravity,
        ref.home,
    )
    assert d.assembly_modes == ref.assembly_modes and set(d.working_modes) <= set(ref.working_modes)
    assert d.name == "my_five_bar"
    first = {}  # every key's first line is commented: a template, not a bare dump
    for ln in p.stdout.splitlines():
        if "=" in ln and not ln.startswith(("#", " ")):
            first.setdefault(ln.split("=")[0].strip(), ln)
    assert len(first) > 20 and not [ln for ln in first.values() if "#" not in ln]
    out = tmp_path / "mine.toml"
    p = run("robot", "--template", "--output", out)
    assert p.returncode == 0 and out.read_text() == run("robot", "--template").stdout
    p = run("robot", "--check", out)
    assert p.returncode == 0 and p.stdout.startswith(f"{out}: OK: robot 'my_five_bar': 2 DOF")


@pytest.mark.parametrize(
    "name, words",
    [
        ("scherbot", ["2 DOF (task x, y)", "actuated q11, q12", "1 loop (P)", "gravity [0, -9.81] m/s^2"]),
        ("symmetric_3rrr", ["3 DOF (task x, y, phi)", "2 loops (B2, B3)", "gravity none in the plane"]),
        ("decoupled_3rrr", ["actuated q11, q12, q13", "2 loops (C, B3)", "fast path: the paper's kernels"]),
    ],
)
def test_check_says_ok_in_one_line(name, words):
    p = run("robot", "--check", ROBOTS / f"{name}.toml")
    assert p.returncode == 0 and p.stderr == ""
    (line,) = p.stdout.splitlines()
    assert line.startswith(f"{ROBOTS / name}.toml: OK: robot {name!r}")
    for w in words:
        assert w in line, (w, line)


def test_check_names_the_fault_in_one_line(tmp_path):
    text = SCHERBOT.read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("mass = 0.8925", "mass = -1", 1))
    one_error(run("robot", "--check", bad), "robot", "bad.toml: bodies.distal1.mass must be >= 0")
    bad.write_text(text.replace('child = "distal1.start"', 'child = "distal1.middle"'))
    one_error(run("robot", "--check", bad), "robot", "joints.q21.child", "is not on its body")
    q12 = "actuated = true\nviscous = 0.0176\ncoulomb = 0.0\neffort_limit = 2.0\n\n[joints.q22]"
    assert q12 in text
    bad.write_text(text.replace(q12, "\n[joints.q22]"))  # one motor for two task coordinates
    one_error(run("robot", "--check", bad), "robot", "bad.toml", "1 actuated joint")
    one_error(run("robot", "--check", tmp_path / "none.toml"), "robot", "none.toml")
    one_error(run("robot"), "robot", "--template", "--check FILE")
    one_error(run("robot", "--template", "--check", SCHERBOT), "robot", "--template", "--check FILE")


@pytest.mark.parametrize(
    "args",
    [
        ["singularities", "--x", "0.06", "--y", "0.08"],
        ["torques", "--trajectory", CIRCLE, "--output", "-"],
        ["export-mjcf", "--output", "-"],
        ["simulate", "--trajectory", CIRCLE, "--output", "run"],
    ],
)
def test_robot_and_design_exclude_each_other(args, tmp_path):
    design = tmp_path / "my.toml"
    assert run("design", "--template", "--output", design).returncode == 0
    p = run(*args, "--robot", SCHERBOT, "--design", design, cwd=tmp_path)
    one_error(p, args[0], "--robot FILE and --design FILE exclude each other")
    assert not (tmp_path / "run").exists()


# ---- singularities --robot -------------------------------------------------------------------------
def test_singularities_of_a_robot_at_a_pose():
    """At the Scherbot's home: regular, the library's indicators; --json carries them with units."""
    robot = load_robot(SCHERBOT)
    p = run("singularities", "--robot", SCHERBOT, "--x", 0.06, "--y", 0.08)
    assert p.returncode == 0, p.stderr
    assert (
        "robot 'scherbot' at x = 0.06 m, y = 0.08 m (working mode elbows_out, assembly mode down)" in p.stdout
    )
    s = robot.singularities([0.06, 0.08])
    assert f"Type 2 (direct) indicator {float(s['type2']):.4g} (0: singular): regular" in p.stdout
    p = run("singularities", "--robot", SCHERBOT, "--x", 0.06, "--y", 0.08, "--json")
    out = json.loads(p.stdout)
    assert out["type2"] == pytest.approx(float(s["type2"]), rel=1e-12)
    assert out["type1"] == pytest.approx(float(s["type1"]), rel=1e-12)
    assert out["uncontrollable_twist"] == pytest.approx(s["t_s"].tolist(), rel=1e-12)
    assert out["joints"]["q11"] == pytest.approx(robot.inverse_geometry([0.06, 0.08])[0], rel=1e-12)
    assert out["loops"] == [] and out["units"]["type2"] == "1" and out["units"]["pose"] == "m, m"
    assert out["units"]["joints.q11"] == "rad" and out["units"]["uncontrollable_twist"] == "m/rad, m/rad"


def test_singularities_of_a_robot_on_its_type2_singularity():
    """A1, P, A2 aligned (|A1 A2| = 0.3 m, P the midpoint): the indicator is 0 and loop P is named, in
    the working mode where the pose is that configuration."""
    robot = load_robot(SCHERBOT)
    A1 = 0.2 * np.array([np.cos(1.9), np.sin(1.9)])
    a = np.linspace(0.3, 1.6, 200001)  # A2 on the circle of O2 at 0.3 m from A1
    A2 = np.column_stack([0.12 + 0.2 * np.cos(a), 0.2 * np.sin(a)])
    k = np.argmin(np.abs(np.linalg.norm(A2 - A1, axis=1) - 0.3))
    from scipy.optimize import brentq

    ang = brentq(
        lambda v: np.hypot(0.12 + 0.2 * np.cos(v) - A1[0], 0.2 * np.sin(v) - A1[1]) - 0.3, a[k - 5], a[k + 5]
    )
    P = 0.5 * (A1 + np.array([0.12 + 0.2 * np.cos(ang), 0.2 * np.sin(ang)]))
    modes = [m.name for m in robot.description.working_modes]
    ratios = {m: float(robot.singularities(P, working=m)["type2"]) for m in modes}
    mode = min(ratios, key=ratios.get)
    assert ratios[mode] < 1e-7 < max(ratios.values())  # not vacuous: singular in one mode only
    p = run(
        "singularities",
        "--robot",
        SCHERBOT,
        "--x",
        repr(float(P[0])),
        "--y",
        repr(float(P[1])),
        "--working",
        mode,
        "--json",
    )
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["type2"] < 1e-7 and out["loops"] == ["P"] and out["working_mode"] == mode


def test_singularities_of_a_robot_refuse_bad_input():
    sym = ROBOTS / "symmetric_3rrr.toml"
    one_error(
        run("singularities", "--robot", sym, "--x", 0, "--y", 0), "singularities", "give --phi PHI (rad)"
    )
    one_error(
        run("singularities", "--robot", sym, "--x", 0, "--y", 0, "--phi", 90),
        "singularities",
        "--phi PHI = 90 is in rad",
    )
    one_error(
        run("singularities", "--robot", SCHERBOT, "--x", 0, "--y", 0, "--phi", 1),
        "singularities",
        "--phi is for a 3-DOF robot",
    )
    one_error(run("singularities", "--robot", SCHERBOT, "--x", 1, "--y", 1), "singularities", "cannot close")
    one_error(
        run("singularities", "--robot", SCHERBOT, "--x", 0.06, "--y", 0.08, "--working", "nope"),
        "singularities",
        "no working mode 'nope'",
    )
    one_error(
        run("singularities", "--x", -0.1, "--y", 0.45, "--phi", 1.0),
        "singularities",
        "--phi is for --robot FILE",
    )


# ---- torques --robot ---------------------------------------------------------------------------------
def test_the_example_trajectory_is_the_circle():
    header, rows = read_csv(CIRCLE)
    assert header == list(input_columns(load_robot(SCHERBOT)))
    assert np.allclose(rows, np.column_stack(scherbot_circle()), rtol=0, atol=1e-15)


def test_torques_of_a_five_bar_from_its_file(tmp_path):
    """The output's header is the file's (q11, q12, tau1_Nm, tau2_Nm in the file's order) and its
    numbers are the library's; at rest at t = 0 the motors hold P against gravity."""
    robot = load_robot(SCHERBOT)
    out = tmp_path / "tau.csv"
    p = run("torques", "--robot", SCHERBOT, "--trajectory", CIRCLE, "--output", out)
    assert p.returncode == 0 and p.stderr == "" and p.stdout == ""
    header, rows = read_csv(out)
    assert header == list(input_columns(robot) + output_columns(robot))
    assert header[7:] == [
        "q11_rad",
        "q12_rad",
        "q11d_rad_s",
        "q12d_rad_s",
        "q11dd_rad_s2",
        "q12dd_rad_s2",
        "tau1_Nm",
        "tau2_Nm",
        "crossable",
    ]
    t, x, xd, xdd = scherbot_circle()
    dyn = robot.inverse_dynamics(x, xd, xdd)
    assert np.array_equal(rows[:, 13:15], dyn.tau) and np.array_equal(rows[:, 7:9], dyn.q_a)
    assert rows[0, 13] == pytest.approx(-rows[0, 14], rel=1e-12) and abs(rows[0, 13]) > 0.4  # gravity
    assert rows[:, -1].tolist() == [1.0] * len(rows)
    p = run("torques", "--robot", SCHERBOT, "--trajectory", CIRCLE, "--output", "-")
    assert p.returncode == 0 and p.stdout == out.read_text()


def test_torques_of_a_3rrr_from_its_file(tmp_path, rng):
    """A 3-DOF robot's CSV has x, y, phi with their units; three torques in the file's order."""
    sym = ROBOTS / "symmetric_3rrr.toml"
    robot = load_robot(sym)
    t = np.linspace(0.0, 1.0, 11)
    w = rng.uniform(1.0, 2.0, 3)
    amp = np.array([0.01, 0.01, 0.2])
    x, xd, xdd = (
        amp * np.sin(w * t[:, None]),
        amp * w * np.cos(w * t[:, None]),
        -amp * w**2 * np.sin(w * t[:, None]),
    )
    traj = tmp_path / "sym.csv"
    write_csv_table(traj, input_columns(robot), np.column_stack([t, x, xd, xdd]))
    out = tmp_path / "tau.csv"
    assert run("torques", "--robot", sym, "--trajectory", traj, "--output", out).returncode == 0
    header, rows = read_csv(out)
    assert header[:10] == [
        "time_s",
        "x_m",
        "y_m",
        "phi_rad",
        "xd_m_s",
        "yd_m_s",
        "phid_rad_s",
        "xdd_m_s2",
        "ydd_m_s2",
        "phidd_rad_s2",
    ]
    assert header[-4:] == ["tau1_Nm", "tau2_Nm", "tau3_Nm", "crossable"]
    assert np.array_equal(rows[:, -4:-1], robot.inverse_dynamics(x, xd, xdd).tau)


def test_torques_of_a_robot_refuse_a_wrong_trajectory(tmp_path):
    short = tmp_path / "short.csv"
    short.write_text("time_s,x_m,y_m,xd_m_s,yd_m_s\n0,0.06,0.08,0,0\n")
    p = run("torques", "--robot", SCHERBOT, "--trajectory", short, "--output", tmp_path / "o.csv")
    one_error(
        p, "torques", "short.csv, line 1: missing column(s) xdd_m_s2, ydd_m_s2", "needs time_s,x_m,y_m,xd_m_s"
    )
    sym = ROBOTS / "symmetric_3rrr.toml"
    p = run("torques", "--robot", sym, "--trajectory", CIRCLE, "--output", tmp_path / "o.csv")
    one_error(p, "torques", "missing column(s) phi_rad", "robot 'symmetric_3rrr' (task x, y, phi)")
    far = tmp_path / "far.csv"
    far.write_text("time_s,x_m,y_m,xd_m_s,yd_m_s,xdd_m_s2,ydd_m_s2\n0,0.06,0.08,0,0,0,0\n1,1,1,0,0,0,0\n")
    p = run("torques", "--robot", SCHERBOT, "--trajectory", far, "--output", tmp_path / "o.csv")
    one_error(p, "torques", "far.csv", "cannot close")
    jerk = tmp_path / "jerk.csv"
    jerk.write_text("time_s,x_m,y_m,xd_m_s,yd_m_s,xdd_m_s2,ydd_m_s2,xddd_m_s3\n0,0.06,0.08,0,0,0,0,0\n")
    one_error(
        run("torques", "--robot", SCHERBOT, "--trajectory", jerk, "--output", "-"), "torques", "yddd_m_s3"
    )
    assert not (tmp_path / "o.csv").exists()


# ---- export-mjcf --robot --------------------------------------------------------------------------
def test_export_mjcf_of_a_robot(tmp_path):
    mujoco = pytest.importorskip("mujoco")
    from decoupled_rrr.simulation.mjcf_robot import build_robot_mjcf

    robot = load_robot(SCHERBOT)
    out = tmp_path / "s.xml"
    p = run("export-mjcf", "--robot", SCHERBOT, "--output", out)
    assert p.returncode == 0 and p.stdout.strip() == f"wrote {out}"
    assert out.read_text() == build_robot_mjcf(robot)
    m = mujoco.MjModel.from_xml_path(str(out))
    assert (m.nq, m.nu, m.neq) == (4, 2, 1)
    p = run("export-mjcf", "--robot", SCHERBOT, "--pose", 0.05, 0.1, "--timestep", 1e-3, "--output", out)
    assert p.returncode == 0 and out.read_text() == build_robot_mjcf(robot, pose=[0.05, 0.1], timestep=1e-3)
    p = run("export-mjcf", "--robot", SCHERBOT, "--pose=0.05,0.1", "--output", "-")
    assert p.returncode == 0 and p.stdout == build_robot_mjcf(robot, pose=[0.05, 0.1])
    one_error(
        run("export-mjcf", "--robot", SCHERBOT, "--pose", 0.05, 0.1, 0, "--output", out),
        "export-mjcf",
        "--pose takes 2 numbers for robot 'scherbot' (X Y), got 3",
    )
    sym = ROBOTS / "symmetric_3rrr.toml"
    one_error(
        run("export-mjcf", "--robot", sym, "--pose", 0, 0, 90, "--output", out),
        "export-mjcf",
        "--pose PHI = 90 is in rad",
    )
    one_error(
        run("export-mjcf", "--pose", 1, 2, "--output", out), "export-mjcf", "--pose takes 3 numbers X Y PHI"
    )


# ---- simulate --robot -------------------------------------------------------------------------------
def test_simulate_a_robot_along_a_trajectory(tmp_path):
    """The Scherbot round its circle with the joint PD: exit 0, the folder's simulation.csv has the
    file's columns and tracks P to 1e-8 m, summary.json says so with its units."""
    pytest.importorskip("mujoco")
    robot = load_robot(SCHERBOT)
    out = tmp_path / "run"
    p = run(
        "simulate",
        "--robot",
        SCHERBOT,
        "--trajectory",
        CIRCLE,
        "--feedback",
        "200,5",
        "--dt",
        5e-4,
        "--output",
        out,
    )
    assert p.returncode == 0, p.stderr
    assert "scherbot: 4000 steps of 0.0005 s, feedforward + joint PD 200, 5" in p.stdout
    header, rows = read_csv(out / "simulation.csv")
    assert (
        header
        == list(simulation_columns(robot))
        == [
            "time_s",
            "x_m",
            "y_m",
            "position_error_m",
            "q11_rad",
            "q12_rad",
            "closure_error_m",
            "tau1_Nm",
            "tau2_Nm",
        ]
    )
    assert len(rows) == 4001 and rows[-1, 0] == pytest.approx(2.0)
    assert rows[:, 3].max() < 1e-8 and rows[:, 6].max() < 1e-8
    t, x, _, _ = scherbot_circle()
    assert np.allclose(rows[::20, 1:3], x, rtol=0, atol=1e-8)  # P made, on the circle
    summary = json.loads((out / "summary.json").read_text())["simulation"]
    assert summary["tracked"] is True and summary["robot"] == "scherbot" and summary["steps"] == 4000
    assert summary["peak_position_error"] == pytest.approx(rows[:, 3].max(), rel=1e-12)
    units = json.loads((out / "summary.json").read_text())["units"]
    assert units["simulation.peak_position_error"] == "m" and units["simulation.feedback.kp"] == "N m/rad"
    # an existing run is not replaced without --force
    one_error(
        run("simulate", "--robot", SCHERBOT, "--trajectory", CIRCLE, "--output", out), "simulate", "--force"
    )


def test_simulate_a_robot_that_cannot_follow_exits_3(tmp_path):
    """Motors limited to 0.1 N m cannot hold the Scherbot against gravity (0.52 N m at the start):
    exit 3, one line on stderr, the run's folder written."""
    pytest.importorskip("mujoco")
    out = tmp_path / "weak"
    p = run(
        "simulate",
        "--robot",
        SCHERBOT,
        "--trajectory",
        CIRCLE,
        "--torque-limit",
        0.1,
        "--dt",
        1e-3,
        "--output",
        out,
    )
    assert p.returncode == 3, (p.stdout, p.stderr)
    (line,) = p.stderr.strip().splitlines()
    assert line.startswith("decoupled-rrr simulate: the run did not track the trajectory")
    whole = json.loads((out / "summary.json").read_text())
    summary = whole["simulation"]
    assert summary["tracked"] is False and summary["torque_limit"] == 0.1
    assert whole["kind"] == "simulation"
    _, rows = read_csv(out / "simulation.csv")
    assert np.nanmax(np.abs(rows[:, 7:9])) <= 0.1 + 1e-15  # the efforts applied are clipped


def test_simulate_a_robot_refuses_a_folder_of_another_kind(tmp_path):
    """simulate --robot --output onto a user's own folder: one line, exit 2, nothing in it changed
    (issue 20, items 1-2, for robots from files)."""
    victim = tmp_path / "thesis"
    victim.mkdir()
    (victim / "thesis.tex").write_text("\\documentclass{article}")
    (victim / "summary.json").write_text("{}")
    before = {p.name: p.read_bytes() for p in victim.iterdir()}
    p = run("simulate", "--robot", SCHERBOT, "--trajectory", CIRCLE, "--output", victim, "--force")
    assert p.returncode == 2, (p.stdout, p.stderr)
    assert len(p.stderr.strip().splitlines()) == 1 and "refusing to change it" in p.stderr
    assert {p.name: p.read_bytes() for p in victim.iterdir()} == before


def test_simulate_a_robot_refuses_bad_input(tmp_path):
    one_error(run("simulate", "--robot", SCHERBOT, "--trajectory", CIRCLE), "simulate", "needs --output DIR")
    one_error(
        run("simulate", "--robot", SCHERBOT, "--output", tmp_path / "r"),
        "simulate",
        "one of --trajectory CSV and --plan DIR",
    )
    one_error(
        run("simulate", "--trajectory", CIRCLE, "--output", tmp_path / "r"),
        "simulate",
        "--plan DIR is required",
    )
    one_error(
        run(
            "simulate",
            "--robot",
            SCHERBOT,
            "--trajectory",
            CIRCLE,
            "--feedback",
            "1",
            "--output",
            tmp_path / "r",
        ),
        "simulate",
        "--feedback",
    )
    assert not (tmp_path / "r").exists()


def test_torques_of_a_robot_warn_in_the_files_terms_on_a_singular_sample(tmp_path):
    """A sample exactly on the Scherbot's Type 2 singularity (P on its mid-line, A1, P, A2 aligned),
    crossed at speed without the jerk columns: the torque there is inf, written so, and the one-line
    warning names the file's line and time (not the sample index)."""
    from scipy.optimize import brentq

    robot = load_robot(SCHERBOT)
    tree = robot.model.tree

    def det(y):
        kin = robot.model.kinematics(robot.inverse_geometry([[0.06, y]]))
        return float(np.linalg.det(kin.Phi_q[:, :, tree.passive])[0])

    y = brentq(det, 0.17, 0.19, xtol=1e-16)
    assert float(robot.singularities([0.06, y])["type2"]) < 1e-9  # not vacuous: on the singularity
    traj = tmp_path / "through.csv"
    write_csv_table(
        traj,
        input_columns(robot),
        [[0.0, 0.06, 0.17, 0, 0.1, 0, 0], [0.5, 0.06, 0.175, 0, 0.1, 0, 0], [1.0, 0.06, y, 0, 0.1, 0, 0]],
    )
    out = tmp_path / "tau.csv"
    p = run("torques", "--robot", SCHERBOT, "--trajectory", traj, "--output", out)
    assert p.returncode == 0, p.stderr
    line, beyond = (
        p.stderr.strip().splitlines()
    )  # and the finite samples' 19 to 49 N m beyond the 2 N m limit
    assert line.startswith("decoupled-rrr torques: warning: ") and "through.csv" in line, line
    assert "line 4 (t = 1 s)" in line and "sample 2" not in line, line
    assert "line 2 (t = 0 s): |tau1| = 19.27 N m exceeds joint q11's effort_limit 2 N m" in beyond, beyond
    assert "(2 of 3 samples beyond a limit; peak |tau1| 48.68 N m)" in beyond, beyond
    _, rows = read_csv(out)
    assert (
        np.isinf(rows[2, 13:15]).all()
        and np.isfinite(rows[:2, 13:15]).all()
        and rows[:, -1].tolist() == [1, 1, 0]
    )


def test_torques_of_a_robot_warn_where_an_effort_exceeds_the_files_limit(tmp_path):
    """Near the Scherbot's forward singularity at speed the motors need 30 N m, beyond the file's
    2 N m: the CSV is written and one warning line names the line, time, joint and limit."""
    traj = tmp_path / "fast.csv"
    traj.write_text(
        "time_s,x_m,y_m,xd_m_s,yd_m_s,xdd_m_s2,ydd_m_s2\n0,0.06,0.09,0,0,0,0\n0.01,0.06,0.0408,0.1,0.1,0,0\n"
    )
    out = tmp_path / "tau.csv"
    p = run("torques", "--robot", SCHERBOT, "--trajectory", traj, "--output", out)
    assert p.returncode == 0 and out.exists()
    _, rows = read_csv(out)
    assert abs(rows[1, 13]) > 2.0 >= np.abs(rows[0, 13:15]).max()  # the first sample within, the second not
    (line,) = p.stderr.splitlines()
    assert f"{traj}: line 3 (t = 0.01 s): |tau1| = {abs(rows[1, 13]):.4g} N m exceeds joint q11's" in line
    assert "effort_limit 2 N m of 'scherbot' (1 of 2 samples beyond a limit" in line
