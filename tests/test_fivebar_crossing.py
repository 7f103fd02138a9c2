"""Planning C's path through the five-bar's Type 2 singularity (issue 14).

On the paper's robot, C moves along the segment (0.05, 0.25) -> (0.05, 0.12) m, which meets the
five-bar's singularity curve (A1, C, A2 aligned) once, near y = 0.175 m; phi is fixed or makes one
turn (two crossings of leg 3's orientation singularity besides), by the crossing and the optimal
methods. Independent checks: the five-bar sine and A t_s from the geometry and kinematics, the
torques from ``inverse_dynamics`` on a grid refined to 1e-6 s around the instant, the plain law's
torque pole measured by its log-log slope, and MuJoCo driven by the torques alone.

Measured (paper's robot, 2 s, crossing method): the five-bar crossing at t = 1.0732 s, C = (0.05,
0.17464) m; peak |tau| 0.31 N m with phi fixed, 15.3 N m with phi turning (optimal: 0.30 and
1.96 N m); the plain law's |tau| is 2.7e4 N m (phi fixed) and 3.7e5 N m (turning) at 1 us from the
instant; MuJoCo tracks C to ~2e-7 m and mu flips at the planned instant (to the 2e-4 s step).
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from decoupled_rrr.design import PAPER_DESIGN
from decoupled_rrr.dynamics import inverse_dynamics
from decoupled_rrr.errors import InputError, SingularityError, SingularityWarning
from decoupled_rrr.geometry import inverse_geometry
from decoupled_rrr.kinematics import kinematic_matrices
from decoupled_rrr.planning import CPath, MotionSpec, plan_motion
from decoupled_rrr.planning.fivebar import fivebar_sine
from decoupled_rrr.planning.laws import Motion

ROOT = Path(__file__).resolve().parents[1]
SEGMENT = [(0.05, 0.25), (0.05, 0.12)]
T = 2.0
CASES = [(0.0, "crossing"), (0.0, "optimal"), (1.0, "crossing"), (1.0, "optimal")]


def spec(turns, method, **kw):
    path = CPath(kind="polyline", points=SEGMENT, duration=T)
    return MotionSpec(path=path, turns=turns, duration=T, method=method, samples=801, max_iter=40, **kw)


class _Plans(dict):
    """The plans of CASES, each planned when first asked for (the optimal ones take seconds)."""

    def __missing__(self, case):
        self[case] = plan_motion(PAPER_DESIGN, spec(*case))
        return self[case]


@pytest.fixture(scope="module")
def plans():
    return _Plans()


def five_bar(plan):
    return [c for c in plan.crossings if c.kind == "five-bar"]


def torque_near(plan, t_s, motion=None, exponents=(-6, -2)):
    """|tau| (max over actuators) at t_s +- delta, delta from 1e-6 s (shape (2, n)), and delta."""
    delta = np.logspace(*exponents, 41)
    t = np.concatenate([t_s - delta[::-1], t_s + delta])
    tr = (plan.motion if motion is None else motion).evaluate(t)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SingularityWarning)
        tau = np.abs(inverse_dynamics(PAPER_DESIGN, tr.x, tr.xd, tr.xdd, xddd=tr.xddd).tau).max(-1)
    return np.stack([tau[: len(delta)][::-1], tau[len(delta) :]]), delta


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=[f"{m}-{t:g}turn" for t, m in CASES])
def test_every_crossing_is_found_and_meets_its_condition(plans, case):
    plan = plans[case]
    five = five_bar(plan)
    assert len(five) == 1 and len(plan.crossings) == 1 + 2 * int(case[0])
    c = five[0]
    # on the curve (an independent evaluation of the five-bar sine), near y = 0.175 m, mu +1 -> -1
    assert abs(float(fivebar_sine(PAPER_DESIGN, c.pose[:2]))) < 1e-9
    assert c.pose[0] == pytest.approx(0.05, abs=1e-12) and c.pose[1] == pytest.approx(0.175, abs=2e-3)
    assert c.modes == (1, -1)
    # t_s spans ker A there, and the residual of every crossing is below 1e-9
    A, _ = kinematic_matrices(PAPER_DESIGN, c.pose)
    assert np.abs(A @ c.t_s).max() < 1e-9 * np.abs(A).max()
    assert max(abs(k.residual) for k in plan.crossings) <= 1e-9
    assert plan.max_condition_residual <= 1e-9
    # the speed along t_s is n . v_C (n the unit C part of t_s), nonzero: C crosses the curve
    xd = plan.motion.evaluate([c.time]).xd[0]
    assert c.speed == pytest.approx(float(c.t_s[:2] @ xd[:2]), rel=1e-12) and abs(c.speed) > 1e-3
    assert np.isfinite(plan.dynamics.tau).all() and not plan.unbounded
    times = [k.time for k in plan.crossings]
    assert times == sorted(times)
    assert [k.time for k in plan.crossings if k.kind == "leg 3"] == pytest.approx(plan.singular_times, abs=0)


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=[f"{m}-{t:g}turn" for t, m in CASES])
def test_torque_stays_bounded_on_a_grid_refined_to_a_microsecond(plans, case):
    plan = plans[case]
    peak = plan.peak_tau.max()
    for c in five_bar(plan):
        tau, _ = torque_near(plan, c.time)
        assert tau.max() <= 2 * peak, (tau.max(), peak)
        # the sample at the instant holds the finite limit, continuous with its neighbours
        k = int(np.searchsorted(plan.trajectory.time, c.time))
        assert plan.trajectory.time[k] == c.time
        assert np.abs(plan.dynamics.tau[k]).max() == pytest.approx(tau[:, 0].max(), rel=1e-3, abs=1e-6)


@pytest.mark.parametrize("turns", [0.0, 1.0])
def test_the_plain_law_has_a_simple_pole_at_the_crossing(plans, turns):
    # the same path with today's law (C's rest-to-rest Eq. 8 law, phi's law unchanged)
    plan = plans[(turns, "crossing")]
    plain = Motion(plan.spec.path, plan.motion.phi)
    c = five_bar(plan)[0]
    tau, delta = torque_near(plan, c.time, plain, exponents=(-6, -3))
    for side in tau:
        slope = np.polyfit(np.log(delta), np.log(side), 1)[0]
        assert slope == pytest.approx(-1.0, abs=0.05), slope
    assert tau.min() > 20 * plan.peak_tau.max()  # and the shaped law is far below it


@pytest.mark.slow
def test_the_optimiser_chooses_the_five_bar_instant_and_speed(plans):
    plan = plans[(1.0, "optimal")]
    info = plan.optimiser
    assert len(info["fivebar_times"]) == 1 and len(info["fivebar_speeds"]) == 1
    assert five_bar(plan)[0].time == pytest.approx(info["fivebar_times"][0], abs=1e-9)
    # it lowers the peak of the crossing plan of the same motion (its own grid's report), a lot
    assert plan.peak_tau.max() < 0.5 * max(info["crossing_plan_peak_tau"])
    assert plan.peak_tau.max() < plans[(1.0, "crossing")].peak_tau.max()


def test_shaped_law_is_c3_and_its_derivatives_are_consistent(plans):
    motion = plans[(1.0, "crossing")].motion
    law = motion.path.law
    # continuity of s and its first three derivatives at every knot (left and right limits)
    for k in law.knots[1:-1]:
        left, right = law.evaluate([k - 1e-10]), law.evaluate([k + 1e-10])
        assert np.allclose(left, right, rtol=1e-6, atol=1e-6)
    # C's velocity and acceleration against central differences of its position
    rng = np.random.default_rng(14)
    t = rng.uniform(0.05, 1.95, 20)
    h = 1e-5
    d = motion.path.evaluate(t)
    fd1 = (motion.path.evaluate(t + h)[0] - motion.path.evaluate(t - h)[0]) / (2 * h)
    fd2 = (motion.path.evaluate(t + h)[1] - motion.path.evaluate(t - h)[1]) / (2 * h)
    assert np.allclose(d[1], fd1, atol=1e-7) and np.allclose(d[2], fd2, atol=1e-6)
    # C stays on the segment and moves one way
    assert np.allclose(d[0][:, 0], 0.05) and np.all(law.poly(np.linspace(0, T, 2001), 1) >= -1e-12)


@pytest.mark.slow
@pytest.mark.parametrize(
    "case",
    [(0.0, "crossing"), (1.0, "crossing"), (1.0, "optimal")],
    ids=["crossing-0turn", "crossing-1turn", "optimal-1turn"],
)
def test_mujoco_driven_by_the_torques_alone_crosses_and_flips_the_five_bar(plans, case):
    sim = pytest.importorskip("decoupled_rrr.simulation")
    pytest.importorskip("mujoco")
    plan = plans[case]
    r = sim.simulate(plan.design, plan.trajectory, plan.dynamics.tau)
    err = np.hypot(*(r.C - plan.motion.pose(r.time)[:, :2]).T)
    assert err.max() <= 1e-3, err.max()
    # the five-bar's assembly mode from the simulated joints: det5 = cross(C - A1, C - A2)
    d = plan.design
    A = d.base[None, :2] + np.asarray(d.L1)[None, :2, None] * np.stack(
        [np.cos(r.q[:, :2]), np.sin(r.q[:, :2])], -1
    )
    u = r.C[:, None, :] - A
    det5 = u[:, 0, 0] * u[:, 1, 1] - u[:, 0, 1] * u[:, 1, 0]
    flips = np.nonzero(np.sign(det5[1:]) != np.sign(det5[:-1]))[0]
    assert len(flips) == 1 and det5[0] > 0 > det5[-1]
    assert r.time[flips[0] + 1] == pytest.approx(five_bar(plan)[0].time, abs=2e-3)


def test_summary_lists_every_crossing_and_the_example_plans(tmp_path):
    exe = shutil.which("decoupled-rrr", path=str(Path(sys.executable).parent)) or "decoupled-rrr"
    p = subprocess.run(
        [exe, "plan", "--spec", str(ROOT / "examples" / "fivebar_crossing.toml"), "--output", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0, p.stderr
    s = json.loads((tmp_path / "summary.json").read_text())
    kinds = [c["kind"] for c in s["crossings"]]
    assert sorted(kinds) == ["five-bar", "leg 3", "leg 3"] and not s["unbounded"]
    for c in s["crossings"]:
        assert set(c) >= {"kind", "time", "pose", "t_s", "speed", "residual"} and abs(c["residual"]) <= 1e-9
    # the leg-3 entries agree with the existing keys
    assert [c["time"] for c in s["crossings"] if c["kind"] == "leg 3"] == pytest.approx(s["singular_times"])


def test_phi_fixed_needs_a_moving_c_and_coinciding_crossings_are_refused(plans):
    with pytest.raises(InputError, match="turns must be non-zero when C is fixed"):
        MotionSpec(turns=0)
    t_f = five_bar(plans[(1.0, "crossing")])[0].time
    with pytest.raises(SingularityError, match="falls on leg 3's crossing"):
        plan_motion(PAPER_DESIGN, spec(1.0, "crossing", crossing_times=(t_f, 1.6)))


def test_a_path_that_starts_on_the_singularity_is_refused_with_where():
    path = CPath(kind="polyline", points=[point_on_curve(), (0.05, 0.25)], duration=T)
    with pytest.raises(SingularityError, match="starts on the five-bar's Type 2 singularity.*higher-order"):
        plan_motion(PAPER_DESIGN, MotionSpec(path=path, turns=0.0, duration=T, samples=801))


def test_workspace_regions_and_figure(plans):
    pytest.importorskip("matplotlib")
    from matplotlib.figure import Figure

    from decoupled_rrr.figures.workspace import draw_workspace, workspace_regions

    x = np.linspace(-0.65, 0.75, 141)
    y = np.linspace(-0.70, 0.70, 141)
    w = workspace_regions(PAPER_DESIGN, x, y, (-0.1, 0.45))
    # without crossing C keeps the start's mode; crossing adds the other mode's region
    assert set(np.unique(w.mu[w.today])) == {1}
    assert set(np.unique(w.mu[w.by_crossing])) == {-1, 1} and np.all(w.by_crossing[w.today])
    assert (w.mu[w.by_crossing] == -1).sum() > 200  # measured 336 cells of 1 cm^2
    # the example segment's end is reached only by crossing, and the platform turns fully there
    j, i = np.argmin(np.abs(y - 0.12)), np.argmin(np.abs(x - 0.05))
    assert w.by_crossing[j, i] and not w.today[j, i] and w.full_rotation[j, i]
    # an independent check of mu: the sign of cross(C - A1, C - A2) from the inverse geometry
    X, Y = np.meshgrid(x, y)
    pts = np.stack([X[w.mu != 0], Y[w.mu != 0], np.zeros((w.mu != 0).sum())], -1)
    jn = inverse_geometry(PAPER_DESIGN, pts, mask=True)
    u = pts[:, None, :2] - jn.A[:, :2]
    det5 = u[:, 0, 0] * u[:, 1, 1] - u[:, 0, 1] * u[:, 1, 0]
    assert np.all(np.sign(det5) == w.mu[w.mu != 0])
    ax = Figure().add_subplot()
    plan = plans[(1.0, "crossing")]
    art = draw_workspace(ax, PAPER_DESIGN, w, plan=plan)
    assert np.array_equal(art["regions"] > 0, w.by_crossing)
    assert np.allclose(art["path"].get_xydata(), plan.trajectory.x[:, :2])
    assert np.allclose(art["crossings"].get_xydata(), [five_bar(plan)[0].pose[:2]])
    # the report's figure (fig_workspace): its legend below the map, over no cell (issue 26)
    from legend_check import legends_over_data

    from decoupled_rrr.figures.workspace import workspace_figure

    fig, _ = workspace_figure(PAPER_DESIGN, (-0.1, 0.45), plan=plan, grid=(x, y))
    assert len(fig.legends) == 1 and legends_over_data(fig) == []


def point_on_curve():
    """The point of the segment x = 0.05 m on the five-bar's singularity curve, by bisection."""
    lo, hi = 0.17, 0.18
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if fivebar_sine(PAPER_DESIGN, (0.05, mid)) > 0 else (mid, hi)
    return np.array([0.05, 0.5 * (lo + hi)])


@pytest.mark.parametrize("leave", [True, False], ids=["stop-and-leave", "touch-and-return"])
def test_a_stop_on_the_singularity_is_planned_along_its_one_direction(leave):
    # The higher-order case: C rests on the curve (phi fixed), det5 ~ u^4 on the Eq. 8 rests, and
    # t_s^T w_p ~ k(e) s'' with k(e) = t_s^T w_p at rest for the acceleration (e, 0): bounded only
    # along e* with k(e*) = 0 (then |tau| ~ u^2); across it |tau| ~ 1/u^2.
    from decoupled_rrr.planning.fivebar import stop_direction

    Xf, phi0 = point_on_curve(), np.pi / 2
    e = stop_direction(PAPER_DESIGN, np.r_[Xf, phi0])
    pts = [Xf - 0.05 * e, Xf, Xf + 0.05 * e if leave else Xf - 0.05 * e]
    plan = plan_motion(
        PAPER_DESIGN,
        MotionSpec(
            path=CPath(kind="polyline", points=pts, duration=T),
            turns=0.0,
            phi_start=phi0,
            duration=T,
            samples=801,
        ),
    )
    assert not plan.unbounded and np.isfinite(plan.dynamics.tau).all()
    stop = five_bar(plan)[0]
    assert stop.time == pytest.approx(1.0, abs=1e-12) and stop.speed == 0.0 and stop.residual == 0.0
    assert stop.modes == ((1, -1) if leave else (1, 1))
    if leave:  # the line along e* meets the curve again, a crossing at speed, shaped as usual
        assert len(five_bar(plan)) == 2 and abs(five_bar(plan)[1].speed) > 1e-3
    delta = np.logspace(-3, -1.5, 11)  # from 1 ms out: C 2e-12 m from the stop, |sin| ~ 1e-12 < SINGULAR_SINE
    slopes = {}
    across = np.array([0.0, -1.0])
    plain = Motion(
        CPath(kind="polyline", points=[Xf - 0.05 * across, Xf, Xf + 0.05 * across], duration=T),
        plan.motion.phi,
    )
    for name, motion in (("e*", plan.motion), ("across", plain)):
        tr = motion.evaluate(np.concatenate([1.0 - delta[::-1], 1.0 + delta]))
        tau = np.abs(inverse_dynamics(PAPER_DESIGN, tr.x, tr.xd, tr.xdd, xddd=tr.xddd).tau).max(-1)
        slopes[name] = [np.polyfit(np.log(delta), np.log(side), 1)[0] for side in (tau[:11][::-1], tau[11:])]
        if name == "e*":
            assert tau.max() <= 2 * plan.peak_tau.max()
    assert slopes["e*"] == pytest.approx([2.0, 2.0], abs=0.1) and slopes["across"] == pytest.approx(
        [-2.0, -2.0], abs=0.1
    )
    # the planner refuses the stop across the curve, naming the direction that works
    with pytest.raises(SingularityError, match=r"unless C moves along \+-\(-0\.98"):
        plan_motion(
            PAPER_DESIGN, MotionSpec(path=plain.path, turns=0.0, phi_start=phi0, duration=T, samples=801)
        )
    with pytest.raises(SingularityError, match="only with phi at rest"):
        plan_motion(
            PAPER_DESIGN,
            MotionSpec(
                path=CPath(kind="polyline", points=pts, duration=T), turns=1.0, duration=T, samples=801
            ),
        )


@pytest.mark.parametrize("turns", [0.0, -1.0])
def test_a_circular_path_crosses_too(turns):
    # an arc across the curve (its tangent turns along it: C's acceleration has a normal part)
    path = CPath(
        kind="circle", center=(0.05, 0.175), radius=0.03, start_angle=np.pi / 2, arc=np.pi, duration=3.0
    )
    plan = plan_motion(PAPER_DESIGN, MotionSpec(path=path, turns=turns, duration=3.0, samples=1201))
    five = five_bar(plan)
    assert len(five) == 1 and five[0].modes == (1, -1) and len(plan.crossings) == 1 + 2 * int(abs(turns))
    assert max(abs(c.residual) for c in plan.crossings) <= 1e-9
    assert abs(float(fivebar_sine(PAPER_DESIGN, five[0].pose[:2]))) < 1e-9
    assert np.hypot(*(five[0].pose[:2] - path.center)) == pytest.approx(path.radius, rel=1e-12)
    tau, _ = torque_near(plan, five[0].time)
    assert tau.max() <= 2 * plan.peak_tau.max()


# --------------------------------------------------------------------------------------------
# crossing on every perturbed robot (issue 25): C fitted to three circles
# --------------------------------------------------------------------------------------------
def _circles(design, q, phi):
    """The three circles C lies on (centres (3, 2), radii (3,)) from the joints q (3,) and phi,
    read with ``design``'s lengths: (A1, L2_1), (A2, L2_2), (A3 - R e(phi), L2_3)."""
    O, L1, L2 = np.asarray(design.base)[:, :2], np.asarray(design.L1), np.asarray(design.L2)
    A = O + L1[:, None] * np.stack([np.cos(q), np.sin(q)], -1)
    centres = A.copy()
    centres[2] -= design.R * np.array([np.cos(phi), np.sin(phi)])
    return centres, L2


def _near_curve_poses(plan):
    """The example plan's poses within 0.2-25 mm before the five-bar's curve (the failures' window)."""
    c = five_bar(plan)[0]
    tr = plan.trajectory
    dist = tr.x[:, 1] - c.pose[1]
    return tr.x[(tr.time < c.time) & (dist > 2e-4) & (dist < 0.025)][::5]


def test_three_circles_fit_c_where_the_five_bar_alone_is_centimetres_off(example_plan):
    # The reproduction of the 56/60 (docs/control.md): on a robot 0.5 mm off, the nominal five-bar's
    # direct geometry of the true encoders puts C 7-20 mm off in the 25 mm before the curve
    # (measured: 7.2 mm at 0.85 s, 20.3 mm at 0.96 s on the first failing seed), and the controller
    # took that for C. Leg 3's circle (phi measured) pins C along n: the fit is within ~1 mm.
    from scipy.optimize import least_squares

    from decoupled_rrr.kernels import backends
    from decoupled_rrr.simulation.conditions import Conditions, perturbed_design
    from decoupled_rrr.simulation.estimation import three_circle_point

    poses = _near_curve_poses(example_plan)
    rng = np.random.default_rng(25)
    five_err, fit_err = [], []
    circle = backends.SCALAR.circle_intersection
    for robot in (perturbed_design(PAPER_DESIGN, Conditions(), rng) for _ in range(3)):
        q = inverse_geometry(robot, poses).q
        for x, qk in zip(poses, q, strict=True):
            centres, radii = _circles(PAPER_DESIGN, qk, x[2])  # the controller's nominal lengths
            start = x[:2] + rng.normal(0.0, 1e-4, 2)  # a prediction 0.1 mm off
            fit = np.array(three_circle_point(centres, radii, start))
            oracle = least_squares(lambda c: np.hypot(*(c - centres).T) - radii, start, xtol=1e-15).x
            assert np.allclose(fit, oracle, atol=1e-9), (fit, oracle)
            cx, cy, _ = circle(*centres[0], radii[0], *centres[1], radii[1], 1.0)  # mu = +1 here
            five_err.append(np.hypot(cx - x[0], cy - x[1]))
            fit_err.append(np.hypot(*(fit - x[:2])))
    assert max(fit_err) < 1.5e-3 and np.median(fit_err) < 0.6e-3, (max(fit_err), np.median(fit_err))
    assert max(five_err) > 5e-3 and max(five_err) > 5 * max(fit_err)  # not vacuous: the old estimate


def test_three_circles_fit_is_exact_on_the_nominal_robot():
    # identity at seeded random poses: IGM, then the fit of its joints returns C (from 1 mm off)
    from decoupled_rrr.simulation.estimation import three_circle_point

    rng = np.random.default_rng(2025)
    poses = np.column_stack([rng.uniform(0.0, 0.08, 8), rng.uniform(0.13, 0.24, 8), rng.uniform(-3, 3, 8)])
    q = inverse_geometry(PAPER_DESIGN, poses).q
    for x, qk in zip(poses, q, strict=True):
        centres, radii = _circles(PAPER_DESIGN, qk, x[2])
        fit = three_circle_point(centres, radii, x[:2] + rng.normal(0.0, 1e-3, 2))
        assert np.hypot(fit[0] - x[0], fit[1] - x[1]) < 1e-12


def test_the_first_failing_robot_of_the_56_of_60_now_crosses(example_plan):
    # robot 5 of master seed 0 (docs/control.md): with the five-bar's geometry alone it crossed the
    # curve at 0.96 s and flipped back at 1.2 s; with C from three circles it crosses once, on time
    pytest.importorskip("mujoco")
    from decoupled_rrr.robustness.seeding import run_seed
    from decoupled_rrr.simulation.closed_loop import run_closed_loop
    from decoupled_rrr.simulation.conditions import Conditions, ControllerSpec

    plan = example_plan
    r = run_closed_loop(
        PAPER_DESIGN,
        plan.trajectory,
        plan.dynamics.tau,
        ControllerSpec(kind="computed_torque"),
        Conditions(),
        seed=run_seed(0, 5),
    )
    assert r.success, r.reason
    assert (r.fivebar_made, r.fivebar_flips, r.crossings_made, r.platform_flips) == (1, 1, 2, 2)
    assert r.peak_phi_error < 0.05 and r.final_phi_error < 1e-3  # measured 0.0043 and ~1e-4 rad


@pytest.mark.parametrize("speed", [0.2, 0.25])
def test_a_minimum_speed_across_the_curve_raises_the_crossing_and_keeps_its_condition(plans, speed):
    # [crossing] fivebar_min_speed: n . v_C at the crossing knot is raised to the bound (today's
    # 0.14 m/s), the knot still meets t_s^T w_p = 0, C still moves one way, the torque stays bounded
    plan = plan_motion(PAPER_DESIGN, spec(1.0, "crossing", fivebar_min_speed=speed))
    c = five_bar(plan)[0]
    xd = plan.motion.evaluate([c.time]).xd[0]
    assert abs(c.speed) == pytest.approx(speed, rel=1e-9) and abs(float(c.t_s[:2] @ xd[:2])) == pytest.approx(
        speed, rel=1e-9
    )
    assert max(abs(k.residual) for k in plan.crossings) <= 1e-9 and not plan.unbounded
    assert np.all(plan.motion.path.law.poly(np.linspace(0, T, 2001), 1) >= -1e-12)
    tau, _ = torque_near(plan, c.time)
    assert tau.max() <= 2 * plan.peak_tau.max()
    # measured: the peak torque falls from 15.3 (0.14 m/s) to 8.1 (0.2) and 5.3 N m (0.25)
    assert plan.peak_tau.max() < 0.6 * plans[(1.0, "crossing")].peak_tau.max()


def test_the_fast_example_reads_its_minimum_speed():
    from decoupled_rrr.planning.spec import load_spec

    s = load_spec(ROOT / "examples" / "fivebar_crossing_fast.toml")
    assert s.fivebar_min_speed == 0.25 and s.method.value == "crossing"
    with pytest.raises(InputError, match="crossing.fivebar_min_speed"):
        MotionSpec(fivebar_min_speed=-1.0, source="x.toml")
    with pytest.raises(
        InputError, match="fivebar_min_speed is planned by the crossing method only, not 'optimal'"
    ):
        plan_motion(PAPER_DESIGN, spec(1.0, "optimal", fivebar_min_speed=0.25))


def test_a_sensor_on_c_is_what_computed_torque_takes_for_c(example_plan):
    # Sensor.POINT: C measured to POINT_RESOLUTION replaces the estimate (what C within 1 mm on every
    # robot takes: measured 0.48 mm max on 60 robots, against 3.6 mm from the encoders and phi)
    pytest.importorskip("mujoco")
    from decoupled_rrr.simulation.conditions import Conditions, ControllerSpec, Sensor
    from decoupled_rrr.simulation.control import Controller, make_reference
    from decoupled_rrr.simulation.reference import torque_interpolant
    from decoupled_rrr.simulation.settings import Interpolation

    tr = example_plan.trajectory
    tau_of = torque_interpolant(tr.time, example_plan.dynamics.tau, Interpolation.CUBIC)
    cond = Conditions(sensors=["actuators", "platform", "point"])
    assert Sensor.POINT in cond.sensors
    law = Controller(
        ControllerSpec(kind="computed_torque"),
        PAPER_DESIGN,
        make_reference(PAPER_DESIGN, tr, tau_of, tr.time),
        cond,
    )
    k = int(np.searchsorted(tr.time, 1.0))
    q = inverse_geometry(PAPER_DESIGN, tr.x[k]).q
    measured = (tr.x[k, 0] + 3e-3, tr.x[k, 1] - 2e-3)  # a C 3.6 mm off the one the encoders give
    assert law.pose(q, tr.x[k, 2], tr.x[k, 2], tr.x[k, :2], measured)[:2] == measured
    fitted = law.pose(q, tr.x[k, 2], tr.x[k, 2], tr.x[k, :2])[:2]
    assert np.hypot(fitted[0] - tr.x[k, 0], fitted[1] - tr.x[k, 1]) < 1e-6  # without it: the fit
