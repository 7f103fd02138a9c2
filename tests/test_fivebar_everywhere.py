"""The five-bar crossing everywhere else (issue 14, follow-up): the report's section, the robustness
study on such a plan, and the sweep's areas gained by crossing.

Independent checks: the report's numbers against a plan made here from ``examples/fivebar_crossing.toml``
(not the job's :data:`~decoupled_rrr.report.job.FIVEBAR_SPEC`); the study's verdicts against direct
closed-loop runs; the controller's five-bar blend against ``dynamics.type2_residual``; the sweep's
areas against ``figures.workspace.workspace_regions`` (connected regions, scipy's labelling) on the
paper's robot, where the planner measured 4114 cm^2 of full rotation without crossing and 248 cm^2
more by crossing (1 cm grid).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from legend_check import legends_over_data
from reproduce_run import reproduced  # noqa: F401  (fixture)

from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE
from decoupled_rrr.dynamics import type2_residual
from decoupled_rrr.geometry import assembly_modes, inverse_geometry
from decoupled_rrr.planning import MotionSpec, plan_motion
from decoupled_rrr.report.text import fix, num

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "fivebar_crossing.toml"


@pytest.fixture(scope="module")
def regions():
    from decoupled_rrr.figures.workspace import GRID, workspace_regions

    return workspace_regions(PAPER_DESIGN, GRID[0], GRID[1], PAPER_START_POSE[:2])


# --------------------------------------------------------------------------------------------
# the report
# --------------------------------------------------------------------------------------------
def test_the_jobs_motion_is_the_example(example_plan):
    from decoupled_rrr.report.job import FIVEBAR_SPEC

    mine = plan_motion(PAPER_DESIGN, FIVEBAR_SPEC)
    assert np.array_equal(mine.trajectory.time, example_plan.trajectory.time)
    assert np.array_equal(mine.trajectory.x, example_plan.trajectory.x)


def test_report_section_numbers_are_the_plans(reproduced, example_plan, regions):  # noqa: F811
    s = json.loads((reproduced.output / "summary.json").read_text())
    fb = s["fivebar_crossing"]
    assert fb["ran"] and not fb["unbounded"]
    # the crossings and peaks are the plan's, to the bit (JSON keeps every digit)
    assert fb["crossings"] == json.loads(json.dumps([c.summary() for c in example_plan.crossings]))
    assert fb["peak_tau"] == example_plan.peak_tau.tolist()
    assert sorted(c["kind"] for c in fb["crossings"]) == ["five-bar", "leg 3", "leg 3"]
    five = next(c for c in fb["crossings"] if c["kind"] == "five-bar")
    assert five["modes"] == [1, -1] and abs(five["residual"]) <= 1e-9
    # the areas are those of the connected regions, on the figure's 1 cm grid
    w, ws = regions, fb["workspace"]
    cell = (w.x[1] - w.x[0]) * (w.y[1] - w.y[0])
    assert ws["area_full_today"] == pytest.approx((w.full_rotation & w.today).sum() * cell, rel=1e-12)
    assert ws["area_gained_by_crossing"] == pytest.approx(
        (w.full_rotation & w.by_crossing & ~w.today).sum() * cell, rel=1e-12
    )
    # the page: the table rows, the peaks and the figure, inline
    text = (reproduced.output / "report.html").read_text(encoding="utf-8")
    section = text[text.index("id='fivebar'") : text.index("id='run'")]
    table = section[section.index('id="fivebar-table"') :]
    rows = re.findall(r"<tr>(.*?)</tr>", table.split("</table>")[0])[1:]
    assert len(rows) == len(example_plan.crossings)
    for row, c in zip(rows, example_plan.crossings, strict=False):
        cells = re.findall(r"<td[^>]*>(.*?)</td>", row)
        assert cells[0] == c.kind and cells[1] == fix(c.time, 4)
        assert cells[3] == fix(math.degrees(c.pose[2]), 2) and cells[5].startswith(num(c.speed, 4))
        assert cells[6].startswith(num(c.residual, 2, zero=0.0)) and abs(c.residual) <= 1e-9
    peaks = re.search(r"id='fivebar-peaks'>(.*?)</span>", section).group(1)
    assert peaks == ", ".join(num(v) for v in example_plan.peak_tau)
    assert 'id="fig-fig_workspace"' in section and "<svg" in section
    assert "fig_workspace" in s["figures"] and "fig_workspace.svg" in s["files"]
    assert "five-bar crossing plan" in s["timings"]


def test_report_section_when_the_design_cannot_plan_it():
    from decoupled_rrr.report.job import fivebar_summary

    s = fivebar_summary(None, skipped="not planned on this design: C is out of reach")
    assert s == {"ran": False, "skipped_reason": "not planned on this design: C is out of reach"}


# --------------------------------------------------------------------------------------------
# the controllers and the closed loop
# --------------------------------------------------------------------------------------------
def _controller(plan, kind="computed_torque"):
    from decoupled_rrr.simulation.conditions import Conditions, ControllerSpec
    from decoupled_rrr.simulation.control import Controller, make_reference
    from decoupled_rrr.simulation.reference import torque_interpolant
    from decoupled_rrr.simulation.settings import Interpolation

    tr = plan.trajectory
    tau_of = torque_interpolant(tr.time, plan.dynamics.tau, Interpolation.CUBIC)
    ref = make_reference(PAPER_DESIGN, tr, tau_of, tr.time)
    return Controller(ControllerSpec(kind=kind), PAPER_DESIGN, ref, Conditions()), ref


def test_the_controller_finds_c_in_the_mode_it_is_in_after_the_crossing(example_plan):
    pytest.importorskip("mujoco")
    law, ref = _controller(example_plan)
    assert ref.fivebar_crossing and ref.mu == 1
    tr = example_plan.trajectory
    k = int(np.searchsorted(tr.time, 1.5))  # past the five-bar crossing (t = 1.073 s): mu = -1
    assert assembly_modes(PAPER_DESIGN, tr.x[k])[0] == -1
    q = inverse_geometry(PAPER_DESIGN, tr.x[k]).q
    law.x_filter.p, law.x_filter.v = tr.x[k - 1].copy(), tr.xd[k - 1].copy()  # the estimate one sample before
    x, y, _, _ = law.pose(q, tr.x[k, 2], tr.x[k, 2], tr.x[k, :2])
    assert np.hypot(x - tr.x[k, 0], y - tr.x[k, 1]) < 1e-12
    x0, y0, _, _ = law.pose(q, tr.x[k, 2], tr.x[k, 2])  # the plan's start mode: the mirror point
    assert np.hypot(x0 - tr.x[k, 0], y0 - tr.x[k, 1]) > 1e-3


def test_the_five_bar_blend_meets_the_crossing_condition_on_the_curve(example_plan):
    pytest.importorskip("mujoco")
    law, _ = _controller(example_plan)
    c = next(c for c in example_plan.crossings if c.kind == "five-bar")
    tr = example_plan.motion.evaluate([c.time])
    rng = np.random.default_rng(14)
    for _ in range(5):
        a = tr.xdd[0] + rng.normal(0.0, 2.0, 3)  # any commanded acceleration
        state = (law.k, *tr.x[0], *tr.xd[0])
        aC = law._fivebar_blend(state, a.copy())
        res = type2_residual(PAPER_DESIGN, tr.x, tr.xd, np.r_[aC, a[2]][None], kind="five-bar")[0]
        before = type2_residual(PAPER_DESIGN, tr.x, tr.xd, a[None], kind="five-bar")[0]
        assert abs(res) <= 1e-9 * max(1.0, abs(before)) and abs(before) > 1e-3
        # only C's acceleration along n (the C part of t_s) changes
        assert abs((aC - a[:2]) @ np.array([-c.t_s[1], c.t_s[0]])) < 1e-9


def test_closed_loop_makes_the_five_bar_flip_on_the_ideal_robot(example_plan):
    pytest.importorskip("mujoco")
    from decoupled_rrr.simulation.closed_loop import run_closed_loop
    from decoupled_rrr.simulation.conditions import Conditions, ControllerSpec

    d = example_plan.dynamics
    for kind in ("feedforward", "computed_torque"):
        r = run_closed_loop(
            PAPER_DESIGN,
            example_plan.trajectory,
            d.tau,
            ControllerSpec(kind=kind),
            Conditions(),
            seed=0,
            perturb=False,
        )
        assert r.success, (kind, r.reason)
        assert (r.fivebar_made, r.fivebar_planned, r.fivebar_flips) == (1, 1, 1)
        assert (r.crossings_made, r.crossings_planned, r.platform_flips) == (2, 2, 2)
    # a plan whose C stays put has no five-bar crossing to make
    case2 = plan_motion(PAPER_DESIGN, MotionSpec())
    r = run_closed_loop(
        PAPER_DESIGN,
        case2.trajectory,
        case2.dynamics.tau,
        ControllerSpec(kind="feedforward"),
        Conditions(),
        seed=0,
        perturb=False,
    )
    assert r.fivebar_planned == 0 and r.crossings_planned == 2


# --------------------------------------------------------------------------------------------
# the robustness study on a five-bar plan
# --------------------------------------------------------------------------------------------
@pytest.mark.slow
def test_robustness_study_on_a_five_bar_plan_matches_direct_runs(tmp_path, example_plan):
    pytest.importorskip("mujoco")
    pytest.importorskip("dask")
    from decoupled_rrr import robustness as rb
    from decoupled_rrr.formats.plans import write_plan
    from decoupled_rrr.simulation.closed_loop import run_closed_loop
    from decoupled_rrr.simulation.conditions import Conditions, ControllerSpec

    folder = tmp_path / "fivebar"
    write_plan(example_plan, folder)
    controllers = (ControllerSpec(kind="computed_torque"), ControllerSpec(kind="joint_pd"))
    spec = rb.RobustnessSpec(seed=3, seeds=2, conditions=Conditions(), controllers=controllers)
    res = rb.run_robustness(spec, [folder], tmp_path / "study", scheduler="synchronous", chunk=2)
    s = json.loads((tmp_path / "study" / "summary.json").read_text())
    five = [c.time for c in example_plan.crossings if c.kind == "five-bar"]
    assert s["plans"]["fivebar"]["fivebar_crossings"] == five
    runs = res.runs
    assert len(runs) == 4 and (runs["fivebar_planned"] == 1).all() and (runs["crossings_planned"] == 2).all()
    tr, tau = example_plan.trajectory, example_plan.dynamics.tau
    for _, row in runs.iterrows():
        ctrl = next(c for c in controllers if c.name == row["controller"])
        r = run_closed_loop(PAPER_DESIGN, tr, tau, ctrl, Conditions(), seed=int(row["rng_seed"]))
        assert (
            bool(row["success"]),
            int(row["fivebar_made"]),
            int(row["fivebar_flips"]),
            int(row["crossings_made"]),
            int(row["platform_flips"]),
            row["reason"],
        ) == (r.success, r.fivebar_made, r.fivebar_flips, r.crossings_made, r.platform_flips, r.reason)
    for ctrl in controllers:
        mine = runs[runs["controller"] == ctrl.name]
        entry = s["results"]["fivebar"][ctrl.name]
        as_planned5 = (mine["fivebar_made"] == mine["fivebar_planned"]) & (
            mine["fivebar_flips"] == mine["fivebar_planned"]
        )
        as_planned3 = (mine["crossings_made"] == mine["crossings_planned"]) & (
            mine["platform_flips"] == mine["crossings_planned"]
        )
        assert entry["fivebar_crossed"] == int(as_planned5.sum()) and entry["leg3_crossed"] == int(
            as_planned3.sum()
        )
        assert entry["successes"] <= min(entry["fivebar_crossed"], entry["leg3_crossed"])
        assert entry["successes"] == int(mine["success"].sum())
    # not vacuous: some run made the five-bar's flip
    assert (runs["fivebar_made"] == 1).any()
    # the error plot marks both kinds of crossing at their planned instants
    import pandas as pd

    env = pd.read_parquet(tmp_path / "study" / "envelopes.parquet")
    fig = rb.plot_envelopes(env, {"fivebar": s["plans"]["fivebar"]["crossings"]}, {"fivebar": five})
    lines = [ln for ax in fig.axes for ln in ax.get_lines() if ln.get_gid() == "fivebar crossing:fivebar"]
    assert len(lines) == len(controllers) and all(ln.get_xdata()[0] == five[0] for ln in lines)
    assert legends_over_data(fig) == []  # issue 26


# --------------------------------------------------------------------------------------------
# the sweep
# --------------------------------------------------------------------------------------------
def test_sweep_areas_are_the_workspace_regions_on_the_papers_robot(tmp_path, regions):
    pytest.importorskip("dask")
    from decoupled_rrr.figures.workspace import GRID
    from decoupled_rrr.sweep import run_sweep
    from decoupled_rrr.sweep.spec import parse_spec

    x, y = GRID
    step = float(x[1] - x[0])
    spec = parse_spec(
        {
            "sample": {"R": [PAPER_DESIGN.R, 0.12]},
            "workspace": {
                "shape": "box",
                "xmin": float(x[0]),
                "xmax": float(x[-1]),
                "ymin": float(y[0]),
                "ymax": float(y[-1]),
                "resolution": step,
                "start": [-0.1, 0.45],
            },
            "torque": {"enabled": False},
            "chunks": {"designs": 1, "points": 5000},
        }
    )
    res = run_sweep(spec, tmp_path, scheduler="synchronous")
    row = res.table.iloc[0]
    w = regions
    cell = (w.x[1] - w.x[0]) * (w.y[1] - w.y[0])
    today = (w.full_rotation & w.today).sum() * cell
    gained = (w.full_rotation & w.by_crossing & ~w.today).sum() * cell
    assert row["start_mode"] == 1
    assert row["area_full_today"] == pytest.approx(today, rel=1e-12)
    assert row["area_gained_by_crossing"] == pytest.approx(gained, rel=1e-12)
    assert (
        row["area_full_mode_pos"] == row["area_full_today"]
        and row["area_full_mode_neg"] == row["area_gained_by_crossing"]
    )
    # the planner's measure (1 cm grid): 4114 cm^2 without crossing, 248 cm^2 more, +6 %
    assert round(1e4 * row["area_full_today"]) == 4114 and round(1e4 * row["area_gained_by_crossing"]) == 248
    assert row["area_gained_by_crossing"] / row["area_full_today"] == pytest.approx(0.0603, abs=5e-4)
    # the summary rows carry them too, with their units
    s = json.loads((tmp_path / "summary.json").read_text())
    for r in s["pareto"] + [s["best_all_full_rotation"] or {}]:
        if r.get("design") is not None:
            assert r["area_gained_by_crossing"] == pytest.approx(
                res.table.iloc[r["design"]]["area_gained_by_crossing"]
            )
    assert s["units"]["spec_normalised.start"] == "m"


def test_sweep_start_mode_and_areas_follow_the_start_point():
    from decoupled_rrr.sweep.kernel import evaluate_chunk
    from decoupled_rrr.sweep.results import add_crossing_areas, assemble_geometry, geometry_table
    from decoupled_rrr.sweep.sampling import design_row
    from decoupled_rrr.sweep.spec import parse_spec

    # a small box around the lens: both modes; start in mu = +1 or in the lens (mu = -1)
    ws = {"shape": "box", "xmin": -0.05, "xmax": 0.15, "ymin": 0.10, "ymax": 0.30, "resolution": 0.01}
    params = design_row(PAPER_DESIGN)[None]
    tables = {}
    for start in ([0.05, 0.25], [0.05, 0.12]):
        spec = parse_spec(
            {
                "sample": {"R": [PAPER_DESIGN.R]},
                "workspace": {**ws, "start": start},
                "torque": {"enabled": False},
            }
        )
        from decoupled_rrr.sweep.sampling import workspace_points

        pts = workspace_points(spec.workspace)
        res = evaluate_chunk(params, pts, (1, -1, 1), spec.workspace.fivebar_tol, 0)
        table = geometry_table(params, assemble_geometry({0: res}, 1))
        add_crossing_areas(spec, table)
        tables[tuple(start)] = table.iloc[0]
    up, down = tables[(0.05, 0.25)], tables[(0.05, 0.12)]
    assert (up["start_mode"], down["start_mode"]) == (1, -1)
    assert up["area_full_today"] == down["area_gained_by_crossing"] > 0
    assert up["area_gained_by_crossing"] == down["area_full_today"] > 0
    # an independent count of the lens's full-rotation points: leg 3's margin and the five-bar sine
    from decoupled_rrr.singularities import design_verdicts

    v = design_verdicts(PAPER_DESIGN, pts)
    lens = v.reach & (v.leg3_margin > 0) & (v.fivebar_sine < -spec.workspace.fivebar_tol)
    assert up["area_gained_by_crossing"] == pytest.approx(lens.sum() * 1e-4, rel=1e-9)


@pytest.mark.slow
def test_robustness_command_prints_each_kind_of_crossing_made(tmp_path, example_plan):
    """The command's lines give, per controller, the runs that made leg 3's and the five-bar's
    crossings as planned: the summary's counts (a five-bar plan only)."""
    import contextlib
    import io

    from decoupled_rrr.cli import main
    from decoupled_rrr.formats.plans import write_plan

    write_plan(example_plan, tmp_path / "fb")
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(
            ["robustness", "--plan", str(tmp_path / "fb"), "--seeds", "1", "--output", str(tmp_path / "r")]
        )
    s = json.loads((tmp_path / "r" / "summary.json").read_text())
    lines = out.getvalue().splitlines()
    assert code == 0
    for ctrl, r in s["results"]["fb"].items():
        line = next(ln for ln in lines if ln.startswith(f"fb / {ctrl}:"))
        assert (
            f"leg 3's in {r['leg3_crossed']}/{r['runs']}, the five-bar's in "
            f"{r['fivebar_crossed']}/{r['runs']}" in line
        ), line
    # the study's notebook rows say the same
    from decoupled_rrr.robustness.results import result_rows

    rows = dict(result_rows(True, s, tmp_path / "r"))
    for ctrl, r in s["results"]["fb"].items():
        assert (
            f"(leg 3's crossings as planned in {r['leg3_crossed']}, the five-bar's in {r['fivebar_crossed']})"
            in rows[f"fb, {ctrl}"]
        )


def test_plan_repr_counts_every_kind_of_crossing(example_plan):
    """The one-line repr counts the five-bar's crossing beside leg 3's, at the records' instants."""
    times = [c.time for c in example_plan.crossings]
    assert {c.kind for c in example_plan.crossings} == {"leg 3", "five-bar"}
    r = repr(example_plan)
    assert f"{len(times)} crossing(s)" in r and len(times) == len(example_plan.singular_times) + 1
    assert np.array_equal(example_plan.pole_times, times) and example_plan.pole_coefficients.shape == (
        len(times),
        3,
    )


@pytest.mark.slow
def test_simulate_reports_the_five_bar_mode_flip_where_planned(example_plan):
    """MuJoCo driven by the example's torques: the five-bar's mode (from the simulated A1, A2, C
    sites) flips once, where and the way the plan's crossing record says, and the run counts as
    tracked; a plan with C fixed has no five-bar flip planned."""
    from decoupled_rrr.planning import plan_paper
    from decoupled_rrr.simulation import simulate, simulation_summary

    r = simulate(example_plan)
    d = r.details
    five = [c for c in example_plan.crossings if c.kind == "five-bar"]
    assert len(d["planned_fivebar_flips"]) == len(five) == len(d["simulated_fivebar_flips"]) == 1
    (tp, sp), (ts, ss) = d["planned_fivebar_flips"][0], d["simulated_fivebar_flips"][0]
    assert abs(tp - five[0].time) < 1e-3 and sp == ss == five[0].modes[1] != five[0].modes[0]
    assert abs(ts - tp) < 1e-3 and r.tracked and "1 of the five-bar" in r.outcome
    assert simulation_summary(r)["simulated_fivebar_flips"] == d["simulated_fivebar_flips"]
    assert simulate(plan_paper()).details["planned_fivebar_flips"] == []
