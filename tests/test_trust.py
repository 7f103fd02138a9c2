"""Trust in the model and the planner (issue 11): no wrong result without an error, never NaN.

Each test reproduces a case that returned a wrong result with no error before, and asserts the
right result or one clear error that names what and where.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from conftest import random_design, random_poses
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from decoupled_rrr import checks
from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE
from decoupled_rrr.dynamics import inverse_dynamics
from decoupled_rrr.dynamics.inverse import _why_infinite
from decoupled_rrr.dynamics.kernel import Outputs
from decoupled_rrr.errors import InputError, SingularityError, SingularityWarning, UnreachableError
from decoupled_rrr.geometry import direct_geometry, inverse_geometry
from decoupled_rrr.kernels.source import N_OUT, Output
from decoupled_rrr.kinematics import joint_motion, platform_twist
from decoupled_rrr.planning import CPath, Method, MotionSpec, plan_motion
from decoupled_rrr.singularities import full_rotation, orientation_singularities

C0 = (-0.1, 0.45)
PHI_S = orientation_singularities(PAPER_DESIGN, C0).phi


# ---- the inverse dynamic model -------------------------------------------------------------
def test_platform_at_rest_on_a_singularity_has_zero_torque():
    """At rest (xd = xdd = xddd = 0) exactly on phi_s: no load, so the limit is tau = 0 (was
    [nan, -inf, -inf])."""
    for phi in PHI_S:
        r = inverse_dynamics(PAPER_DESIGN, [*C0, phi], [0, 0, 0], [0, 0, 0], xddd=[0, 0, 0])
        assert bool(r.singular) and bool(r.crossable)
        np.testing.assert_array_equal(r.tau, 0.0)


def test_singular_sample_that_cannot_cross_is_inf_with_a_warning_naming_it():
    x = np.array([[*C0, 1.0], [*C0, PHI_S[0]], [*C0, 2.0]])
    xd = np.tile([0.0, 0.0, 1.0], (3, 1))
    with pytest.warns(SingularityWarning, match=r"first at sample 1: .*crossing condition"):
        r = inverse_dynamics(PAPER_DESIGN, x, xd, np.zeros((3, 3)), xddd=np.zeros((3, 3)))
    assert not r.crossable[1] and r.crossable[[0, 2]].all()
    assert np.isinf(r.tau[1]).all() and np.isfinite(r.tau[[0, 2]]).all()
    assert not np.isnan(r.tau).any()


def test_reason_names_a_type1_or_fivebar_singularity_not_the_crossing_condition():
    rows = np.ones((N_OUT, 1))
    k = {n: i for i, n in enumerate(Output._fields)}
    rows[k["type1_sine2"]] = 0.0
    assert "leg 2 is at a Type 1 singularity" in _why_infinite(Outputs(rows), 0, singular=False)
    rows[k["type1_sine2"]] = 1.0
    rows[k["fivebar_sine"]] = 0.0
    assert "five-bar" in _why_infinite(Outputs(rows), 0, singular=True)


@pytest.mark.parametrize("big", [{"xd": [0, 0, 1e200]}, {"xdd": [1e308, 0, 1e308]}])
def test_huge_rates_are_an_error_not_nan(big):
    args = {"xd": [0, 0, 1.0], "xdd": [0, 0, 0.0]} | big
    with pytest.raises(InputError, match="overflow"):
        inverse_dynamics(PAPER_DESIGN, PAPER_START_POSE, args["xd"], args["xdd"])


def test_singular_sample_without_jerk_converges_to_the_exact_limit_and_warns():
    """Without jerk the limit uses a jerk estimated from the neighbours, with a warning. It is first-order
    accurate: at a C3 knot of Eq. 9 the snap jumps, and with it the slope of lam_3 (docs/paper-notes.md)."""
    plan = plan_motion(PAPER_DESIGN, MotionSpec(samples=301))
    ts = plan.singular_times[0]
    err = []
    for h in (1e-3, 1e-4, 1e-5):
        tr = plan.motion.evaluate(np.array([ts - h, ts, ts + h]))
        exact = inverse_dynamics(PAPER_DESIGN, tr.x, tr.xd, tr.xdd, xddd=tr.xddd).tau[1]
        with pytest.warns(SingularityWarning, match="jerk estimated"):
            est = inverse_dynamics(PAPER_DESIGN, tr.x, tr.xd, tr.xdd, time=tr.time).tau[1]
        err.append(np.abs(est - exact).max())
    assert err[1] < 0.15 * err[0] and err[2] < 0.15 * err[1] and err[2] < 5e-3, err


# ---- non-finite input in the API ------------------------------------------------------------
@pytest.mark.parametrize(
    "call",
    [
        lambda: joint_motion(PAPER_DESIGN, PAPER_START_POSE, [0, np.nan, 0], [0, 0, 0]),
        lambda: platform_twist(PAPER_DESIGN, PAPER_START_POSE, [np.inf, 0, 0]),
        lambda: direct_geometry(PAPER_DESIGN, [0.1, np.nan, 0.2]),
        lambda: inverse_geometry(PAPER_DESIGN, [[-0.1, 0.45, 1.0], [np.nan, 0.45, 1.0]]),
        lambda: orientation_singularities(PAPER_DESIGN, (np.nan, np.nan)),
        lambda: orientation_singularities(PAPER_DESIGN, (np.inf, 0)),
    ],
)
def test_non_finite_input_is_an_error_naming_the_argument(call):
    with pytest.raises(InputError, match="not finite"):
        call()


def test_unreachable_C_is_an_error_not_an_empty_list():
    with pytest.raises(UnreachableError, match=r"point C \(x=5 m, y=5 m\) is out of reach of leg 1"):
        orientation_singularities(PAPER_DESIGN, (5, 5))


def test_full_rotation_of_many_points_says_which_function_to_use():
    with pytest.raises(InputError, match="full_rotation_region"):
        full_rotation(PAPER_DESIGN, np.zeros((4, 2)))


@pytest.mark.parametrize(
    "kw, needle",
    [
        ({"turns": math.nan}, "turns must be a finite number"),
        ({"samples": 3.5}, "samples must be an integer"),
        ({"samples": 10_000_000_000}, "samples must be <= "),
        ({"crossing_rate": 0.0}, "crossing_rate must be > 0"),
        ({"crossing_rate": -1.0}, "crossing_rate must be > 0"),
        ({"min_segment": -0.1}, "min_segment must be >= 0"),
        ({"max_iter": 0}, "max_iter must be >= 1"),
        ({"phi_start": 1e300}, "phi_start must be <= 10000"),
        ({"duration": 1e300}, "duration must be <= 1e+07"),
        ({"crossing_rate": 1e300}, "crossing_rate must be <= 1000"),
        ({"turns": 1e17}, "turns must be <= 100000"),
        ({"tau_max": (math.nan, 1, 1)}, "tau_max must be a list of 3 numbers, all finite"),
    ],
)
def test_bad_motion_spec_is_refused(kw, needle):
    with pytest.raises(InputError) as exc:
        MotionSpec(**kw)
    assert needle in str(exc.value), str(exc.value)


def test_path_with_nan_radius_is_refused():
    with pytest.raises(InputError, match="path radius must be a finite number"):
        CPath(kind="circle", center=(0, 0.4), radius=math.nan, arc=1.0)
    with pytest.raises(InputError, match="circle radius must be >= 1e-06 m"):
        CPath(kind="circle", center=(0, 0.4), radius=1e-300, arc=1.0)


# ---- the planner ---------------------------------------------------------------------------
def test_every_crossing_of_a_long_motion_is_found():
    """200 turns cross 400 times (a fixed 1001-sample search found fewer: aliasing)."""
    plan = plan_motion(PAPER_DESIGN, MotionSpec(turns=200, duration=300.0, samples=3001))
    assert len(plan.singular_times) == 400
    phi = np.mod(plan.singular_phi, 2 * np.pi)
    assert np.abs(np.minimum.reduce([np.abs(phi - p) for p in PHI_S])).max() < 1e-6
    assert not plan.unbounded


@pytest.mark.parametrize(
    "kw",
    [
        {"path": CPath(kind="polyline", points=[C0, (0.05, 0.25)], duration=1.5)},
        {"path": CPath(kind="polyline", points=[C0, (-0.3, 0.15)], duration=1.5)},
        {"duration": 6.0},
    ],
)
def test_the_crossing_method_never_returns_an_unbounded_plan(kw):
    with pytest.raises(SingularityError, match="unbounded: tau is infinite at t = .* s"):
        plan_motion(PAPER_DESIGN, MotionSpec(method=Method.CROSSING, **kw))


@pytest.mark.parametrize(
    "kw, needle",
    [
        ({"min_segment": 1.0}, "min_segment = 1.0 s is infeasible"),
        ({"max_segment": 0.1000001}, "max_segment = 0.1000001 s is infeasible"),
    ],
)
def test_infeasible_segment_bounds_are_refused_up_front(kw, needle):
    with pytest.raises(InputError, match=needle):
        plan_motion(PAPER_DESIGN, MotionSpec(method=Method.OPTIMAL, **kw))


def test_a_motion_that_starts_on_a_singularity_is_refused():
    with pytest.raises(SingularityError, match="starts on an orientation singularity"):
        plan_motion(PAPER_DESIGN, MotionSpec(phi_start=float(PHI_S[0])))


@pytest.mark.parametrize("method", [Method.CROSSING, Method.OPTIMAL])
def test_min_speed_holds_at_every_crossing(method):
    plan = plan_motion(PAPER_DESIGN, MotionSpec(method=method, min_speed=3.0, samples=601, max_iter=40))
    k = np.searchsorted(plan.trajectory.time, plan.singular_times)
    speed = np.abs(plan.trajectory.xd[k, 2])
    assert len(k) == 2 and speed.min() >= 3.0 - 1e-9, speed
    assert not plan.unbounded


# ---- properties over random designs and poses ------------------------------------------------
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 2**32 - 1), scale=st.floats(-300, 300))
def test_inverse_dynamics_is_finite_or_inf_never_nan(seed, scale):
    """At random designs, poses and rates of any size: finite, or inf with crossable False, or an error."""
    rng = np.random.default_rng(seed)
    d = random_design(rng)
    x = random_poses(rng, d, 4, min_sine=0.0)
    xd, xdd = (rng.normal(size=(4, 3)) * 10.0 ** (scale / 10) for _ in range(2))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SingularityWarning)
            r = inverse_dynamics(d, x, xd, xdd)
    except InputError:
        return
    assert not np.isnan(r.tau).any()
    assert np.isfinite(r.tau[r.crossable]).all() and np.isinf(r.tau[~r.crossable]).all()


@settings(max_examples=60, deadline=None)
@given(
    v=st.one_of(
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(),
        st.booleans(),
        st.text(max_size=3),
        st.none(),
    )
)
def test_checks_number_accepts_exactly_finite_reals(v):
    ok = not isinstance(v, (bool, str, type(None))) and math.isfinite(v)
    if ok:
        assert checks.number("v", v) == float(v)
    else:
        with pytest.raises(InputError, match="^v must be a finite number"):
            checks.number("v", v)
