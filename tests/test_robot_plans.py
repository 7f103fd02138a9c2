"""The general planner (planning.robot_plans) for robots from files.

The paper's robot from its file through the general planner against today's paper planner
(``plan_paper``: Case 1, Case 2, optimal) to 1e-10; the example tasks of the Scherbot (under
gravity) and the symmetric 3-RRR; the crossing condition against finite differences; spec errors.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from decoupled_rrr.errors import InputError, SingularityError
from decoupled_rrr.planning import Method, plan_paper
from decoupled_rrr.planning.robot_crossings import crossing_coefficients, path_crossings
from decoupled_rrr.planning.robot_plans import plan_robot
from decoupled_rrr.planning.robot_spec import RobotMethod, RobotPlanSpec, TaskPath, load_robot_spec
from decoupled_rrr.robots import load_robot

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = ROOT / "examples" / "robots"


@pytest.fixture(scope="module")
def paper_robot():
    return load_robot(ROBOTS / "decoupled_3rrr.toml")


@pytest.fixture(scope="module")
def symmetric():
    return load_robot(ROBOTS / "symmetric_3rrr.toml")


# the paper's example (Section 3.2): C fixed at (-0.1, 0.45) m, phi from 90 to 450 deg in 1.5 s
PAPER_PATH = TaskPath("fixed", np.array([[-0.1, 0.45]]), phi_start=math.pi / 2, phi_delta=2 * math.pi)


@pytest.mark.parametrize("method", ["polynomial", "crossing", "optimal"])
def test_paper_robot_through_the_general_planner_gives_todays_plans(paper_robot, method):
    plan = plan_robot(
        paper_robot, RobotPlanSpec(path=PAPER_PATH, duration=1.5, samples=1501, method=RobotMethod(method))
    )
    ref = plan_paper(method=Method(method))
    tr, dyn = ref.trajectory, ref.dynamics
    assert plan.time.shape == tr.time.shape
    np.testing.assert_allclose(plan.time, tr.time, rtol=0, atol=1e-12)
    for mine, theirs in ((plan.x, tr.x), (plan.xd, tr.xd), (plan.xdd, tr.xdd)):  # the time law
        np.testing.assert_allclose(mine, theirs, rtol=0, atol=1e-10 * np.abs(theirs).max())
    finite = np.isfinite(dyn.tau).all(-1)
    assert np.array_equal(np.isfinite(plan.tau).all(-1), finite)  # Case 1: inf at the same instants
    np.testing.assert_allclose(
        plan.tau[finite], dyn.tau[finite], rtol=0, atol=1e-10 * np.abs(dyn.tau[finite]).max()
    )
    np.testing.assert_allclose([c.time for c in plan.crossings], ref.singular_times, rtol=0, atol=1e-12)
    if method == "optimal":  # the same search: Powell took the same steps
        assert plan.optimiser["evaluations"] == ref.optimiser["evaluations"]
        assert plan.optimiser["kept"] == "optimiser"
    if method != "polynomial":
        # peaks of the continuous motion: at least the grid's, and close to it on a 1501-sample plan
        assert np.all(plan.peak_effort >= ref.peak_tau - 1e-9)
        np.testing.assert_allclose(plan.peak_effort, ref.peak_tau, rtol=1e-3)
        assert plan.max_relative_residual < 1e-12
    else:
        assert plan.unbounded and np.all(np.isinf(plan.peak_effort))


@pytest.fixture(
    scope="module",
    params=[
        ("fivebar_crossing.toml", "decoupled_3rrr_fivebar_crossing.toml", "crossing"),
        ("fivebar_crossing_fast.toml", "decoupled_3rrr_fivebar_crossing_fast.toml", "crossing"),
        ("fivebar_crossing.toml", "decoupled_3rrr_fivebar_crossing.toml", "polynomial"),
    ],
    ids=["today", "fast", "case1"],
)
def fivebar_plans(request, paper_robot):
    """An example of C through the five-bar's singularity by plan_motion, and its robot spec by the
    general planner."""
    from decoupled_rrr.design import PAPER_DESIGN
    from decoupled_rrr.planning import plan_motion
    from decoupled_rrr.planning.spec import load_spec

    paper, general, method = request.param
    ref = plan_motion(
        PAPER_DESIGN, dataclasses.replace(load_spec(ROOT / "examples" / paper), method=Method(method))
    )
    spec = dataclasses.replace(load_robot_spec(ROOT / "examples" / general, 3), method=RobotMethod(method))
    return plan_robot(paper_robot, spec), ref, spec


def test_paper_robot_through_the_general_planner_gives_todays_five_bar_crossings(fivebar_plans):
    """C down through the five-bar's singularity while phi turns (two laws, [angle] law = "own"):
    plan_motion's plan to 1e-10, crossings at the same instants, each on the same loop; the fast
    example's C crosses at its point_min_speed along n (fivebar_min_speed of plan_motion's)."""
    plan, ref, spec = fivebar_plans
    tr, dyn = ref.trajectory, ref.dynamics
    assert plan.time.shape == tr.time.shape
    np.testing.assert_allclose(plan.time, tr.time, rtol=0, atol=1e-12)
    for mine, theirs in ((plan.x, tr.x), (plan.xd, tr.xd), (plan.xdd, tr.xdd)):
        np.testing.assert_allclose(mine, theirs, rtol=0, atol=1e-10 * np.abs(theirs).max())
    finite = np.isfinite(dyn.tau).all(-1)
    assert np.array_equal(np.isfinite(plan.tau).all(-1), finite)  # Case 1: inf at the same 3 instants
    tau = dyn.tau[finite]
    np.testing.assert_allclose(plan.tau[finite], tau, rtol=0, atol=1e-10 * np.abs(tau).max())
    np.testing.assert_allclose([c.time for c in plan.crossings], [c.time for c in ref.crossings], atol=1e-12)
    if spec.method is RobotMethod.POLYNOMIAL:
        assert plan.unbounded and (~finite).sum() == 3 and {c.law for c in plan.crossings} == {"none"}
        return
    kinds = {"leg 3": (("B3",), "angle"), "five-bar": (("C",), "point")}
    assert [(c.loops, c.law) for c in plan.crossings] == [kinds[c.kind] for c in ref.crossings]
    assert plan.max_relative_residual < 1e-12
    assert all(c.det_sign_before == -c.det_sign_after for c in plan.crossings)
    assert np.all(plan.peak_effort >= ref.peak_tau - 1e-9)
    np.testing.assert_allclose(plan.peak_effort, ref.peak_tau, rtol=1e-3)
    five = plan.crossings[1]
    v = plan.task_motion(np.array([five.time]), 1)[1, 0, :2]
    along = abs(np.dot(five.t_s[:2], v)) / np.linalg.norm(five.t_s[:2])
    np.testing.assert_allclose(along, abs(ref.crossings[1].speed), rtol=1e-10)
    assert along >= spec.point_min_speed * (1 - 1e-12)


def test_two_laws_on_a_polyline_give_plan_motions(paper_robot):
    """C on a polyline (at rest at its vertex, at 0.404 s: its share of the length, as CPath.bounds)
    through the five-bar's singularity while phi turns: plan_motion's plan to 1e-10 at its samples
    (the general plan has one more, the vertex's rest instant)."""
    from decoupled_rrr.design import PAPER_DESIGN
    from decoupled_rrr.planning import MotionSpec, plan_motion
    from decoupled_rrr.planning.spec import CPath

    pts = np.array([[0.05, 0.25], [0.07, 0.23], [0.05, 0.12]])  # m
    ref = plan_motion(
        PAPER_DESIGN,
        MotionSpec(
            path=CPath("polyline", pts, duration=2.0), phi_start=math.pi / 2, duration=2.0, samples=2001
        ),
    )
    path = TaskPath("polyline", pts, phi_start=math.pi / 2, phi_delta=2 * math.pi, own_angle_law=True)
    plan = plan_robot(paper_robot, RobotPlanSpec(path=path, duration=2.0, samples=2001))
    tr, tau = ref.trajectory, ref.dynamics.tau
    k = np.argmin(np.abs(plan.time[None, :] - tr.time[:, None]), axis=1)
    assert len(plan.time) == len(tr.time) + 1 and np.abs(plan.time[k] - tr.time).max() < 1e-13
    np.testing.assert_allclose(np.delete(plan.time, k), [2.0 * np.hypot(0.02, 0.02) / ref.spec.path.length])
    for mine, theirs in ((plan.x[k], tr.x), (plan.xd[k], tr.xd), (plan.xdd[k], tr.xdd), (plan.tau[k], tau)):
        np.testing.assert_allclose(mine, theirs, rtol=0, atol=1e-10 * np.abs(theirs).max())
    assert [c.loops for c in plan.crossings] == [("B3",), ("C",), ("B3",)]
    np.testing.assert_allclose([c.time for c in plan.crossings], [c.time for c in ref.crossings], atol=1e-12)


def test_five_bar_crossing_on_one_path_parameter_meets_every_condition(paper_robot):
    """examples/decoupled_3rrr_fivebar_crossing.toml with phi moving with C's path parameter (one law,
    [angle] law = "path"): another plan (leg 3's crossings are not at T/3 and 2T/3), every condition
    met, the torques finite, and the five-bar's crossing at the point C where the path meets the
    curve, whatever the law (plan_motion's: (0.05, 0.1746425) m)."""
    spec = load_robot_spec(ROOT / "examples" / "decoupled_3rrr_fivebar_crossing.toml", 3)
    two = plan_robot(paper_robot, spec)
    one = plan_robot(
        paper_robot, dataclasses.replace(spec, path=dataclasses.replace(spec.path, own_angle_law=False))
    )
    assert [c.loops for c in one.crossings] == [("B3",), ("C",), ("B3",)]
    assert one.max_relative_residual < 1e-12 and np.all(np.isfinite(one.tau))
    np.testing.assert_allclose(one.crossings[1].x[:2], two.crossings[1].x[:2], atol=1e-12)
    assert abs(one.crossings[0].time - two.crossings[0].time) > 0.1


def test_two_laws_on_the_symmetric_3rrr(symmetric):
    """[angle] law = "own" on another robot (examples/symmetric_3rrr_crossing.toml, B2 and B3 at once):
    the condition goes on the angle's law (its acceleration moves the residual more), at T/2, met to
    rounding with finite efforts; det Phi_p changes sign there, and the point's law is today's."""
    spec = load_robot_spec(ROOT / "examples" / "symmetric_3rrr_crossing.toml", 3)
    plan = plan_robot(
        symmetric, dataclasses.replace(spec, path=dataclasses.replace(spec.path, own_angle_law=True))
    )
    (c,) = plan.crossings
    assert c.loops == ("B2", "B3") and c.law == "angle" and c.time == spec.duration / 2
    assert abs(c.relative_residual) < 1e-12 and np.all(np.isfinite(plan.tau))
    assert c.det_sign_before == -c.det_sign_after
    u = plan.time / spec.duration  # the point on today's rest-to-rest law (Eq. 8)
    today = spec.path.points[0] + np.outer(
        u**4 * (35 - 84 * u + 70 * u**2 - 20 * u**3), np.diff(spec.path.points, axis=0)[0]
    )
    np.testing.assert_allclose(plan.x[:, :2], today, atol=1e-14)


def test_rule_today_on_the_symmetric_3rrr(symmetric):
    """[crossing] rule = "today" (the paper planner's five-bar rule on one sigma): the crossing where
    and as fast as today's rest-to-rest law (Case 1) makes it, its acceleration from the condition."""
    spec = load_robot_spec(ROOT / "examples" / "symmetric_3rrr_crossing.toml", 3)
    today = plan_robot(symmetric, dataclasses.replace(spec, crossing_rule="today"))
    case1 = plan_robot(symmetric, dataclasses.replace(spec, method=RobotMethod.POLYNOMIAL))
    rate = plan_robot(symmetric, spec)
    (c,), (c1,) = today.crossings, case1.crossings
    assert c.law == "path" and c.loops == c1.loops == ("B2", "B3")
    assert abs(c.time - c1.time) < 1e-12 and abs(c.speed - c1.speed) < 1e-12 * c1.speed
    assert abs(c.relative_residual) < 1e-12 and np.all(np.isfinite(today.tau))
    assert c.det_sign_before == -c.det_sign_after
    # measured: 0.084 N m against the rate rule's 0.305 N m (its knot at T/2 crosses 4 times slower)
    assert today.peak_effort.max() < 0.5 * rate.peak_effort.max()


@pytest.mark.parametrize(
    "min_speed, message", [(0.0, "runs the task point backwards"), (0.2, "perpendicular to t_s")]
)
def test_rule_today_on_the_scherbot_is_refused(scherbot, min_speed, message):
    """The Scherbot's example under gravity: today's crossing (t = 0.92 s, sigma_d = 1.25/s) with the
    condition's acceleration there leaves a last piece that overshoots and runs back (near 1.34 s);
    and P moves along A1 P A2 there (t_s horizontal, the path vertical): no speed along t_s to ask."""
    spec = load_robot_spec(ROOT / "examples" / "scherbot_crossing.toml", 2)
    with pytest.raises(SingularityError, match=message):
        plan_robot(scherbot, dataclasses.replace(spec, crossing_rule="today", point_min_speed=min_speed))


def test_crossings_are_where_det_phi_p_vanishes_and_concern_loop_b3(paper_robot):
    from decoupled_rrr.singularities import orientation_singularities

    sig = path_crossings(paper_robot, PAPER_PATH)
    phi = math.pi / 2 + 2 * math.pi * sig
    s = orientation_singularities(paper_robot.design, (-0.1, 0.45)).phi  # the paper's closed form
    np.testing.assert_allclose(np.sort(np.mod(phi, 2 * math.pi)), np.sort(s), atol=1e-12)
    plan = plan_robot(paper_robot, RobotPlanSpec(path=PAPER_PATH, duration=1.5, samples=301))
    assert [c.loops for c in plan.crossings] == [("B3",), ("B3",)]


def test_crossing_coefficients_against_finite_differences(scherbot):
    """r(sd, sdd) = g + a sd^2 + c sdd: the residual at random speeds and accelerations is that
    quadratic (the model's own residual, not the coefficients' formula)."""
    from decoupled_rrr.planning.robot_crossings import residual_terms

    path = TaskPath("polyline", np.array([[0.045, 0.07], [0.075, 0.03]]))
    sig = path_crossings(scherbot, path)
    assert len(sig) == 1
    g, a, c = crossing_coefficients(scherbot, path, sig)
    rng = np.random.default_rng(3)
    for sd, sdd in rng.normal(size=(5, 2)):
        r, scale, *_ = residual_terms(scherbot, path, sig, np.array([sd]), np.array([sdd]))
        assert abs(r[0] - (g[0] + a[0] * sd**2 + c[0] * sdd)) < 1e-12 * scale[0]
    assert abs(g[0]) > 1e-3  # gravity has a component along A1 A2 off the symmetric line


def test_scherbot_example_crosses_within_its_2_nm(scherbot):
    spec = load_robot_spec(ROOT / "examples" / "scherbot_crossing.toml", scherbot.dof)
    assert spec.method is RobotMethod.CROSSING
    plan = plan_robot(scherbot, spec)
    assert len(plan.crossings) == 1
    c = plan.crossings[0]
    assert c.loops == ("P",)
    assert c.time == pytest.approx(0.75, abs=1e-15)  # the rule: knots equally spaced in time
    assert c.speed == pytest.approx(c.sigma, rel=1e-12)  # sd = rate (sigma_k - 0), rate 1/s
    assert (c.assembly_before, c.assembly_after) == ("down", "up")
    assert c.det_sign_before == -c.det_sign_after != 0
    assert abs(c.relative_residual) < 1e-12
    assert np.all(np.isfinite(plan.tau)) and np.all(np.isfinite(c.tau))
    np.testing.assert_array_equal(plan.effort_limit, [2.0, 2.0])  # the robot file's
    assert plan.within_limits
    # the peak is of the continuous motion: no sample exceeds it
    assert np.all(np.abs(plan.tau).max(0) <= plan.peak_effort + 1e-12)
    best = plan_robot(scherbot, dataclasses.replace(spec, method=RobotMethod.OPTIMAL))
    assert best.within_limits and best.peak_effort.max() < plan.peak_effort.max()
    assert abs(best.crossings[0].relative_residual) < 1e-12


def test_scherbot_example_within_bordalba_limit(scherbot):
    spec = load_robot_spec(ROOT / "examples" / "scherbot_crossing_1p4.toml", scherbot.dof)
    assert spec.method is RobotMethod.OPTIMAL and spec.norm == 64
    plan = plan_robot(scherbot, spec)
    c = plan.crossings[0]
    assert (c.assembly_before, c.assembly_after) == ("down", "up")
    assert abs(c.relative_residual) < 1e-12
    np.testing.assert_array_equal(plan.effort_limit, [1.4, 1.4])
    assert plan.within_limits and np.all(plan.peak_effort <= 1.4)
    # the paper planner's surrogate (norm 8) is blunter here: a higher peak
    blunt = plan_robot(scherbot, dataclasses.replace(spec, norm=8.0))
    assert blunt.peak_effort.max() > plan.peak_effort.max()


def test_scherbot_crossing_rule_refused_where_it_runs_backwards(scherbot):
    spec = RobotPlanSpec(
        path=TaskPath("polyline", np.array([[0.06, 0.075], [0.06, 0.036]])), duration=1.5, samples=301
    )
    with pytest.raises(SingularityError, match="runs backwards along the path"):
        plan_robot(scherbot, spec)


@pytest.mark.parametrize("method", ["crossing", "optimal"])
def test_symmetric_3rrr_example(symmetric, method):
    spec = load_robot_spec(ROOT / "examples" / "symmetric_3rrr_crossing.toml", symmetric.dof)
    plan = plan_robot(symmetric, dataclasses.replace(spec, method=RobotMethod(method)))
    assert len(plan.crossings) == 1
    c = plan.crossings[0]
    assert c.det_sign_before == -c.det_sign_after != 0  # the direct geometry's branch changes
    assert abs(c.relative_residual) < 1e-12
    assert np.all(np.isfinite(plan.tau)) and plan.within_limits
    assert abs(math.degrees(c.x[2]) - 41) < 1  # near phi = 41 deg


def test_optimal_lowers_the_peak_of_the_crossing_rule(symmetric):
    spec = load_robot_spec(ROOT / "examples" / "symmetric_3rrr_crossing.toml", symmetric.dof)
    rule = plan_robot(symmetric, spec)
    best = plan_robot(symmetric, dataclasses.replace(spec, method=RobotMethod.OPTIMAL))
    assert best.peak_effort.max() < rule.peak_effort.max()


def test_summary_is_json(scherbot):
    import json

    spec = RobotPlanSpec(
        path=TaskPath("polyline", np.array([[0.06, 0.07], [0.06, 0.03]])), duration=1.5, samples=201
    )
    s = json.loads(json.dumps(plan_robot(scherbot, spec).summary()))
    assert s["robot"] == "scherbot" and s["crossings"][0]["kind"] == "loop P"
    assert s["crossings"][0]["assembly_after"] == "up"


def _write(tmp_path, text):
    p = tmp_path / "spec.toml"
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    "text, dof, message",
    [
        ("duration = 1\n[path]\nkind = 'spiral'\n", 2, "path.kind must be one of"),
        ("duration = 1\n[path]\nkind = 'segment'\nstart = [0, 0]\nend = [0, 0]\n", 2, "path.end repeats"),
        (
            "duration = 1\n[path]\nkind = 'segment'\nstart = [0, 0]\nend = [0, 1]\n",
            3,
            "angle is missing: a 3-DOF robot",
        ),
        (
            "duration = 1\n[path]\nkind = 'fixed'\npoint = [0, 0]\n[angle]\nstart_deg = 0\nturns = 1\n",
            2,
            "3-DOF",
        ),
        ("duration = -1\n[path]\nkind = 'fixed'\npoint = [0, 0]\n", 3, "duration"),
        ("duration = 1\nmethod = 'fast'\n[path]\nkind = 'fixed'\npoint = [0, 0]\n", 3, "method must be"),
        (
            "duration = 1\n[path]\nkind = 'fixed'\npoint = [0, 0]\nradius = 1\n",
            3,
            "path.radius does not apply",
        ),
        (
            "duration = 1\n[path]\nkind = 'fixed'\npoint = [0, 0]\n[angle]\nstart = 0\nturns = 1\n",
            3,
            "no unit",
        ),
        (
            "duration = 1\n[path]\nkind = 'segment'\nstart = [0, 0]\nend = [0, 1]\n[paths]\n",
            2,
            "unknown section",
        ),
        (
            "duration = 1\n[path]\nkind = 'fixed'\npoint = [0, 0]\n[angle]\nstart_deg = 0\nturns = 1\n"
            "law = 'apart'\n",
            3,
            "angle.law must be 'path' or 'own'",
        ),
        (
            "duration = 1\nmethod = 'optimal'\n[path]\nkind = 'fixed'\npoint = [0, 0]\n[angle]\n"
            "start_deg = 0\nturns = 1\nlaw = 'own'\n",
            3,
            "angle.law = 'own' is planned with method",
        ),
        (
            "duration = 1\n[path]\nkind = 'fixed'\npoint = [0, 0]\n[angle]\nstart_deg = 0\nturns = 1\n"
            "[crossing]\npoint_min_speed = 0.2\n",
            3,
            "crossing.point_min_speed applies with crossing.rule = 'today'",
        ),
        (
            "duration = 1\n[path]\nkind = 'fixed'\npoint = [0, 0]\n[angle]\nstart_deg = 0\nturns = 1\n"
            "[crossing]\nrule = 'fast'\n",
            3,
            "crossing.rule must be 'rate' or 'today'",
        ),
        (
            "duration = 1\n[path]\nkind = 'fixed'\npoint = [0, 0]\n[angle]\nstart_deg = 0\nturns = 1\n"
            "law = 'own'\n[crossing]\nrule = 'today'\n",
            3,
            "crossing.rule does not apply with \\[angle\\] law = 'own'",
        ),
    ],
)
def test_bad_spec_names_key_and_file(tmp_path, text, dof, message):
    p = _write(tmp_path, text)
    with pytest.raises(InputError, match=message) as e:
        load_robot_spec(p, dof)
    assert str(p) in str(e.value)


def test_path_off_the_workspace_is_refused(scherbot):
    spec = RobotPlanSpec(path=TaskPath("polyline", np.array([[0.06, 0.07], [0.06, 0.6]])), duration=1.0)
    with pytest.raises(InputError, match="leaves the workspace"):
        plan_robot(scherbot, spec)


def test_wrong_dof_is_refused(scherbot):
    with pytest.raises(InputError, match="remove \\[angle\\]"):
        plan_robot(scherbot, RobotPlanSpec(path=PAPER_PATH, duration=1.0))


def _cli(*args):
    import os
    import shutil
    import subprocess
    import sys

    exe = shutil.which("decoupled-rrr", path=str(Path(sys.executable).parent)) or "decoupled-rrr"
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    return subprocess.run([exe, *map(str, args)], capture_output=True, text=True, env=env, timeout=300)


def test_cli_plan_robot_writes_the_folder(tmp_path, scherbot):
    import csv
    import json

    out = tmp_path / "plan"
    spec = ROOT / "examples" / "scherbot_crossing.toml"
    r = _cli("plan", "--robot", ROBOTS / "scherbot.toml", "--spec", spec, "--output", out)
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.iterdir()) == [
        "robot.toml",
        "spec.toml",
        "summary.json",
        "trajectory.csv",
    ]
    assert (out / "robot.toml").read_text() == (ROBOTS / "scherbot.toml").read_text()
    assert (out / "spec.toml").read_text() == spec.read_text()
    s = json.loads((out / "summary.json").read_text())
    assert s["kind"] == "robot plan" and s["robot"] == "scherbot" and s["within_limits"]
    assert [c["kind"] for c in s["crossings"]] == ["loop P"]
    with open(out / "trajectory.csv", newline="") as f:
        rows = list(csv.reader(f))
    from decoupled_rrr.formats.robot_csv import input_columns, jerk_columns, output_columns

    # the layout of torques --robot's output, which simulate --robot --plan reads
    assert tuple(rows[0]) == input_columns(scherbot) + jerk_columns(scherbot) + output_columns(scherbot)
    # the CSV holds the library's plan
    plan = plan_robot(scherbot, load_robot_spec(spec, 2))
    tau = np.array([[float(v) for v in row[-3:-1]] for row in rows[1:]])
    np.testing.assert_array_equal(tau, plan.tau)
    assert all(row[-1] == "1" for row in rows[1:])
    assert s["peak_effort"] == pytest.approx(plan.peak_effort.tolist(), rel=1e-12)


def test_cli_plan_robot_needs_a_spec(tmp_path):
    r = _cli("plan", "--robot", ROBOTS / "scherbot.toml", "--output", tmp_path / "p")
    assert r.returncode == 2 and "--robot FILE needs --spec" in r.stderr
    assert not (tmp_path / "p").exists()


def test_cli_plan_robot_over_its_limit_exits_3(tmp_path):
    spec = _write(
        tmp_path,
        "method = 'crossing'\nduration = 1.5\nsamples = 301\n[path]\nkind = 'segment'\n"
        "start = [0.06, 0.07]\nend = [0.06, 0.03]\n[limits]\neffort = [1.0, 1.0]\n",
    )
    r = _cli("plan", "--robot", ROBOTS / "scherbot.toml", "--spec", spec, "--output", tmp_path / "p")
    assert r.returncode == 3 and f"limit broken: limits.effort[0] = 1 N m in {spec}: peak |tau1|" in r.stderr
    assert (tmp_path / "p" / "summary.json").is_file()
    # each broken limit of summary.json, one line each, naming its key and file
    s = json.loads((tmp_path / "p" / "summary.json").read_text())
    want = [
        f"decoupled-rrr plan: limit broken: limits.effort[{i - 1}] = {cap:g} N m in {spec}: "
        f"peak |tau{i}| = {v:.4g} N m"
        for i, (v, cap) in enumerate(zip(s["peak_effort"], s["effort_limit"], strict=True), 1)
        if cap is not None and v > cap
    ]
    assert want and r.stderr.splitlines() == want


# --- MuJoCo: the plans' torques on the ideal robot make the planned crossings --------------------------
EXAMPLES = [
    ("scherbot", "scherbot_crossing", "crossing", (200.0, 5.0)),
    ("scherbot", "scherbot_crossing", "optimal", (200.0, 5.0)),
    ("scherbot", "scherbot_crossing_1p4", "optimal", (200.0, 5.0)),
    ("scherbot", "scherbot_crossing_1p4", "optimal", None),  # open loop: measured 3e-8 m over 1.5 s
    ("symmetric_3rrr", "symmetric_3rrr_crossing", "crossing", None),
    ("symmetric_3rrr", "symmetric_3rrr_crossing", "optimal", None),
    ("decoupled_3rrr", "decoupled_3rrr_fivebar_crossing", "crossing", None),  # two laws ([angle] law = "own")
]


@pytest.mark.slow
@pytest.mark.parametrize("robot_name, example, method, feedback", EXAMPLES)
def test_mujoco_makes_the_planned_crossings(robot_name, example, method, feedback):
    """simulate_robot driven by the plan's efforts (plus the stated joint PD, 200 N m/rad and
    5 N m s/rad, for the five-bar under gravity, whose modes diverge from rounding; the horizontal
    3-RRR by the efforts alone) tracks the task within 1e-4 (m, rad) and ends in the planned branch:
    det Phi_p of the configuration MuJoCo reached has the sign planned after the crossing, and the
    actuated joints MuJoCo reached are that configuration's."""
    pytest.importorskip("mujoco")
    from decoupled_rrr.planning.robot_crossings import signed_type2
    from decoupled_rrr.simulation.robot_run import simulate_robot

    robot = load_robot(ROBOTS / f"{robot_name}.toml")
    spec = load_robot_spec(ROOT / "examples" / f"{example}.toml", robot.dof)
    plan = plan_robot(robot, dataclasses.replace(spec, method=RobotMethod(method)))
    dt = 2e-4
    h = dt / 2
    n = math.floor(spec.duration / dt + 1e-9)
    t = h * np.arange(2 * n + 2)
    # the plan's exact law at MuJoCo's half steps (simulate_robot's efforts are computed there), offset
    # by h/3 so that no half step falls exactly on a crossing instant (simulate_robot takes no jerk; h/7
    # where h/3 does: the paper robot's T/3 = 6667 h - h/3 to rounding)
    tc = np.array([c.time for c in plan.crossings])
    off = next(o for o in (h / 3, h / 7) if np.abs((t - o)[:, None] - tc[None, :]).min() > 1e-9)
    X = plan.task_motion(t - off)
    sim = simulate_robot(robot, t, X[0], X[1], X[2], feedback=feedback, dt=dt)
    assert sim.completed
    assert np.nanmax(np.abs(sim.x - sim.x_planned)) < 1e-4
    first, last = plan.crossings[0], plan.crossings[-1]
    assert np.sign(signed_type2(robot, sim.x[:1]))[0] == first.det_sign_before
    assert np.sign(signed_type2(robot, sim.x[-1:]))[0] == last.det_sign_after
    q_end = robot.model.inverse_geometry(sim.x[-1:])[0][robot.model.tree.actuated]
    np.testing.assert_allclose(sim.q_a[-1], q_end, atol=1e-3)
    if robot_name == "scherbot":  # the direct geometry in the planned assembly mode gives the pose reached
        _, x_end = robot.direct_geometry(sim.q_a[-1], assembly=last.assembly_after)
        np.testing.assert_allclose(x_end, sim.x[-1], atol=1e-6)


@pytest.mark.parametrize("example", ["scherbot_crossing", "scherbot_crossing_1p4", "symmetric_3rrr_crossing"])
def test_peak_is_the_continuous_motions(example):
    """The peak search (refinement around the samples' maxima) against 2e5 samples of the motion
    (every one but the crossing instants, where the limit is the plan's own sample)."""
    name = example.split("_crossing")[0]
    robot = load_robot(ROBOTS / f"{name}.toml")
    plan = plan_robot(robot, load_robot_spec(ROOT / "examples" / f"{example}.toml", robot.dof))
    t = np.linspace(0.0, plan.spec.duration, 200_001)
    t = t[np.min(np.abs(t[:, None] - [c.time for c in plan.crossings]), axis=1) > 1e-7]
    X = plan.task_motion(t)
    dense = np.abs(robot.inverse_dynamics(X[0], X[1], X[2]).tau).max(0)
    dense = np.maximum(dense, np.abs([c.tau for c in plan.crossings]).max(0))
    assert np.all(plan.peak_effort >= dense * (1 - 1e-9))
    np.testing.assert_allclose(plan.peak_effort, dense, rtol=1e-6)


@pytest.mark.parametrize(
    "path",
    [
        TaskPath(
            "circle",
            np.zeros((0, 2)),
            center=(0.01, -0.02),
            radius=0.03,
            start_angle=0.4,
            arc=-2.0,
            phi_start=0.3,
            phi_delta=1.2,
        ),
        TaskPath("polyline", np.array([[0.0, 0.0], [0.1, 0.05], [0.1, 0.2]])),
    ],
)
def test_path_derivatives_against_finite_differences(path):
    sigma = np.array([0.13, 0.41, 0.77])  # off the polyline's vertex (sigma = 0.4271)
    X = path.evaluate(sigma)
    h = 1e-6
    for k in range(4):
        fd = (path.evaluate(sigma + h)[k] - path.evaluate(sigma - h)[k]) / (2 * h)
        np.testing.assert_allclose(X[k + 1], fd, atol=1e-7 * max(1.0, np.abs(X[k + 1]).max()))


def test_polyline_rests_at_its_vertex_and_crosses(scherbot):
    pts = np.array([[0.055, 0.08], [0.06, 0.06], [0.06, 0.03]])
    plan = plan_robot(scherbot, RobotPlanSpec(path=TaskPath("polyline", pts), duration=2.0, samples=801))
    np.testing.assert_allclose(plan.law.knots, [0, 2 / 3, 4 / 3, 2], atol=1e-15)  # vertex, crossing
    k = np.argmin(np.abs(plan.time - 2 / 3))
    np.testing.assert_allclose(plan.x[k], pts[1], atol=1e-15)
    assert np.all(plan.xd[k] == 0) and np.all(plan.xdd[k] == 0)  # at rest at the vertex
    c = plan.crossings[0]
    assert c.time == pytest.approx(4 / 3, abs=1e-15)
    # the rule: sd = rate (sigma_k - sigma of the vertex before)
    s_vertex = TaskPath("polyline", pts).vertices()[0]
    assert c.speed == pytest.approx(c.sigma - s_vertex, rel=1e-12)
    assert (c.assembly_before, c.assembly_after) == ("down", "up") and abs(c.relative_residual) < 1e-12


def test_circle_path_of_the_symmetric_3rrr(symmetric):
    path = TaskPath(
        "circle",
        np.zeros((0, 2)),
        center=(0.0, 0.0),
        radius=0.01,
        start_angle=0.0,
        arc=math.pi,
        phi_start=0.0,
        phi_delta=math.radians(80),
    )
    plan = plan_robot(symmetric, RobotPlanSpec(path=path, duration=1.0, samples=601))
    assert len(plan.crossings) == 1 and abs(plan.crossings[0].relative_residual) < 1e-12
    np.testing.assert_allclose(plan.x[-1], [-0.01, 0.0, math.radians(80)], atol=1e-15)
    assert np.all(np.isfinite(plan.tau)) and plan.within_limits


def test_cli_plan_robot_and_design_exclude_each_other(tmp_path):
    spec = ROOT / "examples" / "scherbot_crossing.toml"
    r = _cli(
        "plan",
        "--robot",
        ROBOTS / "scherbot.toml",
        "--design",
        spec,
        "--spec",
        spec,
        "--output",
        tmp_path / "p",
    )
    assert r.returncode == 2 and "not both" in r.stderr


def test_spec_names_its_robot(tmp_path):
    spec = load_robot_spec(ROOT / "examples" / "symmetric_3rrr_crossing.toml", 3)
    assert Path(spec.robot_file).resolve() == (ROBOTS / "symmetric_3rrr.toml").resolve()
    bad = _write(tmp_path, "robot = 'nowhere.toml'\nduration = 1\n[path]\nkind = 'fixed'\npoint = [0, 0]\n")
    with pytest.raises(InputError, match="robot names .*nowhere.toml, which is not a file"):
        load_robot_spec(bad, 3)


def test_test_units_example_round_trip_for_robot_specs(tmp_path, symmetric):
    """The examples' degrees (test_units checks the paper's specs): the robot spec in radians plans
    the same task."""
    import re

    src = ROOT / "examples" / "symmetric_3rrr_crossing.toml"
    text = src.read_text().replace('robot = "robots/', f'robot = "{ROBOTS}/')
    rad = re.sub(
        r"(?m)^(\s*)(start|end)_deg\s*=\s*([-+0-9.eE]+)",
        lambda m: f"{m[1]}{m[2]}_rad = {math.radians(float(m[3]))!r}",
        text,
    )
    assert rad != text
    (tmp_path / "rad.toml").write_text(rad)
    a, b = load_robot_spec(src, 3), load_robot_spec(tmp_path / "rad.toml", 3)
    assert a.path.phi_start == b.path.phi_start
    assert a.path.phi_delta == pytest.approx(b.path.phi_delta, rel=1e-15)


def test_optimal_is_never_worse_than_the_crossing_rule(scherbot):
    """With the paper planner's surrogate (norm 8) the optimiser's law has a higher peak than the
    stated rule's on this gravity-held motion: the optimal method keeps the rule's, and says so."""
    spec = load_robot_spec(ROOT / "examples" / "scherbot_crossing.toml", scherbot.dof)
    rule = plan_robot(scherbot, spec)
    blunt = plan_robot(scherbot, dataclasses.replace(spec, method=RobotMethod.OPTIMAL, norm=8.0))
    assert blunt.optimiser["kept"].startswith("crossing rule")
    np.testing.assert_array_equal(blunt.peak_effort, rule.peak_effort)
    np.testing.assert_array_equal(blunt.law.knots, rule.law.knots)
    sharp = plan_robot(scherbot, dataclasses.replace(spec, method=RobotMethod.OPTIMAL))
    assert sharp.optimiser["kept"] == "optimiser" and sharp.peak_effort.max() < rule.peak_effort.max()
