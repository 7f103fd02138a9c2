"""``decoupled-rrr reproduce``: figures drawn from the plans, the self-contained report, summary.json,
atomic output and the command line.

One real run of the command line (``reproduce --output DIR --quiet`` in a subprocess) is shared by
these tests (module-scoped fixture ``reproduced``, see ``reproduce_run.py``); the plans are
computed again here with the planner, so that what the run wrote is checked against the model and
not against itself. Failures are injected by monkeypatching one step of an in-process run.
"""

from __future__ import annotations

import base64
import io
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from reproduce_run import command

from decoupled_rrr import report
from decoupled_rrr.design import PAPER_DESIGN, save_design
from decoupled_rrr.errors import InputError
from decoupled_rrr.figures import plots as plotting
from decoupled_rrr.figures import style
from decoupled_rrr.planning import plan_paper
from decoupled_rrr.singularities import orientation_singularities

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
FIGURES = (
    "fig2a",
    "fig2b",
    "fig3a",
    "fig3b",
    "fig_optimal",
    "robot_start",
    "robot_singular_1",
    "robot_singular_2",
    "fig_workspace",
)
SIM_FIGURES = ("sim_phi", "sim_errors")

try:
    import mujoco  # noqa: F401

    HAVE_MUJOCO = True
except ImportError:  # pragma: no cover
    HAVE_MUJOCO = False


# --------------------------------------------------------------------------------------------
# fixtures
# --------------------------------------------------------------------------------------------
def _decode_data_uri(uri: str) -> tuple[str, bytes]:
    m = re.fullmatch(r"data:([\w/+.-]+);base64,([A-Za-z0-9+/=]+)", uri)
    assert m, uri[:60]
    return m.group(1), base64.b64decode(m.group(2), validate=True)


# --------------------------------------------------------------------------------------------
# figures: the data drawn is the plan's
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("case", ["case1", "case2"])
def test_torque_figure_plots_the_plans_torques(paper_plans, case):
    plan = paper_plans[case]
    fig = plotting.torque_figure(plan)
    for i in range(3):
        line = style.find_line(fig, f"tau{i + 1}")
        assert np.array_equal(line.get_xdata(), plan.trajectory.time)
        assert np.array_equal(line.get_ydata(), plan.dynamics.tau[:, i])  # inf at Case 1's singular samples
    singular = style.find_lines(fig, "singular")
    assert len(singular) == 3 * len(plan.singular_times) == 6
    xs = sorted({float(ln.get_xdata()[0]) for ln in singular})
    np.testing.assert_array_equal(xs, np.sort(plan.singular_times))


def test_fig2a_is_unbounded_and_clipped_fig2b_is_finite(paper_plans):
    c1, c2 = paper_plans["case1"], paper_plans["case2"]
    tau3 = style.find_line(plotting.torque_figure(c1), "tau3").get_ydata()
    assert np.isinf(tau3).sum() == len(c1.singular_times)
    ax = style.find_line(plotting.torque_figure(c1), "tau3").axes
    lo, hi = ax.get_ylim()
    assert np.isfinite([lo, hi]).all() and hi < np.nanmax(
        np.abs(tau3[np.isfinite(tau3)])
    )  # clipped, spikes leave the axes
    tau3b = style.find_line(plotting.torque_figure(c2), "tau3").get_ydata()
    assert np.all(np.isfinite(tau3b))
    ax = style.find_line(plotting.torque_figure(c2), "tau3").axes
    assert ax.get_ylim()[1] >= tau3b.max() and ax.get_ylim()[0] <= tau3b.min()  # nothing of Case 2 hidden


def test_phi_and_q13_figures_plot_the_plan(paper_plans):
    c1, c2 = paper_plans["case1"], paper_plans["case2"]
    fig = plotting.phi_figure(c2, reference=c1)
    np.testing.assert_array_equal(style.find_line(fig, "phi").get_ydata(), np.degrees(c2.trajectory.x[:, 2]))
    np.testing.assert_array_equal(
        style.find_line(fig, "phi_reference").get_ydata(), np.degrees(c1.trajectory.x[:, 2])
    )
    marks = style.find_lines(fig, "singular_phi")
    np.testing.assert_allclose([m.get_ydata()[0] for m in marks], np.degrees(c2.singular_phi))
    # phi runs from 90 to 450 deg and the singular angles are the model's
    y = style.find_line(fig, "phi").get_ydata()
    assert y[0] == pytest.approx(90.0) and y[-1] == pytest.approx(450.0)
    s = np.degrees(orientation_singularities(PAPER_DESIGN, (-0.1, 0.45)).phi)
    np.testing.assert_allclose(np.sort(np.mod(np.degrees(c2.singular_phi), 360)), s, atol=1e-9)

    fig = plotting.q13_figure(c2, reference=c1)
    q = style.find_line(fig, "q13").get_ydata()
    np.testing.assert_array_equal(q, np.degrees(np.unwrap(c2.dynamics.q[:, 2])))
    # Fig. 3b: q13 oscillates, its extremes are at the singular instants
    k = np.searchsorted(c2.trajectory.time, c2.singular_times)
    assert {int(np.argmin(q)), int(np.argmax(q))} == set(k.tolist())


def test_comparison_figure_plots_both_plans(paper_plans):
    c2, opt = paper_plans["case2"], paper_plans["optimal"]
    fig = plotting.torque_comparison_figure([c2, opt])
    for i in range(3):
        np.testing.assert_array_equal(
            style.find_line(fig, f"tau{i + 1}_0").get_ydata(), c2.dynamics.tau[:, i]
        )
        np.testing.assert_array_equal(
            style.find_line(fig, f"tau{i + 1}_1").get_ydata(), opt.dynamics.tau[:, i]
        )


def test_robot_figure_draws_the_pose():
    from decoupled_rrr.geometry import inverse_geometry

    phi_s = orientation_singularities(PAPER_DESIGN, (-0.1, 0.45)).phi[0]
    pose = np.array([-0.1, 0.45, phi_s])
    fig = plotting.robot_figure(PAPER_DESIGN, pose, title="singular")
    j = inverse_geometry(PAPER_DESIGN, pose)
    plat = style.find_line(fig, "platform").get_xydata()
    np.testing.assert_allclose(plat, [j.B[0], j.B[2]])
    # singular: C, B3 and A3 aligned
    e, u = j.B[2] - j.B[0], j.B[2] - j.A[2]
    assert abs(e[0] * u[1] - e[1] * u[0]) < 1e-12


def test_animation_frames(paper_plans, tmp_path):
    from PIL import Image

    from decoupled_rrr.figures import animation

    plan = paper_plans["case2"]
    t = animation.frame_times(plan, 9)
    assert set(plan.singular_times.tolist()) <= set(t.tolist()) and np.all(np.diff(t) > 0)
    assert t[0] == 0.0 and t[-1] == plan.spec.duration
    res = animation.animate(plan, tmp_path, frames=9, mp4=False)
    assert res.mp4 is None and not (tmp_path / "animation.mp4").exists()
    gif = Image.open(res.gif)
    assert gif.n_frames == len(res.times) == len(t) and gif.size == res.size == (640, 288)
    assert gif.info["loop"] == 0 and abs(gif.info["duration"] - 1000 / res.fps) <= 10  # GIF counts in 10 ms
    frames = []
    for k in range(gif.n_frames):
        gif.seek(k)
        frames.append(np.asarray(gif.convert("RGB")))
    assert all(
        not np.array_equal(a, b) for a, b in zip(frames, frames[1:], strict=False)
    )  # every frame moves

    # the right panel: the cursor (a black vertical line) moves to the right from frame to frame
    def cursor_column(img):
        dark = (img[:, 300:, :].max(axis=2) < 40).sum(axis=0)
        return 300 + int(np.argmax(dark))

    cols = [cursor_column(f) for f in frames[1:-1]]
    assert cols == sorted(cols) and cols[-1] > cols[0]


def test_animation_legend_is_off_the_torques(paper_plans, tmp_path, monkeypatch):
    """No legend over data (issue 26): the frames' figure, caught as the animation lays it out; in
    the torque panel's upper right the legend covered the optimised plan's tau3."""
    from legend_check import legends_over_data

    from decoupled_rrr.figures import animation

    figures, freeze = [], animation._freeze_background
    monkeypatch.setattr(
        animation, "_freeze_background", lambda fig, **kw: figures.append(fig) or freeze(fig, **kw)
    )
    animation.animate(paper_plans["optimal"], tmp_path, frames=5, mp4=False)
    (fig,) = figures
    assert fig.axes[1].get_legend() is not None and legends_over_data(fig) == []


def test_segment_coefficients_rebuild_phi(paper_plans):
    """s_k times Delta_k plus phi_k is the planner's phi law on each segment."""
    plan = paper_plans["case2"]
    s, delta = report.segment_coefficients(plan)
    knots = plan.motion.phi.knots
    phi_k = plan.motion.phi.evaluate(knots)[0]
    for k in range(len(delta)):
        t = np.linspace(knots[k], knots[k + 1], 7)
        rebuilt = phi_k[k] + delta[k] * np.polyval(s[k][::-1], t - knots[k])
        np.testing.assert_allclose(rebuilt, plan.motion.phi.evaluate(t)[0], rtol=0, atol=1e-9)
    # s_k runs from 0 to 1 on its segment (Eq. 9)
    for k in range(len(delta)):
        h = knots[k + 1] - knots[k]
        assert s[k][0] == pytest.approx(0.0, abs=1e-12)
        assert np.polyval(s[k][::-1], h) == pytest.approx(1.0, abs=1e-9)


def test_implied_singular_angles():
    # Delta = 30, 120, 210 deg: s2' = 30/120, s3' = 120/210 -> 120 and 240 deg
    a, b = report.implied_singular_angles(30 / 120, 120 / 210, start_deg=90.0)
    assert (a, b) == (pytest.approx(120.0), pytest.approx(240.0))


# --------------------------------------------------------------------------------------------
# the command line run
# --------------------------------------------------------------------------------------------
def test_cli_run_exit_code_quiet_and_files(reproduced):
    assert reproduced.returncode == 0
    assert reproduced.stdout == "" and reproduced.stderr == ""  # --quiet: no bar, no message
    names = {p.name for p in reproduced.output.iterdir()}
    for stem in FIGURES:
        assert f"{stem}.png" in names and f"{stem}.svg" in names
    assert {"animation.gif", "summary.json", "report.html"} <= names
    if shutil.which("ffmpeg"):
        assert "animation.mp4" in names
    assert not [n for n in names if n.endswith(".part") or n.startswith(".")]
    assert not list(reproduced.output.parent.glob(".out.*"))  # no temporary folder left beside it


def test_cli_run_time(reproduced):
    # the budget: < 60 s on 2 cores; CPU time of the command (and its ffmpeg), not wall time,
    # so that a loaded test machine does not make it fail
    assert reproduced.cpu_seconds < 60.0, reproduced.cpu_seconds


def test_written_images_are_valid(reproduced):
    from PIL import Image

    stems = FIGURES + (SIM_FIGURES if HAVE_MUJOCO else ())
    for stem in stems:
        data = (reproduced.output / f"{stem}.png").read_bytes()
        assert data.startswith(PNG_SIGNATURE)
        im = Image.open(io.BytesIO(data))
        assert im.size[0] >= 900  # 2x: 220 dpi
        im.verify()
        svg = (reproduced.output / f"{stem}.svg").read_text()
        assert svg.lstrip().startswith("<?xml") and "<svg" in svg
    gif = Image.open(reproduced.output / "animation.gif")
    assert gif.format == "GIF" and 60 <= gif.n_frames <= 95
    frames = set()
    for k in range(0, gif.n_frames, 10):
        gif.seek(k)
        frames.add(gif.convert("RGB").tobytes())
    assert len(frames) > 3  # it moves


def test_mp4_is_h264(reproduced):
    if not shutil.which("ffprobe"):
        pytest.skip("ffprobe is missing")
    out = subprocess.run(
        [
            "ffprobe",
            "-v",
            "error",
            "-select_streams",
            "v:0",
            "-count_frames",
            "-show_entries",
            "stream=codec_name,nb_read_frames",
            "-of",
            "json",
            str(reproduced.output / "animation.mp4"),
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    stream = json.loads(out.stdout)["streams"][0]
    assert stream["codec_name"] == "h264" and int(stream["nb_read_frames"]) > 60


def test_permissions_are_ordinary(reproduced):
    import os
    import stat

    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(reproduced.output.stat().st_mode) == 0o777 & ~umask
    assert stat.S_IMODE((reproduced.output / "report.html").stat().st_mode) == 0o666 & ~umask


# --------------------------------------------------------------------------------------------
# the report is self-contained
# --------------------------------------------------------------------------------------------
REFERENCE_ATTRS = (
    "src",
    "href",
    "srcset",
    "poster",
    "data",
    "action",
    "formaction",
    "background",
    "xlink:href",
)


def test_report_has_no_external_reference(page):
    text, parsed = page.raw, page
    refs = []
    for tag, attrs in parsed.tags:
        for a in REFERENCE_ATTRS:
            if a in attrs and attrs[a] is not None:
                refs.append((tag, a, attrs[a]))
        if "style" in attrs:
            parsed.styles.append(attrs["style"])
    assert refs, "no references parsed at all"
    for tag, a, v in refs:
        v = v.strip()
        assert not re.match(r"(?i)(https?:|//|file:|ftp:|ws:)", v), (tag, a, v[:80])
        # only data: URIs and in-page anchors: nothing that the browser would fetch
        assert v.startswith("data:") or v.startswith("#"), (tag, a, v[:80])
    for css in parsed.styles:
        for url in re.findall(r"url\(\s*['\"]?([^'\")]+)", css):
            assert url.startswith("data:") or url.startswith("#"), url
        assert "@import" not in css
    # and nowhere in the text outside the embedded payloads
    stripped = re.sub(r"data:[\w/+.-]+;base64,[A-Za-z0-9+/=]+", "data:", text)
    assert "http://" not in stripped.replace("http://www.w3.org/2000/svg", "")  # the SVG namespace is a name
    assert "https://" not in stripped
    assert not re.search(r"(?:src|href)\s*=\s*['\"]//", stripped)


def test_report_scripts_are_the_player_only_and_allowed_by_hash(page):
    """Two script elements: the player's data (JSON, not executed) and its small inline script,
    which the page's Content-Security-Policy allows by its SHA-256 and nothing else."""
    import hashlib

    from decoupled_rrr.report.player import player_script

    text, parsed = page.raw, page
    assert len(parsed.scripts) == 2 and text.lower().count("<script") == 2
    (data_attrs, data), (code_attrs, code) = parsed.scripts
    assert data_attrs == {"type": "application/json", "id": "pl-data"} and "src" not in code_attrs
    json.loads(data)
    assert code == player_script() and len(code) < 16_000  # small, and the shipped file byte for byte
    assert not re.search(r"fetch\(|XMLHttpRequest|WebSocket|import\(|eval\(|new Function|\.src\s*=", code)
    (csp,) = [
        a["content"]
        for t, a in parsed.tags
        if t == "meta" and a.get("http-equiv") == "Content-Security-Policy"
    ]
    digest = base64.b64encode(hashlib.sha256(code.encode()).digest()).decode()
    assert f"script-src 'sha256-{digest}'" in csp and "default-src 'none'" in csp
    assert "unsafe-inline" not in csp.split("script-src")[1].split(";")[0]


def test_report_ids_are_unique(page):
    parsed = page
    ids = [attrs["id"] for _, attrs in parsed.tags if attrs.get("id")]
    assert len(ids) == len(set(ids)), sorted(i for i in ids if ids.count(i) > 1)
    anchors = [
        attrs["href"][1:]
        for tag, attrs in parsed.tags
        if tag == "a" and attrs.get("href", "").startswith("#")
    ]
    assert anchors and set(anchors) <= set(ids)  # the table of contents points at sections that exist
    for tag, attrs in parsed.tags:  # every reference inside the inline SVGs resolves in the page
        for a in ("href", "xlink:href"):
            if tag == "use" and attrs.get(a):
                assert attrs[a][1:] in ids


def _svgs(text) -> dict:
    return {
        m.group(1): m.group(0) for m in re.finditer(r'<svg [^>]*id="svg-([\w-]+)".*?</svg>', text, flags=re.S)
    }


def test_report_figures_are_inline_svg_with_full_size_links(page, summary):
    text, parsed = page.raw, page
    svgs = _svgs(text)
    want = set(FIGURES) | (set(SIM_FIGURES) if summary["simulation"]["ran"] else set())
    want |= {"fig_envelope"} if summary["robustness"].get("envelope", {}).get("ran") else set()  # issue 25
    assert set(svgs) == want == set(summary["figures"])
    assert [t for t, a in parsed.tags if t == "img"] == []  # no raster image, no GIF in the page
    links = {a["href"] for t, a in parsed.tags if t == "a" and "full" in a.get("class", "")}
    assert links == {f"#fig-{stem}" for stem in want}  # each figure links to its full-size view
    for stem in ("fig2a", "fig2b", "fig_optimal"):  # torque plots: hover values
        titles = re.findall(r'<rect class="hv"[^>]*><title>(t = [^<]+)</title>', svgs[stem])
        assert len(titles) >= 120 and all("N m" in t for t in titles)


def test_report_embeds_the_files_written(reproduced, page):
    """The figures in the page are the SVG files in the folder, trimmed (and with hover bands)."""
    from decoupled_rrr.figures.svg import inline_svg

    text = page.raw
    svgs = _svgs(text)
    for stem, svg in svgs.items():
        want = inline_svg((reproduced.output / f"{stem}.svg").read_text(encoding="utf-8"), stem)
        assert re.sub(r'<g class="hover">.*?</g></svg>$', "</svg>", svg) == want


def test_report_size(reproduced):
    size = (reproduced.output / "report.html").stat().st_size
    assert size < 1_000_000, size  # the issue: below 1 MB (it was 1.7 MB with the GIF embedded)


def test_report_content_comes_from_the_model(page, summary, paper_plans):
    text = page.raw
    sing = summary["singularities"]
    for v in sing["phi_deg"]:
        assert f"{v:.6g}" in text
    for v in summary["paper_comparison"]["singular_angles"]["model_q13_deg_0_360"]:
        assert f"{v:.6g}" in text
    # the paper's printed values with their model counterparts
    for printed in ("269", "328", "441.8819", "0.169", "2.44", "3.8429", "−506.5084"):
        assert printed in text
    c2 = paper_plans["case2"]
    assert f"{c2.peak_tau[2]:.3g}" in text and f"{c2.peak_tau.max():.3g}" in text
    assert f"{paper_plans['optimal'].peak_tau.max():.3g}" in text
    for section in (
        "design",
        "singularities",
        "paper",
        "figures",
        "animation",
        "simulation",
        "optimal",
        "robustness",
    ):
        assert f"id='{section}'" in text
    assert "I_r4" in text and "I_r3" in text and "kg m" in text
    if summary["simulation"]["ran"]:
        assert "crosses both singularities" in text
    else:
        assert "skipped" in text


# --------------------------------------------------------------------------------------------
# summary.json
# --------------------------------------------------------------------------------------------
def test_summary_fields(summary, reproduced):
    for key in (
        "generator",
        "version",
        "paper",
        "design",
        "start_pose",
        "singularities",
        "plans",
        "optimised_vs_case2",
        "paper_comparison",
        "simulation",
        "animation",
        "files",
        "timings",
        "robustness",
        "player",
        "figures",
    ):
        assert key in summary
    assert summary["generator"] == "decoupled-rrr reproduce"
    assert set(summary["plans"]) == {"case1", "case2", "optimal"}
    assert sorted(summary["files"]) == sorted(p.name for p in reproduced.output.iterdir())
    assert set(summary["timings"]) == {name for name, _ in report.STEPS[:-2]}  # the steps before summary.json
    assert summary["design"]["R"] == PAPER_DESIGN.R and summary["design"]["working"] == list(
        PAPER_DESIGN.working
    )


def test_summary_consistent_with_plans(summary, paper_plans):
    s = orientation_singularities(PAPER_DESIGN, (-0.1, 0.45))
    np.testing.assert_allclose(summary["singularities"]["phi"], s.phi, rtol=1e-13)
    np.testing.assert_allclose(summary["singularities"]["q13_deg"], np.degrees(s.q13), rtol=1e-12)
    for name, plan in paper_plans.items():
        p = summary["plans"][name]
        assert p["method"] == plan.method.value
        assert p["unbounded"] == plan.unbounded
        np.testing.assert_allclose(p["singular_times"], plan.singular_times, rtol=1e-9)
        np.testing.assert_allclose(p["singular_phi"], plan.singular_phi, rtol=1e-9)
        if plan.unbounded:  # Case 1 has no peak (null), but the coefficient c of |tau| ~ c/|t - t_s|
            assert p["peak_tau"] == [None] * 3 and p["rms_tau"] == [None] * 3 and p["peak_tau_max"] is None
            np.testing.assert_allclose(p["pole_coefficient_Nms"], plan.pole_coefficients, rtol=1e-7)
        else:
            np.testing.assert_allclose(p["peak_tau"], plan.peak_tau, rtol=1e-7)
        np.testing.assert_allclose(
            p["power_coefficients"], plan.motion.phi.power_coefficients(), rtol=1e-7, atol=1e-9
        )
    assert summary["plans"]["case1"]["unbounded"] and not summary["plans"]["case2"]["unbounded"]
    s_coef, _ = report.segment_coefficients(paper_plans["case2"])
    np.testing.assert_allclose(summary["plans"]["case2"]["s_coefficients"], s_coef, rtol=1e-9, atol=1e-9)
    cmp = summary["optimised_vs_case2"]
    assert cmp["peak_tau_case2"] == pytest.approx(paper_plans["case2"].peak_tau.max(), rel=1e-9)
    assert cmp["peak_tau_optimal"] == pytest.approx(paper_plans["optimal"].peak_tau.max(), rel=1e-7)
    assert cmp["peak_tau_optimal"] < cmp["peak_tau_case2"]
    assert cmp["reduction"] == pytest.approx(1 - cmp["peak_tau_optimal"] / cmp["peak_tau_case2"])


def test_paper_comparison_findings(summary):
    """The explanations in the report rest on these computed facts."""
    pc = summary["paper_comparison"]
    sa = pc["singular_angles"]
    # the printed 269/328 deg are q13 at the singular configurations (to the printed precision) ...
    np.testing.assert_allclose(sa["model_q13_deg_0_360"], report.PAPER_SINGULAR_DEG, atol=0.5)
    # ... not phi: the model's phi is far from them, in either working mode of leg 3
    assert np.min(np.abs(np.subtract(sa["model_phi_deg"], report.PAPER_SINGULAR_DEG))) > 20
    assert np.min(np.abs(np.subtract.outer(sa["other_leg3_mode_phi_deg"], report.PAPER_SINGULAR_DEG))) > 5
    # the printed coefficients of s2 and s3 imply the model's singular angles
    np.testing.assert_allclose(sa["implied_by_printed_coefficients_deg"], sa["model_phi_deg"], atol=0.05)
    co = pc["coefficients"]
    rel = np.array(co["relative_difference"], dtype=float)
    assert np.nanmax(np.abs(rel[0])) < 1e-4  # s1 agrees to the printed digits
    assert np.nanmax(np.abs(rel)) < 0.02  # every printed coefficient within 2 %
    # the printed s3's degree-4..7 coefficients follow from its printed degree-1, -2 ones
    np.testing.assert_allclose(
        co["s3_high_order_from_printed_low_order"],
        [report.PAPER_S_COEFFICIENTS[2][n] for n in range(4, 8)],
        rtol=1e-4,
    )
    # every printed polynomial ends at s = 1 (so the printed "s1(tf1) = 0.0318" is not a value of s1)
    for e in co["end_values"]:
        assert e["printed"][0] == pytest.approx(1.0, abs=2e-3)
        assert e["ours"][0] == pytest.approx(1.0, abs=1e-9)
    # the paper's tau1 = tau2 = 0: not in the model
    assert min(pc["tau12_claim"]["case2_peak_tau"][:2]) > 1.0
    # Case 1: |tau3| |t - t_s| about constant next to each singular instant (a simple pole)
    for p in pc["case1_pole"]:
        prods = [s["product"] for s in p["samples"] if abs(s["dt"]) <= 2.5e-3]
        assert p["tau3_at_t_s"] is None  # infinite -> null in strict JSON
        assert max(prods) / min(prods) < 1.5


def test_simulation_verdict(summary):
    sim = summary["simulation"]
    if not HAVE_MUJOCO:
        assert not sim["ran"] and "skipped" in sim["skipped_reason"]
        return
    assert sim["ran"]
    runs = sim["runs"]
    assert runs["case2_feedforward"]["crossings_made"] and runs["case2_feedback"]["crossings_made"]
    assert runs["optimal_feedforward"]["crossings_made"]
    assert not runs["case1_clipped"]["crossings_made"]
    assert runs["case2_feedback"]["peak_phi_error"] < runs["case2_feedforward"]["peak_phi_error"]
    assert runs["case2_feedforward"]["peak_closure_error"] < 1e-6
    assert sim["all_as_expected"]


# --------------------------------------------------------------------------------------------
# atomic output
# --------------------------------------------------------------------------------------------
def _boom(*args, **kwargs):
    raise RuntimeError("injected failure")


def _tree(folder: Path) -> dict:
    return {
        p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


@pytest.mark.parametrize("step", ["_step_animation", "_step_report"])
def test_failure_midway_leaves_no_folder(tmp_path, monkeypatch, step):
    out = tmp_path / "out"
    monkeypatch.setattr(report.job, step, _boom)
    with pytest.raises(RuntimeError, match="injected"):
        report.reproduce(output=out, simulation=False, frames=3)
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []  # no temporary folder left either


def test_failure_keeps_the_previous_folder(tmp_path, monkeypatch, reproduced):
    out = tmp_path / "out"
    quick = {"simulation": False, "frames": 3, "robustness_seeds": 0}  # the folder's fate, not its runs
    shutil.copytree(reproduced.output, out)  # a folder `reproduce` wrote (the suite's one run)
    (out / "marker.txt").write_text("from the first run")
    before = _tree(out)
    monkeypatch.setattr(report.job, "_step_summary", _boom)
    with pytest.raises(RuntimeError, match="injected"):
        report.reproduce(output=out, **quick)
    assert _tree(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    # a successful run replaces the folder as a whole
    monkeypatch.undo()
    report.reproduce(output=out, **quick)
    assert not (out / "marker.txt").exists() and (out / "report.html").exists()


def test_interrupt_leaves_no_folder(tmp_path, monkeypatch):
    def interrupt(run):
        raise KeyboardInterrupt

    out = tmp_path / "out"
    monkeypatch.setattr(report.job, "_step_figures", interrupt)
    with pytest.raises(KeyboardInterrupt):
        report.reproduce(output=out, simulation=False, frames=3)
    assert list(tmp_path.iterdir()) == []


def test_refuses_to_replace_a_foreign_folder(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("precious")
    with pytest.raises(InputError, match="refusing"):
        report.reproduce(output=out, simulation=False, frames=3)
    assert (out / "thesis.tex").read_text() == "precious"


# --------------------------------------------------------------------------------------------
# another design: the numbers follow the model, progress bar, no simulation
# --------------------------------------------------------------------------------------------
def test_other_design_numbers_follow_the_model(tmp_path, capsys):
    design = PAPER_DESIGN.replace(yO3=0.62, R=0.09)
    res = report.reproduce(design, output=tmp_path / "out", simulation=False, progress=True, frames=4)
    err = capsys.readouterr().err
    assert "reproduce" in err and "report.html" in err  # the progress bar names its steps
    s = orientation_singularities(design, (-0.1, 0.45))
    np.testing.assert_allclose(res.summary["singularities"]["phi"], s.phi, rtol=1e-13)
    assert not np.allclose(
        np.degrees(s.phi), res.summary["paper_comparison"]["singular_angles"]["paper_deg"], atol=1
    )
    text = (tmp_path / "out" / "report.html").read_text()
    for v in np.degrees(s.phi):
        assert f"{v:.6g}" in text
    assert "differs from the paper" in text
    assert "skipped on request" in text and res.summary["simulation"]["ran"] is False
    c2 = plan_paper(design)
    assert res.summary["plans"]["case2"]["peak_tau"] == pytest.approx(c2.peak_tau.tolist(), rel=1e-9)


def test_missing_simulation_is_said_in_the_report(tmp_path, monkeypatch):
    """Without MuJoCo (or without the simulation module) the run completes and says what was skipped."""
    monkeypatch.setitem(sys.modules, "mujoco", None)  # `import mujoco` now raises ImportError
    res = report.reproduce(output=tmp_path / "out", frames=3)
    sim = res.summary["simulation"]
    assert sim["ran"] is False and "not available" in sim["skipped_reason"]
    text = (tmp_path / "out" / "report.html").read_text()
    assert "not available" in text and "id='simulation-verdict'" in text.replace('"', "'")
    rb = res.summary["robustness"]  # and so is the section on a real robot
    assert (
        rb["ran"] is False and "not available" in rb["skipped_reason"] and "id='robustness-verdict'" in text
    )


# --------------------------------------------------------------------------------------------
# command line errors
# --------------------------------------------------------------------------------------------
def _cli(*args, timeout=120):
    return subprocess.run(command() + list(args), capture_output=True, text=True, timeout=timeout)


def test_cli_help():
    r = _cli("reproduce", "--help")
    assert r.returncode == 0
    for opt in ("--design", "--output", "--quiet", "--no-simulation", "--robustness-seeds"):
        assert opt in r.stdout


@pytest.mark.parametrize(
    "content, message",
    [
        (None, "cannot read design file"),
        ("[geometry\nR = ", "not valid TOML"),
        ("[geometry]\nR = 0.1\n", "missing"),
    ],
)
def test_cli_bad_design_file(tmp_path, content, message):
    path = tmp_path / "design.toml"
    if content is not None:
        path.write_text(content)
    out = tmp_path / "out"
    r = _cli("reproduce", "--design", str(path), "--output", str(out), "--quiet")
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and message in r.stderr
    assert not out.exists()


def test_cli_design_that_cannot_turn(tmp_path):
    path = tmp_path / "design.toml"
    save_design(PAPER_DESIGN.replace(L2=(0.33, 0.33, 0.05)), path)
    out = tmp_path / "out"
    r = _cli("reproduce", "--design", str(path), "--output", str(out), "--quiet")
    assert r.returncode == 2 and "Traceback" not in r.stderr and "full turn" in r.stderr
    assert not out.exists()


def test_cli_foreign_output_folder(tmp_path):
    (tmp_path / "keep.txt").write_text("x")
    r = _cli("reproduce", "--output", str(tmp_path), "--quiet")
    assert r.returncode == 2 and "Traceback" not in r.stderr and "refusing" in r.stderr
    assert (tmp_path / "keep.txt").read_text() == "x"
