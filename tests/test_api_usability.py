"""The API in a notebook (issue 16): short reprs and HTML tables of the results, ``simulate(plan)``,
Case 1's unbounded torque reported by its pole coefficient c in |tau| ~ c/|t - t_s| (against a
fit on a refined grid and the residue computed another way), and the sweep's best designs written
as TOMLs that ``--design`` reads back to the sweep's rows."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import warnings
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE, load_design
from decoupled_rrr.display import html_table
from decoupled_rrr.dynamics import inverse_dynamics
from decoupled_rrr.errors import InputError
from decoupled_rrr.formats.plans import read_plan, write_plan
from decoupled_rrr.io.json_io import json_ready
from decoupled_rrr.kinematics import kinematic_matrices
from decoupled_rrr.planning import plan_paper
from decoupled_rrr.planning.poles import torque_line
from decoupled_rrr.planning.summary import PlanSummary

EXE = shutil.which("decoupled-rrr", path=str(Path(sys.executable).parent)) or "decoupled-rrr"


class _Table(HTMLParser):
    """The caption, the (label, value) rows and every start tag of an HTML table."""

    def __init__(self):
        super().__init__()
        self.tags, self.rows, self.caption, self._cell, self._where = [], [], "", None, None

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        if tag in ("th", "td", "caption"):
            self._where, self._cell = tag, ""

    def handle_endtag(self, tag):
        if tag == "caption":
            self.caption = self._cell
        elif tag == "th":
            self.rows.append([self._cell])
        elif tag == "td":
            self.rows[-1].append(self._cell)
        self._where = None

    def handle_data(self, data):
        if self._where:
            self._cell += data


def parse_table(text: str) -> _Table:
    t = _Table()
    t.feed(text)
    t.close()
    assert t.tags[0] == "table" and all(len(r) == 2 for r in t.rows), text
    return t


def check_short(text: str, *, max_len: int = 400):
    """A repr of one line, bounded, that shows no array, design or BPoly."""
    assert "\n" not in text and 20 < len(text) <= max_len, text
    for bad in ("array(", "BPoly", "Design(", "MotionSpec(", "Trajectory("):
        assert bad not in text, text


# ----------------------------------------------------------------------------------------------
# 1. short reprs and notebook tables
# ----------------------------------------------------------------------------------------------


def test_html_table_escapes_and_parses():
    evil = "<script>alert('x')</script> & \"q\""
    t = parse_table(html_table(evil, [(evil, evil)]))
    assert "script" not in t.tags  # escaped: text, not markup
    assert t.caption == evil and t.rows == [[evil, evil]]


def test_plan_repr_and_table_show_the_headline_numbers(case2):
    r = repr(case2)
    check_short(r)
    assert r.startswith("Plan(crossing, 1.5 s, ") and f"{len(case2.trajectory)} samples" in r
    assert f"{len(case2.singular_times)} crossing(s)" in r
    for t in case2.singular_times:
        assert f"{t:.4g}" in r
    for v in case2.peak_tau:
        assert f"{v:.4g}" in r
    t = parse_table(case2._repr_html_())
    rows = dict(t.rows)
    assert rows["samples"] == str(len(case2.trajectory)) and rows["method"] == "crossing"
    assert rows["peak |tau|"] == ", ".join(f"{v:.4g}" for v in case2.peak_tau) + " N m"
    assert len(t.rows) <= 12


def test_plan_repr_of_case1_says_unbounded_with_its_pole_coefficients(case1):
    r = repr(case1)
    check_short(r)
    assert "unbounded" in r and "c/|t - t_s|" in r
    for row in case1.pole_coefficients:
        for c in row:
            assert f"{c:.3g}" in r
    for v in case1.peak_tau:  # the sample grid's values are not shown as peaks
        assert f"{v:.4g}" not in r
    rows = dict(parse_table(case1._repr_html_()).rows)
    assert rows["peak |tau|"].startswith("unbounded")
    for t, c in zip(case1.singular_times, case1.pole_coefficients, strict=False):
        assert rows[f"c at t_s = {t:.4g} s"] == ", ".join(f"{v:.4g}" for v in c) + " N m s"


def test_inverse_dynamics_repr(case1, case2):
    r = repr(case2.dynamics)
    check_short(r)
    assert f"samples = {len(case2.trajectory)}" in r and "samples with tau infinite = 0" in r
    for v in np.abs(case2.dynamics.tau).max(axis=0):
        assert f"{v:.4g}" in r
    r1 = repr(case1.dynamics)
    assert "peak |tau| of the finite samples" in r1 and "samples with tau infinite = 2" in r1
    one = inverse_dynamics(PAPER_DESIGN, PAPER_START_POSE, [0, 0, 0], [0, 0, 1.0])
    assert all(f"{v:.4g}" in repr(one) for v in one.tau) and "samples = 1" in repr(one)
    rows = dict(parse_table(case2.dynamics._repr_html_()).rows)
    assert rows["singular samples"] == str(int(case2.dynamics.singular.sum())) == "2"


# ----------------------------------------------------------------------------------------------
# 2. simulate(plan); outcome and tracked
# ----------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def small_case2():
    return plan_paper(samples=301)


def test_simulate_a_plan_or_its_folder_as_design_trajectory_tau(small_case2, tmp_path):
    sim = pytest.importorskip("decoupled_rrr.simulation")
    pytest.importorskip("mujoco")
    p, d = small_case2, small_case2.dynamics
    old = sim.simulate(
        PAPER_DESIGN,
        p.trajectory,
        d.tau,
        q_ref=d.q,
        qd_ref=d.qd,
        qdd_ref=d.qdd,
        dt=1e-3,
        feedback=(50.0, 2.0),
    )
    new = sim.simulate(p, dt=1e-3, feedback=(50.0, 2.0))
    np.testing.assert_array_equal(new.phi, old.phi)
    np.testing.assert_array_equal(new.tau_applied, old.tau_applied)
    again = sim.simulate(PAPER_DESIGN, p, dt=1e-3, feedback=(50.0, 2.0))  # the right design: accepted
    np.testing.assert_array_equal(again.phi, old.phi)
    write_plan(p, tmp_path / "plan")
    folder = sim.simulate(read_plan(tmp_path / "plan"), dt=1e-3, feedback=(50.0, 2.0))
    np.testing.assert_allclose(folder.phi, old.phi, rtol=0, atol=1e-9)  # the CSV round-trips the samples
    assert new.tracked is True and new.outcome == new.details["outcome"] and new.outcome.startswith("tracked")
    # repr: one line with the verdict, the steps and the numbers of the result
    r = repr(new)
    check_short(r)
    assert (
        r.startswith("SimulationResult(tracked, 1.5 s, 1500 steps") and f"{new.peak_phi_error:.4g} rad" in r
    )
    rows = dict(parse_table(new._repr_html_()).rows)
    assert rows["outcome"] == new.outcome and rows["platform-mode flips"] == "2 of 2 planned"


def test_a_lost_run_is_not_tracked_and_says_where(small_case2):
    sim = pytest.importorskip("decoupled_rrr.simulation")
    pytest.importorskip("mujoco")
    p = small_case2
    weak = sim.simulate(p.design, p.trajectory, 0.9 * p.dynamics.tau, dt=1e-3)
    assert weak.tracked is False and weak.crossings_made is False
    lost = weak.details["time_phi_error_exceeded"]
    assert weak.outcome.startswith("not tracked") and f"at t = {lost:.4g} s" in weak.outcome
    assert repr(weak).startswith("SimulationResult(not tracked")


def test_simulate_refuses_a_plan_with_another_design(small_case2, tmp_path):
    sim = pytest.importorskip("decoupled_rrr.simulation")
    pytest.importorskip("mujoco")
    other = PAPER_DESIGN.replace(R=0.09)
    for call in (lambda: sim.simulate(small_case2, design=other), lambda: sim.simulate(other, small_case2)):
        with pytest.raises(InputError) as exc:
            call()
        msg = str(exc.value)
        assert "\n" not in msg and "not the one" in msg and "R 0.09 given, 0.1 in the plan's" in msg
    write_plan(small_case2, tmp_path / "plan")
    (tmp_path / "plan" / "design.toml").unlink()
    with pytest.raises(InputError, match="has no design.toml: pass design="):
        sim.simulate(read_plan(tmp_path / "plan"))
    with pytest.raises(InputError, match="without them"):
        sim.simulate(small_case2, small_case2.trajectory)
    with pytest.raises(InputError, match="simulate takes a Plan"):
        sim.simulate("case2")


# ----------------------------------------------------------------------------------------------
# 3. Case 1: unbounded, with its pole coefficients
# ----------------------------------------------------------------------------------------------


def _tau(plan, t):
    tr = plan.motion.evaluate(np.asarray(t, dtype=float))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return inverse_dynamics(plan.design, tr.x, tr.xd, tr.xdd).tau


def test_pole_coefficients_match_a_fit_on_a_refined_grid(case1):
    """(tau(t_s + h) - tau(t_s - h)) h / 2 = r + O(h^2): the fit converges to the plan's c."""
    c = case1.pole_coefficients
    assert c.shape == (2, 3) and (c > 0.01).all()
    for k, ts in enumerate(case1.singular_times):
        fits = []
        for h in (1e-3, 1e-4, 1e-5):
            tau = _tau(case1, [ts - h, ts + h])
            fits.append(np.abs(tau[1] - tau[0]) * h / 2)
        np.testing.assert_allclose(fits[-1], c[k], rtol=1e-6)
        assert np.all(np.abs(fits[1] - c[k]) < np.abs(fits[0] - c[k]))  # converging, not matching by chance


def test_pole_coefficients_match_the_residue_computed_another_way(case1):
    """r = -B^T adj(A)^T w_p / (d det A/dt) with adj(A) = lim det(A) A^-1 and d det A/dt by central
    differences of det A along the motion (numpy's det and inv, not the module's cofactors)."""
    h = 1e-6
    for k, ts in enumerate(case1.singular_times):
        tr = case1.motion.evaluate(np.array([ts - h, ts, ts + h]))
        A, B = kinematic_matrices(PAPER_DESIGN, tr.x)
        det = np.linalg.det(A)
        adj = 0.5 * (det[0] * np.linalg.inv(A[0]) + det[2] * np.linalg.inv(A[2]))
        ddet = (det[2] - det[0]) / (2 * h)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            w_p = inverse_dynamics(PAPER_DESIGN, tr.x, tr.xd, tr.xdd, xddd=tr.xddd).w_p[1]
        c = np.abs(B[1].T @ adj.T @ w_p / ddet)
        np.testing.assert_allclose(c, case1.pole_coefficients[k], rtol=1e-5)
    assert (
        abs(np.linalg.det(kinematic_matrices(PAPER_DESIGN, case1.motion.pose(case1.singular_times))[0])).max()
        < 1e-12
    )


def test_a_crossing_plan_has_no_pole(case2):
    assert not case2.unbounded and np.array_equal(case2.pole_coefficients, np.zeros((2, 3)))
    assert not case2.unbounded_actuators.any()


def test_summary_json_says_unbounded_with_the_coefficients(case1, case2, tmp_path):
    write_plan(case1, tmp_path / "c1")
    s = json.loads((tmp_path / "c1" / "summary.json").read_text())
    assert s["unbounded"] is True and s["peak_tau"] == [None, None, None]
    np.testing.assert_allclose(s["pole_coefficient_Nms"], case1.pole_coefficients, rtol=1e-15)
    write_plan(case2, tmp_path / "c2")
    s2 = json.loads((tmp_path / "c2" / "summary.json").read_text())
    assert "pole_coefficient_Nms" not in s2 and s2["peak_tau"] == case2.peak_tau.tolist()
    # the plan line (what the `plan` command should print) from the file as written
    line = torque_line(PlanSummary.from_dict(s))
    assert line.startswith("tau unbounded: |tau_i| ~ c/|t - t_s|")
    for t, row in zip(s["singular_times"], s["pole_coefficient_Nms"], strict=False):
        assert f"[{', '.join(f'{c:.3g}' for c in row)}] N m s at t_s = {t:.4g} s" in line
    assert not any(f"{v:.4g}" in line for v in case1.peak_tau)
    assert (
        torque_line(PlanSummary.from_dict(s2))
        == "peak |tau| = " + ", ".join(f"{v:.4g}" for v in case2.peak_tau) + " N m"
    )


def test_report_summary_gives_no_peak_or_rms_for_case1(case1, case2):
    from decoupled_rrr.report.summary import _plan_summary, _pole_strength

    s1, s2 = json_ready(_plan_summary(case1)), json_ready(_plan_summary(case2))
    assert s1["peak_tau"] == s1["rms_tau"] == [None] * 3 and s1["peak_tau_max"] is None
    assert s2["peak_tau_max"] == pytest.approx(case2.peak_tau.max()) and None not in s2["rms_tau"]
    for pole, c in zip(_pole_strength(case1), case1.pole_coefficients, strict=False):
        assert pole["pole_coefficient_Nms"] == c.tolist()
        near = min(pole["samples"], key=lambda r: abs(r["dt"]))  # |tau_3| |t - t_s| next to t_s tends to c_3
        assert near["product"] == pytest.approx(c[2], rel=0.05)


# ----------------------------------------------------------------------------------------------
# 4. the sweep's best designs, with their parameters and as TOMLs
# ----------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def sweep_run(tmp_path_factory):
    pytest.importorskip("dask")
    sys.path.insert(0, str(Path(__file__).parent))
    from test_sweep import small_spec

    from decoupled_rrr.sweep import parse_spec, run_sweep

    out = tmp_path_factory.mktemp("sweep")
    (out / "best").mkdir()
    (out / "best" / "design_999.toml").write_text("# an earlier run's\n")
    spec = parse_spec(small_spec(chunks={"designs": 100, "points": 1000, "torque": 10}))
    return spec, run_sweep(spec, out, scheduler="synchronous")


def test_sweep_writes_its_best_designs_as_tomls_of_their_rows(sweep_run):
    from decoupled_rrr.sweep import PARAMETERS, design_row, make_design
    from decoupled_rrr.sweep.results import best_designs

    spec, res = sweep_run
    s, t = res.summary, res.table
    rows = best_designs(s)
    assert rows and {r["design"] for r in s["pareto"]} <= {r["design"] for r in rows}
    written = sorted(p.relative_to(res.output).as_posix() for p in (res.output / "best").iterdir())
    assert written == sorted(r["toml"] for r in rows)  # the earlier run's design_999.toml is gone
    assert set(written) <= set(s["files"])
    for r in rows:
        k = r["design"]
        d = load_design(res.output / r["toml"])  # what --design reads
        assert r["toml"] == f"best/design_{k}.toml"
        np.testing.assert_array_equal(design_row(d), t.loc[k, list(PARAMETERS)].to_numpy(float))
        assert d == make_design(spec.base, t.loc[k, list(PARAMETERS)].to_numpy(float))
        assert t.loc[k, "pareto"] or k == s["best_all_full_rotation"]["design"]


def test_plan_reads_a_best_design_toml(sweep_run, tmp_path):
    _, res = sweep_run
    r = res.summary["pareto"][0]
    p = subprocess.run(
        [EXE, "plan", "--design", str(res.output / r["toml"]), "--output", str(tmp_path / "p")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode in (0, 3), p.stderr  # 3: planned, a limit broken
    assert load_design(tmp_path / "p" / "design.toml") == load_design(res.output / r["toml"])


def test_sweep_lines_and_repr_name_the_designs_by_their_parameters(sweep_run):
    from decoupled_rrr.sweep.results import best_lines

    _, res = sweep_run
    s = res.summary
    lines = best_lines(s, res.output)
    assert len(lines) == 1 + len(s["pareto"])
    for line, row in zip(lines, [s["best_all_full_rotation"], *s["pareto"]], strict=False):
        assert "{" not in line and f"design {row['design']} (" in line
        for p in s["swept_parameters"]:
            assert f"{p} = {row[p]:.4g}" in line
        assert f"{row['peak_tau']:.4g} N m" in line and str(res.output / row["toml"]) in line
    r = repr(res)
    check_short(r, max_len=500)
    assert r.startswith(f"SweepResult({s['designs']} designs x {s['workspace_points']} workspace points")
    assert f"{s['all_full_rotation']} designs with full rotation everywhere" in r
    rows = dict(parse_table(res._repr_html_()).rows)
    assert rows["torque plans"].count(" ") >= 1 and f"design {s['pareto'][0]['design']} (" in rows["Pareto 1"]


def test_incomplete_sweep_repr(tmp_path):
    pytest.importorskip("dask")
    sys.path.insert(0, str(Path(__file__).parent))
    from test_sweep import small_spec

    from decoupled_rrr.sweep import parse_spec, run_sweep

    res = run_sweep(parse_spec(small_spec()), tmp_path, scheduler="synchronous", max_chunks=1)
    assert not res.complete
    r = repr(res)
    check_short(r)
    assert r.startswith("SweepResult(incomplete, geometry stage, 1 of ") and str(tmp_path) in r


def test_robustness_result_repr(tmp_path, small_case2):
    rb = pytest.importorskip("decoupled_rrr.robustness")
    pytest.importorskip("mujoco")
    from decoupled_rrr.simulation.conditions import Conditions, ControllerSpec

    write_plan(small_case2, tmp_path / "plan")
    spec = rb.RobustnessSpec(
        seed=3, seeds=2, conditions=Conditions(), controllers=(ControllerSpec(kind="joint_pd"),)
    )
    res = rb.run_robustness(spec, [tmp_path / "plan"], tmp_path / "out", scheduler="synchronous")
    r = repr(res)
    check_short(r)
    ok = int(res.runs["success"].sum())
    assert r.startswith("RobustnessResult(complete; runs: 2 (1 plan(s) x 1 controller(s) x 2 seeds)")
    assert f"plan, joint_pd: {ok} of 2 crossed" in r
    rows = dict(parse_table(res._repr_html_()).rows)
    assert rows["output"] == str(tmp_path / "out")
