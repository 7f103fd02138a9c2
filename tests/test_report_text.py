"""The report written for its reader (issue 15): the findings first, one unit per quantity, rounded
prose, no Python in the text, every term defined where it first appears, no repeated paragraph; the
player's data; the section "Will it cross on a real robot?".

Reads the shared ``reproduce`` run (``reproduce_run.py``); the plans are recomputed here.
"""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from decoupled_rrr.design import PAPER_DESIGN
from decoupled_rrr.errors import InputError
from decoupled_rrr.geometry import inverse_geometry
from decoupled_rrr.planning import Method, plan_paper
from decoupled_rrr.report import real_robot, reproduce
from decoupled_rrr.report.player import frame_indices
from decoupled_rrr.singularities import orientation_singularities

try:
    import mujoco  # noqa: F401

    HAVE_MUJOCO = True
except ImportError:  # pragma: no cover
    HAVE_MUJOCO = False


# --------------------------------------------------------------------------------------------
# the findings first
# --------------------------------------------------------------------------------------------
def test_the_three_findings_come_first_with_number_and_unit(page, summary):
    raw, t = page.raw, page
    assert raw.index("id='verdict'") < raw.index("<h2")  # before every section
    s = orientation_singularities(PAPER_DESIGN, (-0.1, 0.45))
    sing = t.by_id["finding-singularities"]
    for phi, q in zip(np.degrees(s.phi), np.degrees(s.q13), strict=False):
        assert (
            f"{phi:.1f}°" in sing
            and f"{np.mod(q, 360):.1f}°" in sing
            and f"{q:.2f}°".replace("-", "−") in sing
        )
    assert "269°" in sing and "328°" in sing and "q₁₃" in sing
    c2 = summary["plans"]["case2"]
    tor = t.by_id["finding-torques"]
    for v in c2["peak_tau"]:
        assert f"{v:.3g}" in tor
    assert "N m" in tor and "τ₁ = τ₂ = 0" in tor and f"actuator {int(np.argmax(c2['peak_tau'])) + 1}" in tor
    opt = t.by_id["finding-optimiser"]
    cmp = summary["optimised_vs_case2"]
    assert f"{100 * cmp['reduction']:.2g} %" in opt
    assert f"{cmp['peak_tau_case2']:.3g} N m" in opt and f"{cmp['peak_tau_optimal']:.3g} N m" in opt
    # rounded for reading: no number in the findings carries more than four significant digits
    for number in re.findall(r"\d[\d.]*", t.by_id["verdict"]):
        digits = number.replace(".", "").lstrip("0")
        assert len(digits) <= 4, number


def test_no_python_in_the_prose_and_one_unit_per_quantity(page):
    text = page.text
    for bad in (
        r"\bTrue\b",
        r"\bFalse\b",
        r"\bNone\b",
        r"\bnan\b",
        r"\binf\b",
        r"converged =",
        r"ffmpeg was not",
        r"-0\.0+\b",
        r"−0\.0+\b(?! s)",
        r"\d[eE][+-]?\d",
        r"\(third column\)",
    ):
        found = re.findall(r".{0,30}" + bad + r".{0,30}", text)
        assert not found, (bad, found[:3])
    assert not re.search(r"(?<![\w.)])-\d", text), re.findall(r".{0,20}(?<![\w.)])-\d.{0,20}", text)[:3]
    # angles in degrees everywhere: "rad" only in angular velocities (rad/s) and gains (N m/rad)
    assert not re.search(r"(?<!/)\brad\b(?!/s)", text), re.findall(
        r".{0,30}(?<!/)\brad\b(?!/s).{0,10}", text
    )[:3]


def test_no_repeated_paragraphs(page):
    t = page
    long = [p for p in t.paragraphs if len(p) > 60]
    assert len(long) > 20
    seen = {}
    for p in long:
        assert p not in seen, p[:80]
        seen[p] = True
    # the headline's simulation sentence is not the simulation section's verdict either
    if "simulation-verdict" in t.by_id:
        assert t.by_id["simulation-verdict"] not in t.by_id["verdict"]


TERMS = (
    "orientation singularity",
    "Case 1",
    "Case 2",
    "peak |τ|",
    "crossing condition",
    "annulus margin",
    "feedforward",
    "assembly mode",
    "loop-closure error",
    "joint PD",
    "computed torque",
)


def test_every_term_is_defined_where_it_first_appears(page, summary):
    raw = page.raw
    body = re.sub(r"<(script|style|svg)\b.*?</\1>", "", raw, flags=re.S)
    body = body[body.index("<body>") :]
    for term in TERMS:
        if term in ("joint PD", "computed torque") and not summary["robustness"]["ran"]:
            continue
        m = re.search(re.escape(term), body, flags=re.I)
        assert m, term
        before, after = body[max(0, m.start() - 3) : m.start()].lower(), body[m.end() : m.end() + 2]
        assert before in ("<i>", "<b>") or after == " (", (term, body[m.start() - 80 : m.end() + 40])


def test_annulus_margin_is_explained(page):
    text = page.text
    i = text.index("annulus margin")
    assert "annulus" in text[i - 300 : i] and "O₃" in text[i - 300 : i] and "mm" in text[i - 60 : i]


def test_simulation_table_has_one_unit_per_column(page, summary):
    if not summary["simulation"]["ran"]:
        pytest.skip("no MuJoCo")
    raw = page.raw
    i = raw.index("id='simulation-verdict'")
    table = raw[i : raw.index("</table>", i)]
    assert "peak_phi_error_deg" in table and "peak_closure_error_m" in table
    assert " rad" not in re.sub(r"N m/rad|N m s/rad", "", table)
    for run in summary["simulation"]["runs"].values():
        assert run["outcome_text"] in html_unescape(table)


def html_unescape(s):
    import html

    return html.unescape(s)


# --------------------------------------------------------------------------------------------
# the player's data
# --------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def player(page):
    raw = page.raw
    m = re.search(r"<script type='application/json' id='pl-data'>(.*?)</script>", raw, flags=re.S)
    return json.loads(m.group(1).replace("<\\/", "</"))


def test_player_frames_are_the_plans_samples(player, summary):
    plans = {
        "case1": plan_paper(method=Method.POLYNOMIAL),
        "case2": plan_paper(),
        "optimal": plan_paper(method=Method.OPTIMAL),
    }
    assert [p["key"] for p in player["plans"]] == ["case1", "case2", "optimal"] and player[
        "selected"
    ] == "case2"
    np.testing.assert_allclose(player["base"], PAPER_DESIGN.base, atol=1e-12)
    for p in player["plans"]:
        plan = plans[p["key"]]
        k = frame_indices(plan)
        assert len(p["t"]) == len(k) == summary["player"]["frames"][p["key"]]
        np.testing.assert_allclose(p["t"], plan.trajectory.time[k], atol=6e-5)
        # every singular instant is a frame, and the frame list says which
        np.testing.assert_allclose(np.array(p["t"])[p["sing"]], plan.singular_times, atol=6e-5)
        j = inverse_geometry(PAPER_DESIGN, plan.trajectory.x[k])
        pts = np.array(p["p"]).reshape(-1, 5, 2)
        np.testing.assert_allclose(pts[:, :3], j.A, atol=6e-5)
        np.testing.assert_allclose(pts[:, 3], j.B[:, 0], atol=6e-5)
        np.testing.assert_allclose(pts[:, 4], j.B[:, 2], atol=6e-5)
        tau = np.array([np.nan if v is None else v for v in p["tau"]]).reshape(-1, 3)
        finite = np.isfinite(plan.dynamics.tau[k])
        np.testing.assert_array_equal(np.isfinite(tau), finite)  # null exactly where tau is infinite
        np.testing.assert_allclose(tau[finite], plan.dynamics.tau[k][finite], atol=6e-4)
        if p["key"] == "case1":
            assert not finite.all() and p["unbounded"]
            assert set(np.flatnonzero(~finite.all(axis=1))) == set(p["sing"])
        else:
            assert finite.all()
        at = np.array(p["p"]).reshape(-1, 5, 2)[p["sing"]]  # A3, C, B3 aligned at the singular frames
        e, u = at[:, 4] - at[:, 3], at[:, 4] - at[:, 2]
        assert np.all(np.abs(e[:, 0] * u[:, 1] - e[:, 1] * u[:, 0]) < 1e-4)


# --------------------------------------------------------------------------------------------
# Will it cross on a real robot?
# --------------------------------------------------------------------------------------------
def test_robustness_section_and_summary(page, summary):
    raw, t, text = page.raw, page, page.text
    rb = summary["robustness"]
    if not HAVE_MUJOCO:
        assert not rb["ran"] and "not available" in rb["skipped_reason"]
        assert "robustness-verdict" in t.by_id
        return
    assert rb["ran"] and rb["seeds"] == list(range(len(rb["seeds"]))) and len(rb["seeds"]) >= 1
    n = len(rb["seeds"])
    sec = text[text.index("8. Will it cross on a real robot?") : text.index("9. Beyond the paper")]
    assert f"{n} perturbed robots" in sec and "decoupled-rrr robustness" in sec and "docs/control.md" in sec
    assert "300-seed" in sec and "0.67 rad/s" in sec
    why = t.by_id["robustness-why"]
    for phrase in (
        "slow",
        "turning point of q₁₃",
        "other side of the planned one",
        "cannot be observed",
        "actuated encoders",
        "platform-angle sensor",
        "commanded acceleration",
    ):
        assert phrase in why
    assert set(rb["plans"]) == {"case2", "optimal"}
    table = raw[raw.index('id="robustness-table"') :]
    table = table[: table.index("</table>")]
    for _key, entry in rb["plans"].items():
        assert set(entry["controllers"]) == {"feedforward", "joint_pd", "computed_torque"}
        for _kind, c in entry["controllers"].items():
            assert c["runs"] == n == len(c["rows"]) and c["successes"] == sum(r["success"] for r in c["rows"])
            assert {r["seed"] for r in c["rows"]} == set(range(n))
            assert f"{c['successes']} of {n}" in table
    # what the issue-12 study found, at a glance: computed torque with the platform sensor crosses Case 2
    assert rb["plans"]["case2"]["controllers"]["computed_torque"]["successes"] == n
    assert rb["plans"]["case2"]["controllers"]["feedforward"]["successes"] < n
    assert rb["conditions"]["rate_hz"] == 1000.0 and rb["goal_tolerance"] == pytest.approx(0.05)
    assert rb["plans"]["case2"]["crossing_speeds"][0] == pytest.approx(0.6724, abs=1e-3)


def test_robustness_seeds_keyword_is_checked(tmp_path):
    for bad in (-1, 1.5, True):
        with pytest.raises(InputError, match="robustness_seeds"):
            reproduce(output=tmp_path / "out", simulation=False, frames=3, robustness_seeds=bad)


def test_robustness_skips_cleanly(tmp_path):
    res = reproduce(output=tmp_path / "out", simulation=False, frames=3, robustness_seeds=3)
    rb = res.summary["robustness"]
    assert rb["ran"] is False and "skipped on request" in rb["skipped_reason"] and rb["seeds"] == []
    text = (tmp_path / "out" / "report.html").read_text()
    assert "id='robustness-verdict'" in text and "This section was skipped on request" in text


@pytest.mark.skipif(not HAVE_MUJOCO, reason="needs MuJoCo")
def test_real_robot_runs_in_worker_processes_match_a_direct_run():
    from decoupled_rrr.simulation.closed_loop import run_closed_loop
    from decoupled_rrr.simulation.conditions import Conditions, ControllerSpec

    plans = {"case2": plan_paper(), "optimal": plan_paper(method=Method.OPTIMAL)}
    runs = real_robot.RealRobotRuns(PAPER_DESIGN, plans, 1)
    runs.start()
    out = runs.collect()
    assert out["ran"] and out["seeds"] == [0] and runs.pool is None
    c2 = plans["case2"]
    direct = run_closed_loop(
        PAPER_DESIGN,
        c2.trajectory,
        c2.dynamics.tau,
        ControllerSpec(kind="computed_torque"),
        Conditions(),
        seed=0,
    )
    (row,) = out["plans"]["case2"]["controllers"]["computed_torque"]["rows"]
    assert row["success"] == direct.success and row["peak_phi_error"] == pytest.approx(direct.peak_phi_error)
    assert math.isfinite(row["final_phi_error"])


def test_the_report_shows_a_small_envelope(reproduced):
    """The suite's one ``reproduce`` run (tests/reproduce_run.py): its envelope, figure and text."""
    import pandas as pd

    from decoupled_rrr.io.json_io import json_ready
    from decoupled_rrr.report import real_robot as rr
    from decoupled_rrr.robustness import envelope_grid as eg

    s = json.loads((reproduced.output / "summary.json").read_text())
    env = s["robustness"]["envelope"]
    assert (
        env["ran"]
        and env["seeds"] == list(range(rr.ENVELOPE_SEEDS))
        and env["grid"] == {k: list(v) for k, v in rr.ENVELOPE_VARY.items()}
    )
    cells = pd.DataFrame(env["cells"])
    assert len(cells) == 4 and (cells["runs"] == rr.ENVELOPE_SEEDS).all()
    assert env["runs_added"] == 3 * rr.ENVELOPE_SEEDS and env["runs"] == 4 * rr.ENVELOPE_SEEDS
    # the default-conditions cell is the section's own computed-torque runs of Case 2, seeds 0 and 1
    rows = s["robustness"]["plans"]["case2"]["controllers"]["computed_torque"]["rows"]
    default = cells[(cells["rate_hz"] == 1000.0) & (cells["delay_periods"] == 1)].iloc[0]
    assert default["successes"] == sum(r["success"] for r in rows if r["seed"] < rr.ENVELOPE_SEEDS)
    grid = eg.EnvelopeGrid(tuple(env["grid"]), tuple(tuple(v) for v in env["grid"].values()))
    assert env["limits"] == json_ready(eg.envelope_limits(cells, grid)["computed_torque"])
    assert (reproduced.output / "fig_envelope.png").read_bytes()[:4] == b"\x89PNG"
    text = (reproduced.output / "report.html").read_text()
    assert "id='envelope'" in text and f"on the same {rr.ENVELOPE_SEEDS} robots" in text
