"""Unlimited rotation (issue 13): optimal plans whose cost does not grow faster than the turns, and
the continuous spin (one period planned and repeated)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.interpolate import BPoly

from decoupled_rrr.design import PAPER_DESIGN
from decoupled_rrr.dynamics import crossing_residual, inverse_dynamics
from decoupled_rrr.errors import InputError, SingularityError
from decoupled_rrr.planning import CPath, Method, MotionSpec, plan_motion, plan_paper
from decoupled_rrr.planning.laws import PhiLaw, hermite_coefficients
from decoupled_rrr.planning.optimise import EDGE, GRID, layout
from decoupled_rrr.planning.spec import load_spec
from decoupled_rrr.singularities import orientation_singularities

C0 = (-0.1, 0.45)
PHI_S = orientation_singularities(PAPER_DESIGN, C0).phi


def test_hermite_pieces_are_scipys_interpolant():
    rng = np.random.default_rng(13)
    knots = np.cumsum(rng.uniform(0.1, 0.7, 6))
    data = rng.normal(size=(6, 4)) * [3, 2, 5, 20]
    law = PhiLaw.hermite(knots, data)
    oracle = BPoly.from_derivatives(knots, data)
    t = np.linspace(knots[0], knots[-1], 301)
    for nu in range(4):
        np.testing.assert_allclose(law.poly(t, nu), oracle(t, nu), rtol=1e-9, atol=1e-9)
    for k, tk in enumerate(knots):  # the data are met exactly at the knots
        np.testing.assert_allclose([law.poly(tk, nu) for nu in range(4)], data[k], rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(
        law.power_coefficients(), hermite_coefficients(np.diff(knots), data[:-1], data[1:])
    )


def _horner(c, x, t, nu):
    """The nu-th derivative of the piecewise polynomial (c, x) at t, one term at a time (the plain
    loop the one-pass evaluation replaced)."""
    j = np.clip(np.searchsorted(x, t, side="right") - 1, 0, c.shape[1] - 1)
    dt, k, out = t - x[j], c.shape[0] - 1, np.zeros(np.shape(t))
    for m in range(k - nu + 1):
        out = out * dt + math.perm(k - m, nu) * c[m, j]
    return out


def test_all_derivatives_in_one_pass_are_each_derivative_bitwise():
    """PiecewisePolynomial.derivatives gives every derivative, bitwise, as the term-by-term loop does
    for each (issue 24: the plan's results unchanged), and scipy's PPoly to rounding, at any shape
    of t (a scalar, a grid, times outside the knots)."""
    from scipy.interpolate import PPoly

    rng = np.random.default_rng(24)
    knots = np.cumsum(rng.uniform(0.1, 0.7, 9))
    law = PhiLaw.hermite(knots, rng.normal(size=(9, 4)) * [3, 2, 5, 20])
    c, x = law.poly.c, law.poly.x
    oracle = PPoly(c, x)
    for t in (rng.uniform(knots[0] - 0.2, knots[-1] + 0.2, (7, 40)), np.float64(knots[3] + 0.05), knots):
        d = law.poly.derivatives(t, 0, 5)
        assert d.shape == (5, *np.shape(t))
        for nu in range(5):
            assert np.array_equal(d[nu], _horner(c, x, t, nu)) and np.array_equal(law.poly(t, nu), d[nu])
            np.testing.assert_allclose(d[nu], oracle(t, nu), rtol=1e-11, atol=1e-9 * 10**nu)
        assert np.array_equal(law.poly.derivatives(t, 2, 4), d[2:4])
    t = np.linspace(knots[0], knots[-1], 101)
    assert np.array_equal(law.evaluate(t), np.stack([_horner(c, x, t, nu) for nu in range(4)]))


def test_golden_search_with_known_ends_is_the_search_that_evaluates_them():
    """The peak search's brackets take their ends' values from the samples: the same maxima as
    evaluating the function there, and the ends still win where the maximum is at one."""
    from decoupled_rrr.planning.extrema import golden_maximum

    def f(t):
        return np.sin(3 * t) + 0.3 * t

    lo, hi = np.array([0.0, 1.0, 2.0, 3.5]), np.array([1.0, 2.0, 3.0, 3.6])
    expected = golden_maximum(f, lo, hi)
    got = golden_maximum(f, lo, hi, f_lo=f(lo), f_hi=f(hi))
    assert all(np.array_equal(a, b) for a, b in zip(got, expected, strict=True))
    assert (
        got[0][3] == 3.5
    )  # f falls on [3.5, 3.6] (f'(3.5) = 3 cos 10.5 + 0.3 < 0): the known lower end wins


def test_layout_shares_the_core_and_keeps_the_parameters_fixed():
    # up to 2 EDGE crossings (one or two turns) every crossing and segment is free: the 1-turn optimum is
    # today's
    small = layout(4, [0, 1, 0, 1])
    assert small.n_parameters == 9 and list(small.segments) == [0, 1, 2, 3, 4]
    sizes = {n: layout(n, np.arange(n) % 2) for n in (10, 20, 100, 2000)}
    assert len({lay.n_parameters for lay in sizes.values()}) == 1
    for n, lay in sizes.items():
        assert lay.weight.sum() == n + 1 and len(lay.segments) == 2 * EDGE + 4
        # the shared crossings (between the edges) use one rate per kind
        core = lay.rate[EDGE : n - EDGE]
        assert set(core[::2]) == {core[0]} and set(core[1::2]) == {core[1]} and core[0] != core[1]
    assert list(layout(10).segments) == list(range(11))  # a moving C: every segment its own


@pytest.fixture(scope="module")
def five_turns():
    spec = MotionSpec(turns=5, duration=7.5, samples=1501, method=Method.OPTIMAL)
    return plan_motion(PAPER_DESIGN, spec), plan_motion(
        PAPER_DESIGN, MotionSpec(turns=5, duration=7.5, samples=1501)
    )


def test_optimal_long_motion_beats_the_crossing_plan_and_meets_the_condition(five_turns):
    opt, cross = five_turns
    assert len(opt.singular_times) == 10 and not opt.unbounded
    assert opt.max_condition_residual < 1e-11
    assert opt.peak_tau.max() < 0.5 * cross.peak_tau.max()
    assert np.all(opt.trajectory.xd[:, 2] >= -1e-9)  # monotonic
    info = opt.optimiser
    assert info["parameters"] == layout(10, np.arange(10) % 2).n_parameters
    assert info["grid_samples"] == GRID * info["segments_evaluated"] < GRID * 11
    # the periodic core really repeats: the knot data of equal crossings match
    v = opt.motion.evaluate(opt.singular_times).xd[:, 2]
    assert np.allclose(v[EDGE:-EDGE:2], v[EDGE]) and np.allclose(v[EDGE + 1 : -EDGE : 2], v[EDGE + 1])


def test_optimal_objective_grid_grows_with_the_segments():
    one = plan_paper(method=Method.OPTIMAL, samples=301).optimiser
    assert one["grid_samples"] == 3 * GRID and one["segments_evaluated"] == 3
    path = CPath(kind="polyline", points=[C0, (-0.08, 0.44)], duration=3.0)
    two = plan_motion(
        PAPER_DESIGN,
        MotionSpec(path=path, turns=2, duration=3.0, samples=601, method=Method.OPTIMAL, max_iter=20),
    )
    assert two.optimiser["grid_samples"] == 5 * GRID and not two.unbounded
    assert two.max_condition_residual < 1e-10


def test_min_speed_holds_at_every_crossing_of_a_long_optimal_plan():
    plan = plan_motion(
        PAPER_DESIGN,
        MotionSpec(turns=6, duration=9.0, samples=1201, method=Method.OPTIMAL, min_speed=5.0, max_iter=40),
    )
    assert len(plan.crossing_speeds) == 12 and plan.crossing_speeds.min() >= 5.0 - 1e-9
    assert not plan.unbounded


# ---- the continuous spin ---------------------------------------------------------------------
@pytest.mark.parametrize("method", [Method.CROSSING, Method.OPTIMAL])
def test_spin_meets_the_condition_at_every_crossing_of_every_period(method):
    spec = MotionSpec(spin=True, turns=-40, duration=60.0, samples=4001, method=method, max_iter=60)
    plan = plan_motion(PAPER_DESIGN, spec)
    assert len(plan.singular_times) == 80 and not plan.unbounded
    assert plan.max_condition_residual < 1e-10 and np.all(np.isfinite(plan.dynamics.tau))
    P = plan.spin["period"]
    assert P == pytest.approx(1.5) and plan.spin["periods"] == 40
    assert plan.spin["mean_speed"] == pytest.approx(-2 * math.pi / 1.5)
    # every crossing is at one of the two singular angles, period after period
    assert np.allclose(np.diff(plan.singular_times[::2]), P) and np.allclose(
        np.diff(plan.singular_times[1::2]), P
    )
    phi = np.mod(plan.singular_phi, 2 * math.pi)
    assert np.abs(np.minimum.reduce([np.abs(phi - p) for p in PHI_S])).max() < 1e-9
    # starts and ends at speed, phi(T) = phi_start + 2 pi turns, and torques repeat from period to period
    tr = plan.trajectory
    assert tr.x[-1, 2] == pytest.approx(spec.phi_start - 80 * math.pi, abs=1e-9)
    assert tr.xd[0, 2] == pytest.approx(plan.spin["end_speed"]) and tr.xd[-1, 2] == pytest.approx(
        plan.spin["end_speed"]
    )
    t = np.array([0.1, 0.7, 1.3])
    a, b = (plan.motion.evaluate(t + k * P) for k in (0, 37))
    ra, rb = (inverse_dynamics(PAPER_DESIGN, m.x, m.xd, m.xdd).tau for m in (a, b))
    np.testing.assert_allclose(ra, rb, rtol=1e-8, atol=1e-9)


def test_spin_is_c3_across_period_joins_and_crossings():
    plan = plan_motion(
        PAPER_DESIGN, MotionSpec(spin=True, turns=3, duration=4.5, method=Method.OPTIMAL, max_iter=40)
    )
    law = plan.motion.phi
    for tk in law.knots[1:-1]:
        left = np.array([law.poly(tk - 1e-12, nu) for nu in range(4)])
        right = np.array([law.poly(tk + 1e-12, nu) for nu in range(4)])
        np.testing.assert_allclose(left, right, rtol=1e-6, atol=1e-6)
    x = plan.motion.evaluate(plan.singular_times)
    assert np.abs(crossing_residual(PAPER_DESIGN, x.x, x.xd, x.xdd)).max() < 1e-10
    assert (
        plan.peak_tau.max() < plan.optimiser["crossing_plan_peak_tau"][2]
    )  # better than the steady crossing plan


def test_spin_of_many_turns_costs_one_period():
    plan = plan_motion(PAPER_DESIGN, MotionSpec(spin=True, turns=1000, duration=1500.0, samples=20001))
    assert len(plan.singular_times) == 2000 and not plan.unbounded
    assert len(plan.motion.phi.knots) == 3 * 1000 + 1
    assert plan.planning_seconds < 10.0  # generous: the benchmark measures it


def test_polynomial_spin_is_the_steady_rotation_and_unbounded():
    plan = plan_motion(
        PAPER_DESIGN, MotionSpec(spin=True, turns=2, duration=3.0, method=Method.POLYNOMIAL, samples=301)
    )
    assert plan.unbounded and len(plan.singular_times) == 4
    assert np.allclose(plan.trajectory.xd[:, 2], 4 * math.pi / 3.0) and np.allclose(
        plan.trajectory.xdd[:, 2], 0
    )


def test_spin_min_speed_and_crossing_times():
    plan = plan_motion(PAPER_DESIGN, MotionSpec(spin=True, turns=2, duration=3.0, min_speed=6.0, samples=301))
    assert plan.crossing_speeds.min() >= 6.0 - 1e-9 and not plan.unbounded
    times = (0.4, 1.1)
    plan = plan_motion(
        PAPER_DESIGN, MotionSpec(spin=True, turns=2, duration=3.0, crossing_times=times, samples=301)
    )
    assert np.allclose(plan.singular_times, [0.4, 1.1, 1.9, 2.6], atol=1e-9)
    with pytest.raises(InputError, match="crossing_times of a spin"):
        plan_motion(PAPER_DESIGN, MotionSpec(spin=True, turns=2, duration=3.0, crossing_times=(0.4, 2.0)))


@pytest.mark.parametrize(
    "kw, needle",
    [
        ({"turns": 1.5}, "whole number of turns"),
        ({"path": CPath(kind="polyline", points=[C0, (-0.08, 0.44)], duration=1.0)}, "needs a fixed C"),
        ({"spin": 1}, "spin must be true or false"),
    ],
)
def test_bad_spin_specs_are_refused(kw, needle):
    with pytest.raises(InputError, match=needle):
        MotionSpec(**({"spin": True} | kw))


def test_spin_starting_on_a_singularity_is_refused():
    with pytest.raises(SingularityError, match="starts on an orientation singularity"):
        plan_motion(PAPER_DESIGN, MotionSpec(spin=True, phi_start=float(PHI_S[1])))


def test_spin_is_read_from_the_spec_file(tmp_path):
    f = tmp_path / "spin.toml"
    f.write_text('method = "optimal"\nduration = 15.0\n[phi]\nturns = 10\nspin = true\n')
    spec = load_spec(f)
    assert spec.spin is True and spec.turns == 10 and spec.method is Method.OPTIMAL
    f.write_text('[phi]\nspin = "yes"\n')
    with pytest.raises(InputError, match="spin"):
        load_spec(f)


def test_the_objective_computes_only_its_segments_knots_and_they_are_the_full_laws():
    """With C fixed the optimiser's objective builds the Hermite data of the knots its segments use
    only (issue 24): those rows are crossing_knots' own, bitwise, for candidates with crossings slow
    enough for the minimum speed and not, and the segments' samples are the full law's."""
    from decoupled_rrr.planning.crossings import reference_crossings, search_grid
    from decoupled_rrr.planning.laws import reference_motion
    from decoupled_rrr.planning.optimise import _Objective

    spec = MotionSpec(method=Method.OPTIMAL, turns=12, duration=18.0, samples=1201, min_speed=2.0)
    cross = reference_crossings(
        PAPER_DESIGN, spec, search_grid(PAPER_DESIGN, reference_motion(spec), spec.duration, spec.samples)
    )
    n = len(cross.times)
    lay = layout(n, np.arange(n) % 2)
    obj = _Objective(PAPER_DESIGN, spec, cross, lay)
    rng = np.random.default_rng(24)
    for _ in range(3):
        times = np.sort(rng.uniform(0.5, spec.duration - 0.5, n))
        rates = rng.uniform(0.05, 1.5, n)  # some below the minimum speed
        knots, data = obj.law(times, rates)
        knots_s, data_s = obj.law_of_segments(times, rates)
        assert np.array_equal(knots_s, knots)
        assert np.array_equal(data_s[obj.knot_rows], data[obj.knot_rows])
        (X, Xd, Xdd), h = obj.samples(knots, data, lay.segments)
        (X_s, Xd_s, Xdd_s), h_s = obj.samples(knots_s, data_s, lay.segments)
        assert np.array_equal(X_s, X) and np.array_equal(Xd_s, Xd) and np.array_equal(Xdd_s, Xdd)
        assert np.array_equal(h_s, h)
