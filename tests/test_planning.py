"""Motion planning through the singularities (Section 3): Cases 1 and 2, then any motion."""

from __future__ import annotations

import math

import numpy as np
import pytest

from decoupled_rrr.design import PAPER_DESIGN
from decoupled_rrr.dynamics import inverse_dynamics
from decoupled_rrr.errors import InputError, SingularityError, UnreachableError
from decoupled_rrr.planning import (
    CPath,
    Method,
    MotionSpec,
    find_crossings,
    plan_motion,
    plan_paper,
    septic_law,
)
from decoupled_rrr.singularities import orientation_singularities

C0 = (-0.1, 0.45)


def test_septic_law_boundary_conditions_and_derivatives():
    u = np.linspace(0, 1, 101)
    s = septic_law(u)
    assert np.allclose(s[:, 0], [0, 0, 0, 0]) and np.allclose(s[:, -1], [1, 0, 0, 0])
    h = 1e-6
    for k in range(3):
        fd = (septic_law(u[1:-1] + h)[k] - septic_law(u[1:-1] - h)[k]) / (2 * h)
        assert np.allclose(fd, s[k + 1, 1:-1], atol=1e-5)


def test_case2_crosses_at_the_models_singular_angles(case2):
    phi_s = orientation_singularities(PAPER_DESIGN, C0).phi
    assert np.allclose(case2.singular_phi, phi_s, atol=1e-12)
    assert np.allclose(case2.singular_times, [0.5, 1.0], atol=1e-12)
    assert case2.max_condition_residual < 1e-12


def test_case2_boundary_and_continuity_conditions(case2):
    law = case2.motion.phi
    ends = law.evaluate([0.0, 1.5])
    assert np.allclose(ends[0], [math.pi / 2, math.pi / 2 + 2 * math.pi])
    assert np.allclose(ends[1:], 0, atol=1e-10)
    for tk in law.knots[1:-1]:
        left = np.array([law.poly(tk - 1e-12, nu) for nu in range(4)])
        right = np.array([law.poly(tk + 1e-12, nu) for nu in range(4)])
        assert np.allclose(left, right, rtol=1e-6, atol=1e-6)
        # the paper's choices at a crossing: s_k'(t_fk) = 1 and zero jerk
        assert abs(law.poly(tk, 3)) < 1e-8


def test_case2_velocity_rule_is_the_papers(case2):
    phis = np.concatenate([[math.pi / 2], case2.singular_phi])
    v = case2.motion.phi.evaluate(case2.singular_times)[1]
    assert np.allclose(v, np.diff(phis) * 1.0)


def test_case2_torques_are_finite_at_the_singular_instants_and_converge(case2):
    idx = np.searchsorted(case2.trajectory.time, case2.singular_times)
    assert case2.dynamics.singular[idx].all()
    assert np.all(np.isfinite(case2.dynamics.tau)) and case2.dynamics.crossable.all()
    # the sampled maxima converge to the peaks as the samples grow denser ...
    sampled = [np.abs(plan_paper(samples=n).dynamics.tau).max(0) for n in (151, 1501, 15001)]
    d1, d2 = np.abs(sampled[1] - sampled[0]).max(), np.abs(sampled[2] - sampled[1]).max()
    assert d2 < d1 and d2 < 1e-3 * sampled[2].max()
    # ... and the plan's peaks, of the continuous motion (issue 20), are those peaks at any sampling
    peaks = [plan_paper(samples=n).peak_tau for n in (151, 1501, 15001)]
    for p, s in zip(peaks, sampled, strict=True):
        assert np.all(p >= s) and np.allclose(p, peaks[-1], rtol=1e-8)
    assert np.all(peaks[-1] - sampled[-1] < 1e-5 * peaks[-1])


def test_case2_torque_is_continuous_across_each_crossing(case2):
    for ts in case2.singular_times:
        tr = case2.motion.evaluate(np.array([ts - 1e-6, ts, ts + 1e-6]))
        r = inverse_dynamics(PAPER_DESIGN, tr.x, tr.xd, tr.xdd, xddd=tr.xddd)
        assert np.abs(np.diff(r.tau, axis=0)).max() < 1e-3


def test_case1_torque_grows_like_inverse_distance_to_singular_instant(case1):
    assert case1.unbounded
    for ts in case1.singular_times:
        deltas = np.array([1e-5, 1e-4, 1e-3, 1e-2])
        tr = case1.motion.evaluate(ts + deltas)
        tau3 = np.abs(inverse_dynamics(PAPER_DESIGN, tr.x, tr.xd, tr.xdd).tau[:, 2])
        scaled = tau3 * deltas
        assert np.all(np.diff(tau3) < 0)
        # tau ~ c / delta: delta * tau converges to c, with an O(delta) correction
        assert np.isclose(scaled[1], scaled[0], rtol=0.01)
        assert abs(scaled[1] - scaled[0]) < abs(scaled[2] - scaled[1]) < abs(scaled[3] - scaled[2])


def test_case1_peak_grows_with_sampling_density():
    peaks = [plan_paper(method=Method.POLYNOMIAL, samples=n).peak_tau[2] for n in (151, 1501)]
    assert peaks[1] > 3 * peaks[0]
    p = plan_paper(method=Method.POLYNOMIAL, samples=151)
    idx = np.searchsorted(p.trajectory.time, p.singular_times)
    assert not p.dynamics.crossable[idx].any() and np.isinf(p.dynamics.tau[idx]).all()


def test_find_crossings_matches_closed_form_angles(case1):
    phi = case1.motion.phi.evaluate(case1.singular_times)[0]
    assert np.allclose(phi, orientation_singularities(PAPER_DESIGN, C0).phi, atol=1e-10)


@pytest.mark.parametrize("turns", [2.0, -1.0, -3.0])
def test_several_turns_either_direction(turns):
    spec = MotionSpec(turns=turns, duration=1.5 * abs(turns), samples=601)
    plan = plan_motion(PAPER_DESIGN, spec)
    assert len(plan.singular_times) == 2 * abs(int(turns))
    assert plan.max_condition_residual < 1e-11
    assert np.all(np.isfinite(plan.dynamics.tau))
    # the net motion goes the asked way; the paper's velocity rule does not promise monotonic phi
    assert np.sign(plan.trajectory.x[-1, 2] - plan.trajectory.x[0, 2]) == np.sign(turns)


def test_reverse_turn_optimal_is_monotonic():
    plan = plan_motion(PAPER_DESIGN, MotionSpec(turns=-1.0, method=Method.OPTIMAL, max_iter=80))
    assert np.all(plan.trajectory.xd[:, 2] <= 1e-9)
    assert np.all(np.isfinite(plan.dynamics.tau)) and plan.max_condition_residual < 1e-11


@pytest.mark.parametrize(
    "path",
    [
        CPath(kind="polyline", points=[(-0.1, 0.45), (-0.06, 0.42)], duration=2.0),
        CPath(kind="polyline", points=[(-0.1, 0.45), (-0.08, 0.43), (-0.05, 0.45)], duration=2.0),
        CPath(kind="circle", center=(-0.1, 0.45), radius=0.02, start_angle=0.0, arc=math.pi, duration=2.0),
    ],
    ids=["segment", "polyline", "circle"],
)
def test_moving_C_meets_the_condition_at_every_crossing(path):
    spec = MotionSpec(path=path, duration=2.0, turns=1.0, samples=801)
    plan = plan_motion(PAPER_DESIGN, spec)
    assert len(plan.singular_times) == 2
    assert plan.max_condition_residual < 1e-10
    assert np.all(np.isfinite(plan.dynamics.tau))
    # each crossing is at a knot and C really moves there
    assert np.allclose(plan.singular_times, plan.motion.phi.knots[1:-1], atol=1e-9)
    C_dot = plan.motion.evaluate(plan.singular_times).xd[:, :2]
    assert np.all(np.hypot(*C_dot.T) > 1e-3)
    # the Case 1 law on the same path is not crossable
    p1 = plan_motion(PAPER_DESIGN, MotionSpec(path=path, duration=2.0, samples=801, method=Method.POLYNOMIAL))
    assert p1.unbounded


def test_path_kinematics_match_finite_differences():
    for path in [
        CPath(kind="circle", center=(0, 0.4), radius=0.03, start_angle=0.3, arc=2.0, duration=1.0),
        CPath(kind="polyline", points=[(0, 0.4), (0.02, 0.41), (0.0, 0.43)], duration=1.0),
    ]:
        t = np.array([0.13, 0.37, 0.61, 0.88])
        h = 1e-5
        v = path.evaluate(t)
        for k in range(3):
            fd = (path.evaluate(t + h)[k] - path.evaluate(t - h)[k]) / (2 * h)
            assert np.allclose(fd, v[k + 1], rtol=1e-5, atol=1e-6)


def test_optimal_plan_lowers_the_peak_and_stays_monotonic(case2):
    spec = MotionSpec(method=Method.OPTIMAL, tau_max=(10.0, 10.0, 10.0), qd_max=(20.0, 20.0, 20.0))
    plan = plan_motion(PAPER_DESIGN, spec)
    assert plan.peak_tau.max() < 0.5 * case2.peak_tau.max()
    assert plan.max_condition_residual < 1e-11
    assert np.all(plan.trajectory.xd[:, 2] >= -1e-9)
    assert plan.limits["tau_ok"] and plan.limits["qd_ok"]
    assert (
        plan.optimiser["evaluations"] > 10
        and plan.optimiser["objective_end"] <= plan.optimiser["objective_start"]
    )
    assert np.allclose(plan.optimiser["crossing_plan_peak_tau"], case2.peak_tau, rtol=0.02)


def test_limits_are_reported_when_violated(case2):
    spec = MotionSpec(tau_max=(1.0, 1.0, 1.0), qd_max=(0.1, 0.1, 0.1))
    plan = plan_motion(PAPER_DESIGN, spec)
    assert plan.limits["tau_ok"] is False and plan.limits["qd_ok"] is False


def test_rms_objective():
    spec = MotionSpec(method=Method.OPTIMAL, objective="rms", max_iter=60)
    plan = plan_motion(PAPER_DESIGN, spec)
    assert plan.optimiser["objective"] == "rms"
    assert np.all(np.isfinite(plan.dynamics.tau))


def test_unplannable_specs_say_where():
    with pytest.raises(UnreachableError, match=r"leaves the workspace of the five-bar at t = "):
        plan_motion(
            PAPER_DESIGN, MotionSpec(path=CPath(kind="polyline", points=[C0, (0.8, 0.45)], duration=1.5))
        )
    # C at a point where leg 3 cannot follow the whole turn
    d = PAPER_DESIGN.replace(L1=(0.33, 0.33, 0.15), L2=(0.33, 0.33, 0.15))
    with pytest.raises(UnreachableError, match="leg 3"):
        plan_motion(d, MotionSpec(samples=101))
    with pytest.raises(InputError, match="crossing_times must be 2"):
        plan_motion(PAPER_DESIGN, MotionSpec(crossing_times=(0.5,)))
    with pytest.raises(InputError, match="turns must be non-zero"):
        MotionSpec(turns=0)


def test_path_through_a_type1_singularity_is_refused():
    # move C towards O1 until leg 1 folds (|O1 C| = |L11 - L21| = 0): Type 1
    d = PAPER_DESIGN.replace(L2=(0.25, 0.33, 0.33))
    with pytest.raises((SingularityError, UnreachableError), match="leg 1|five-bar"):
        plan_motion(
            d, MotionSpec(path=CPath(kind="polyline", points=[C0, (0.0, 0.05)], duration=1.5), samples=301)
        )


def test_find_crossings_counts_every_root():
    plan = plan_paper(method=Method.POLYNOMIAL, samples=101)
    roots = find_crossings(PAPER_DESIGN, plan.motion, np.linspace(0, 1.5, 5001))
    assert np.allclose(roots, plan.singular_times, atol=1e-10)


def test_optimal_respects_segment_bounds():
    spec = MotionSpec(method=Method.OPTIMAL, min_segment=0.3, max_segment=0.6, max_iter=60)
    plan = plan_motion(PAPER_DESIGN, spec)
    gaps = np.diff(plan.motion.phi.knots)
    assert np.all(gaps >= 0.3 - 1e-9) and np.all(gaps <= 0.6 + 1e-6), gaps
    with pytest.raises(InputError, match="max_segment"):
        MotionSpec(min_segment=0.5, max_segment=0.4)


def test_time_reversed_crossing_motion_is_crossable(case2):
    # The crossing condition is invariant under t -> T - t (phidd = kappa phid^2 keeps its sign when
    # phid flips): the reversed Case 2 needs finite torques too, at the mirrored instants.
    T = 1.5
    t = np.linspace(0.0, T, 1501)
    fwd = case2.motion.evaluate(t)  # then reversed: x(T - t)
    x, xd, xdd, xddd = fwd.x[::-1], -fwd.xd[::-1], fwd.xdd[::-1], -fwd.xddd[::-1]
    r = inverse_dynamics(PAPER_DESIGN, x, xd, xdd, xddd=xddd)
    assert r.singular.sum() == 2 and r.crossable.all() and np.all(np.isfinite(r.tau))
    assert np.allclose(np.sort(t[r.singular]), np.sort(T - case2.singular_times), atol=1e-9)


def test_a_fixed_c_is_checked_on_its_first_and_last_samples_as_on_all():
    """With C fixed every sample of the path check is the same pose (issue 24: it is checked on two):
    a C out of reach, or on the five-bar's singularity curve, is refused at t = 0 s as before, and a
    reachable C away from it passes on any grid."""
    from decoupled_rrr.planning.crossings import check_path
    from decoupled_rrr.planning.fivebar import fivebar_sine

    lo, hi = 0.17, 0.18  # the point of x = 0.05 m on the five-bar's curve, by bisection
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if fivebar_sine(PAPER_DESIGN, (0.05, mid)) > 0 else (mid, hi)
    t = np.linspace(0.0, 1.5, 1501)
    for point, error, where in (
        ((0.9, 0.45), UnreachableError, "leaves the workspace of the five-bar at t = 0 s"),
        (
            (0.05, 0.5 * (lo + hi)),
            SingularityError,
            "starts on the five-bar's Type 2 singularity near t = 0 s",
        ),
    ):
        spec = MotionSpec(path=CPath(kind="fixed", points=[point], duration=1.5))
        for grid in (t, t[[0, -1]]):
            with pytest.raises(error, match=where):
                check_path(PAPER_DESIGN, spec, grid)
    check_path(PAPER_DESIGN, MotionSpec(), t)
