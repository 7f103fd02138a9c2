"""Trust in the planner (issue 20, items 3-6, 10, 11 and 13): peaks and limits of the continuous
motion, timing that holds together, constraints kept or refused by name, durations the crossing
law can serve, messages that name the key and the file, a near-tangent path decided from the
geometry, and a minimum crossing speed met exactly.

Each test reproduces a case of the issue. Independent checks: the torques from ``inverse_dynamics``
on grids hundreds of times denser than the plan's (the plan's motion evaluated there), the
five-bar's singular curve from its closed form (A1 and A2 level with C on the line of symmetry),
its sine from the leg points (``conftest.singularity_sines``), and the time scaling of the
dynamics (tau scales as 1/alpha^2 when the motion is alpha times slower).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import warnings
from dataclasses import replace

import numpy as np
import pytest
from conftest import singularity_sines

from decoupled_rrr.cli import main
from decoupled_rrr.design import PAPER_DESIGN
from decoupled_rrr.dynamics import inverse_dynamics
from decoupled_rrr.errors import InputError, PlanWarning, SingularityError, SingularityWarning
from decoupled_rrr.planning import CPath, Method, MotionSpec, plan_motion
from decoupled_rrr.planning.crossings import sine_contacts
from decoupled_rrr.planning.extrema import continuous_maxima, golden_maximum
from decoupled_rrr.planning.plan import ENCODER_ONLY_MIN_SPEED
from decoupled_rrr.planning.spec import load_spec

D = PAPER_DESIGN
EXAMPLES = __import__("pathlib").Path(__file__).resolve().parents[1] / "examples"
CASE2_PEAKS = (8.07, 18.44, 12.32)
"""Case 2's peak |tau| (N m), README and issue 20 (1501 samples and densely)."""


def cli(*args) -> tuple[int, str, str]:
    """The command line in this process: (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in args])
        except SystemExit as exc:  # argparse
            code = exc.code
    return code, out.getvalue(), err.getvalue()


def dense(plan, t):
    """tau and qd of the plan's own motion at the times t (s), by ``inverse_dynamics`` (with the
    snap where C crosses the five-bar: the limit there needs it)."""
    t = np.unique(np.concatenate([t, plan.trajectory.time]))
    tr = plan.motion.evaluate(t)
    snap = np.column_stack([plan.motion.path.snap(t), plan.motion.phi.poly(np.clip(t, 0, t[-1]), 4)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SingularityWarning)
        d = inverse_dynamics(D, tr.x, tr.xd, tr.xdd, xddd=tr.xddd, xdddd=snap)
    return np.abs(d.tau), np.abs(d.qd)


def write(tmp_path, name, text):
    f = tmp_path / name
    f.write_text(text)
    return f


# ---- item 3: peaks and limits of the continuous motion --------------------------------------
def test_extrema_between_samples_are_found_on_the_function():
    """A peak between two samples: the sampled maximum is below it, the refinement between its
    neighbours finds it (the plan's check grid is what makes every peak a sampled local maximum)."""
    bump = lambda t: np.exp(-(((t - 0.3137) / 0.08) ** 2)) + 0.5 * t  # noqa: E731
    t = np.linspace(0.0, 1.0, 11)
    v = np.column_stack([bump(t), -bump(t)])
    fine = np.linspace(0.25, 0.35, 1000001)
    assert v[:, 0].max() < bump(fine).max() - 0.01  # not vacuous: the samples miss the peak
    peak, at = continuous_maxima(t, v, lambda s: np.column_stack([bump(s), -bump(s)]))
    assert peak[0] == pytest.approx(bump(fine).max(), rel=1e-9) and at[0] == pytest.approx(
        fine[np.argmax(bump(fine))], abs=1e-5
    )
    assert peak[1] == v[:, 1].max()  # a column whose maximum is at an end is the sampled one
    # golden-section search on several brackets at once
    tk, vk = golden_maximum(lambda s: -((s - np.array([0.2, 0.7])) ** 2), [0.0, 0.5], [0.5, 1.0])
    assert np.allclose(tk, [0.2, 0.7], atol=1e-9) and np.all(vk > -1e-18)


def test_a_dip_through_zero_between_two_samples_is_two_crossings():
    """A sine that dips through zero and back between two samples of one sign crosses twice; one
    that only comes near zero is a near approach (its closest value, refined)."""
    for depth, crossings in ((1e-6, 2), (-1e-6, 0)):
        s = lambda t, d=depth: (t - 0.5037) ** 2 - d  # noqa: E731
        t = np.linspace(0.0, 1.0, 101)
        assert np.all(s(t) > 0)  # not vacuous: every sample has the same sign
        c = sine_contacts(s, t)
        assert len(c.crossings) == crossings
        if crossings:
            assert np.allclose(c.crossings, 0.5037 + np.array([-1e-3, 1e-3]), atol=1e-12)
        else:
            assert c.near_values == pytest.approx([1e-6], rel=1e-6)


def test_a_coarse_case2_reports_its_true_peaks_and_breaks_its_limit():
    """Case 2 with samples = 3 and tau_max = 10 N m: tau_ok was true on the samples' 4.9, 0.87,
    3.0 N m; the motion's peak is 18.44 N m."""
    plan = plan_motion(D, MotionSpec(samples=3, tau_max=(10.0, 10.0, 10.0)))
    assert len(plan.trajectory) == 5  # not vacuous: the samples miss the peaks
    assert np.abs(plan.dynamics.tau).max() < 5.0
    assert plan.limits["tau_ok"] is False
    assert np.round(plan.peak_tau, 2).tolist() == list(CASE2_PEAKS)


def test_case2_peaks_are_those_of_a_dense_evaluation_at_any_sampling():
    """samples = 7 reported 4.88, 0.87, 3.02 N m for 8.07, 18.44, 12.32 N m."""
    ref = plan_motion(D, MotionSpec(samples=7))
    tau, qd = dense(ref, np.linspace(0.0, 1.5, 300001))
    for n in (7, 1501):
        plan = plan_motion(D, MotionSpec(samples=n, qd_max=(100.0, 100.0, 100.0)))
        assert np.all(plan.peak_tau >= tau.max(0)) and np.allclose(plan.peak_tau, tau.max(0), rtol=1e-6)
        assert np.allclose(plan.limits["qd_peak"], qd.max(0), rtol=1e-6)
        assert np.all(np.asarray(plan.limits["qd_peak"]) >= qd.max(0))
    assert np.round(tau.max(0), 2).tolist() == list(CASE2_PEAKS)


def test_fivebar_peak_between_two_close_crossings_breaks_its_limit():
    """The five-bar example with [crossing] times = [0.5, t5 + 2.1e-3] and tau_max = 150 N m:
    sampled 145.1 N m (tau_ok), evaluated densely 155.3 N m."""
    spec = load_spec(EXAMPLES / "fivebar_crossing.toml")
    t5 = next(c.time for c in plan_motion(D, spec).crossings if c.kind == "five-bar")
    plan = plan_motion(D, replace(spec, crossing_times=(0.5, t5 + 2.1e-3), tau_max=(150.0,) * 3))
    assert np.abs(plan.dynamics.tau).max() < 150.0  # not vacuous: the samples stay under the limit
    t = np.concatenate([np.linspace(0, 2, 20001), np.linspace(t5 - 0.01, t5 + 0.01, 200001)])
    tau = dense(plan, t)[0].max(0)
    assert tau.max() == pytest.approx(155.3, abs=0.05)
    assert np.all(plan.peak_tau >= tau) and np.allclose(plan.peak_tau, tau, rtol=1e-5)
    assert plan.limits["tau_ok"] is False


@pytest.mark.parametrize(
    "example", ["case2_crossing", "optimal", "optimal_fast_crossing", "moving_circle", "fivebar_crossing"]
)
def test_every_example_s_peaks_are_those_of_a_dense_evaluation_at_eleven_samples(example):
    """Eleven samples (against 1501 to 3001): the same peaks, those of the motion evaluated 1e5 times."""
    spec = replace(load_spec(EXAMPLES / f"{example}.toml"), samples=11)
    plan = plan_motion(D, spec)
    knots = np.concatenate([plan.motion.phi.knots, [c.time for c in plan.crossings]])
    tau, qd = dense(plan, np.concatenate([np.linspace(0.0, spec.duration, 100001), knots]))
    assert np.all(plan.peak_tau >= tau.max(0) * (1 - 1e-12))
    assert np.allclose(plan.peak_tau, tau.max(0), rtol=1e-5), (plan.peak_tau, tau.max(0))
    if spec.qd_max is not None:
        assert np.allclose(plan.limits["qd_peak"], qd.max(0), rtol=1e-5)
    sampled = np.abs(plan.dynamics.tau).max(0)
    assert np.any(sampled < 0.9 * plan.peak_tau)  # not vacuous: eleven samples miss the peaks


def test_the_command_line_prints_and_writes_the_continuous_peaks(tmp_path):
    spec = write(tmp_path, "coarse.toml", "samples = 7\n[limits]\ntau_max = [10, 10, 10]\n")
    code, out, err = cli("plan", "--spec", spec, "--output", tmp_path / "p")
    assert code == 3, (out, err)
    assert "peak |tau| = 8.074, 18.44, 12.32 N m" in out
    assert "peak |tau2| = 18.44 N m" in err and "limits.tau_max[1] = 10 N m" in err
    s = json.loads((tmp_path / "p" / "summary.json").read_text())
    assert np.round(s["peak_tau"], 2).tolist() == list(CASE2_PEAKS) and s["limits"]["tau_ok"] is False
    csv = np.genfromtxt(tmp_path / "p" / "trajectory.csv", delimiter=",", names=True)
    assert max(abs(csv["tau2_Nm"])) < 1.0  # the samples' own maximum is far below


# ---- item 4: the path's timing --------------------------------------------------------------
def test_a_path_longer_than_the_motion_is_refused_naming_both_durations(tmp_path):
    f = write(
        tmp_path,
        "long.toml",
        'duration = 2.0\n[path]\nkind = "segment"\nstart = [0.05, 0.25]\nend = [0.05, 0.12]\n'
        "duration = 4.0\n",
    )
    with pytest.raises(
        InputError, match=r"long\.toml: path\.duration = 4 s is longer than .* duration = 2 s"
    ):
        load_spec(f)
    path = CPath(kind="polyline", points=[(0.05, 0.25), (0.05, 0.12)], duration=4.0)
    with pytest.raises(InputError, match=r"path\.duration = 4 s is longer than the motion's duration = 2 s"):
        MotionSpec(path=path, duration=2.0)
    # a shorter path is a motion whose C rests at the end: planned, and at rest there
    plan = plan_motion(D, MotionSpec(path=replace(path, duration=1.5), duration=2.0, samples=401))
    end = plan.trajectory.time > 1.5
    assert end.any() and np.abs(plan.trajectory.xd[end, :2]).max() < 1e-12
    assert all(c.time <= 2.0 for c in plan.crossings) and plan.trajectory.time[-1] == 2.0


# ---- item 5: monotonic and min_speed -------------------------------------------------------
def test_monotonic_and_a_min_speed_that_cannot_both_hold_are_refused_naming_both(tmp_path):
    text = (EXAMPLES / "case2_crossing.toml").read_text()
    text = text.replace('method = "crossing"', 'method = "optimal"').replace(
        "jerk = 0.0 ", "min_speed = 10\njerk = 0.0 "
    )
    f = write(tmp_path, "fast.toml", text)
    assert "min_speed = 10" in text and 'method = "optimal"' in text
    with pytest.raises(InputError) as exc:
        plan_motion(D, load_spec(f))
    msg = str(exc.value)
    for needle in ("fast.toml", "optimal.monotonic = true", "crossing.min_speed = 10 rad/s", "cannot both"):
        assert needle in msg, msg
    # either alone holds: without monotonic the plan crosses at >= 10 rad/s; a feasible min_speed is monotonic
    free = plan_motion(D, replace(load_spec(f), monotonic=False))
    assert free.crossing_speeds.min() >= 10.0
    kept = plan_motion(D, MotionSpec(method=Method.OPTIMAL, min_speed=3.0))
    t = np.linspace(0.0, 1.5, 150001)
    assert kept.motion.phi.poly(t, 1).min() > -1e-6 * 2 * math.pi / 1.5


# ---- item 6: durations the crossing law can serve ---------------------------------------------
def test_a_nanosecond_crossing_plan_is_refused_naming_duration_and_rate(tmp_path):
    f = write(tmp_path, "ns.toml", "duration = 1e-9\n")
    with pytest.raises(SingularityError) as exc:
        plan_motion(D, load_spec(f))
    msg = str(exc.value)
    for needle in ("ns.toml", "cannot serve duration = 1e-09 s", "crossing.rate", "near stop"):
        assert needle in msg, msg


def test_a_crossing_plan_scaled_in_time_is_the_paper_s_scaled():
    """What must scale with the duration, scaled: 10x faster with a 10x crossing rate is Case 2 in
    a tenth of the time, its torques 100x (no gravity in the plane: tau is quadratic in the rates)."""
    case2 = plan_motion(D, MotionSpec(samples=301))
    fast = plan_motion(D, MotionSpec(samples=301, duration=0.15, crossing_rate=10.0))
    assert np.allclose(fast.singular_times, case2.singular_times / 10, rtol=1e-12)
    assert np.allclose(fast.crossing_speeds, 10 * case2.crossing_speeds, rtol=1e-12)
    assert np.allclose(fast.peak_tau, 100 * case2.peak_tau, rtol=1e-6)


# ---- item 10: messages that name the key and the file -------------------------------------------
@pytest.mark.parametrize(
    "value, needles",
    [
        (50, ["crossing.min_speed = 50 rad/s is too fast", "at most 10.7 rad/s"]),
        (1e4, ["crossing.min_speed = 10000 rad/s is too fast", "at most 10.7 rad/s"]),
        (-1, ["crossing.min_speed must be >= 0, got -1"]),
    ],
)
def test_a_min_speed_that_makes_the_plan_impossible_is_named(tmp_path, value, needles):
    f = write(tmp_path, "speed.toml", f"[crossing]\nmin_speed = {value}\n")
    code, out, err = cli("plan", "--spec", f, "--output", tmp_path / "p")
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert str(f) in err
    for needle in needles:
        assert needle in err, err
    assert not (tmp_path / "p").exists()
    assert "samples" not in err  # not the crossing search's sample count


def test_the_served_min_speed_named_is_served():
    """The largest min_speed the message names plans; a little more does not."""
    with pytest.raises(SingularityError, match="min_speed = 10.8 rad/s is too fast") as exc:
        plan_motion(D, MotionSpec(min_speed=10.8))
    best = float(str(exc.value).split("at most ")[1].split(" rad/s")[0])
    assert best == 10.7
    assert plan_motion(D, MotionSpec(min_speed=best)).crossing_speeds.min() == best


def test_a_crossing_rate_too_fast_for_its_segments_is_named(tmp_path):
    f = write(tmp_path, "slow.toml", "duration = 6.0\n")
    with pytest.raises(SingularityError) as exc:
        plan_motion(D, load_spec(f))
    msg = str(exc.value)
    for needle in ("slow.toml", "unbounded: tau is infinite at t = ", "crossing.rate = 1 1/s", "at most"):
        assert needle in msg, msg


def test_a_point_on_the_edge_of_a_legs_reach_is_said_to_be_there():
    """singularities --x 0 --y 0 said "|O1B1| must lie in [0, 0.66]" of |O1B1| = 0, which lies there:
    the reach interval is open, its ends are Type 1 singularities (the leg folded or stretched)."""
    code, _, err = cli("singularities", "--x", 0, "--y", 0)
    assert code == 2 and len(err.splitlines()) == 1
    assert "is on the edge of leg 1's reach: |O1B1| = 0 m" in err and "folded (a Type 1 singularity)" in err
    code, _, err = cli("singularities", "--x", 0.66, "--y", 0)
    assert code == 2 and "|O1B1| = 0.66 m" in err and "stretched" in err
    code, _, err = cli("singularities", "--x", 1.0, "--y", 0.45)  # beyond the reach: as before
    assert code == 2 and "is out of reach of leg 1" in err


# ---- item 11: a path near-tangent to the five-bar's singularity curve ----------------------------
Y_TOP = math.sqrt(D.L1[0] ** 2 - (D.L2[0] - D.xO2 / 2) ** 2)
"""The top of the five-bar's singularity curve, on its line of symmetry x = xO2 / 2: there A1 and A2
are level with C (the working modes mirror each other), |A1 C| = L2 and |O1 A1| = L1."""


def horizontal(dy, **kw):
    """A 2 s motion of C along y = Y_TOP + dy through the top of the curve, phi fixed."""
    path = CPath(kind="polyline", points=[(0.0, Y_TOP + dy), (0.1, Y_TOP + dy)], duration=2.0)
    return MotionSpec(path=path, duration=2.0, turns=0.0, samples=2001, **kw)


def test_the_top_of_the_curve_is_where_the_legs_sine_vanishes():
    C = np.array([[D.xO2 / 2, Y_TOP, 0.0]])
    assert abs(singularity_sines(D, C)[1][0]) < 1e-12


@pytest.mark.parametrize("eps", [1e-7, 1e-8, 1e-9])
def test_a_path_that_crosses_twice_nearly_tangentially_is_refused_the_same_way(eps):
    """At eps = 1e-7 it was 'touches without crossing', at 1e-8 and 1e-9 accepted (1.5e5, 1.5e6 N m)."""
    x = np.linspace(0.045, 0.055, 200001)
    s = singularity_sines(D, np.column_stack([x, np.full_like(x, Y_TOP - eps), np.zeros_like(x)]))[1]
    assert np.sum(np.sign(s[:-1]) != np.sign(s[1:])) == 2  # not vacuous: the path crosses twice
    with pytest.raises(SingularityError, match="crosses the five-bar's Type 2 singularity twice") as exc:
        plan_motion(D, horizontal(-eps))
    assert "touches" not in str(exc.value)


def test_a_path_that_only_comes_as_close_is_refused_as_touching():
    with pytest.raises(SingularityError, match="touches without crossing"):
        plan_motion(D, horizontal(+1e-7))


@pytest.mark.parametrize(
    "dy, cause",
    [
        (-1e-6, "grazing angle of 0.229 deg"),
        (-1e-4, "grazing angle of 2.29 deg"),
        (+1e-5, "passes within |sin(A1C, A2C)| = 6.1e-05"),
        (+1e-4, "passes within |sin(A1C, A2C)| = 0.00061"),
    ],
)
def test_a_near_tangent_plan_is_accepted_with_a_warning_naming_the_cause(dy, cause):
    with pytest.warns(PlanWarning) as got:
        plan = plan_motion(D, horizontal(dy))
    msg = str(got[0].message)
    assert cause in msg and "no tau_max is set" in msg and f"{plan.peak_tau.max():.4g} N m" in msg, msg
    far = plan_motion(D, horizontal(100 * abs(dy) if dy > 0 else -1e-2))
    assert plan.peak_tau.max() > 4 * far.peak_tau.max()  # what the warning is about
    assert len([c for c in plan.crossings if c.kind == "five-bar"]) == (2 if dy < 0 else 0)
    # a limit that holds silences it; a path that keeps its distance never warns
    with warnings.catch_warnings():
        warnings.simplefilter("error", PlanWarning)
        plan_motion(D, horizontal(dy, tau_max=(1e4, 1e4, 1e4)))
        plan_motion(D, horizontal(-1e-2))


# ---- item 13: a minimum crossing speed met exactly ------------------------------------------------
@pytest.mark.parametrize("method", [Method.CROSSING, Method.OPTIMAL])
def test_min_speed_is_met_exactly_so_the_encoders_suffice(method):
    """min_speed = 3.0 gave a crossing speed of 2.999999999999909 and so needed the platform sensor."""
    plan = plan_motion(D, MotionSpec(method=method, min_speed=ENCODER_ONLY_MIN_SPEED, max_iter=60))
    assert plan.crossing_speeds.min() >= ENCODER_ONLY_MIN_SPEED
    assert min(abs(c.speed) for c in plan.crossings) >= ENCODER_ONLY_MIN_SPEED
    assert plan.sensors_needed == ("actuators",)
    if method is Method.CROSSING:  # not vacuous: the rule's first speed (0.67 rad/s) is the one raised
        assert plan.crossing_speeds[0] == ENCODER_ONLY_MIN_SPEED
    assert np.all(np.isin(plan.singular_times, plan.motion.phi.knots))  # the planned instants themselves


def test_the_command_line_warns_in_one_line_naming_the_cause(tmp_path):
    dy = -1e-6
    f = write(
        tmp_path,
        "tangent.toml",
        f'duration = 2.0\nsamples = 2001\n[phi]\nturns = 0.0\n[path]\nkind = "segment"\n'
        f"start = [0.0, {Y_TOP + dy!r}]\nend = [0.1, {Y_TOP + dy!r}]\n",
    )
    code, out, err = cli("plan", "--spec", f, "--output", tmp_path / "p")
    assert code == 0, err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"decoupled-rrr plan: warning: {f}: C crosses"), err
    assert "grazing angle of 0.229 deg" in err and "no limits.tau_max is set" in err


def test_every_refusal_of_a_spec_file_names_the_file(tmp_path):
    f = write(tmp_path, "far.toml", '[path]\nkind = "segment"\nstart = [-0.1, 0.45]\nend = [0.9, 0.45]\n')
    with pytest.raises(InputError) as exc:
        plan_motion(D, load_spec(f))
    assert str(exc.value).startswith(f"{f}: the path of C leaves the workspace of the five-bar at t = ")
    assert exc.value.leg == 1 and exc.value.sample > 0  # the same error, located
