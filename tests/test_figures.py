"""Every figure defect of issue 15 fixed, each asserted on the figure itself.

Text boxes come from matplotlib's renderer (``decoupled_rrr.figures.labels.text_boxes``: the boxes
drawn into the PNG and SVG files); "no overlap" means no two boxes intersect.
"""

from __future__ import annotations

import re
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from legend_check import legends_over_data  # noqa: E402

from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE  # noqa: E402
from decoupled_rrr.figures import plots, style, tracking  # noqa: E402
from decoupled_rrr.figures.drawing import draw_robot, tidy_labels  # noqa: E402
from decoupled_rrr.figures.labels import box_hits_segment, overlapping, renderer  # noqa: E402
from decoupled_rrr.figures.svg import inline_svg  # noqa: E402
from decoupled_rrr.geometry import inverse_geometry  # noqa: E402
from decoupled_rrr.singularities import orientation_singularities  # noqa: E402

C = (-0.1, 0.45)


def _all_texts(fig):
    """Every visible text a reader sees: axes texts, titles, tick labels, axis labels, legends."""
    out = []
    for ax in fig.axes:
        out += [t for t in ax.texts if t.get_visible()]
        out += [ax.title, ax.xaxis.label, ax.yaxis.label]
        leg = ax.get_legend()
        if leg is not None:
            out += leg.get_texts()
    for leg in fig.legends:
        out += leg.get_texts()
    if fig._suptitle is not None:
        out.append(fig._suptitle)
    return [t for t in out if t.get_text()]


def _legend_labels(fig):
    legs = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None] + list(fig.legends)
    return [t.get_text() for leg in legs for t in leg.get_texts()]


def _no_overlap(fig, texts=None):
    """No two texts overprint, and no legend covers data (issue 26; ``legend_check``)."""
    pairs = overlapping(fig, texts if texts is not None else _all_texts(fig))
    assert pairs == [], [(a.get_text(), b.get_text()) for a, b in pairs]
    assert legends_over_data(fig, laid_out=True) == []  # overlapping() has just laid it out


def test_the_legend_check_finds_a_legend_over_data():
    """Not vacuous: a legend over a curve, over a filled region or over an image is found; the same
    legends beside the axes are not."""
    from matplotlib.figure import Figure

    def figure(draw, loc, anchor=None):
        fig = Figure(figsize=(4, 3), layout="constrained")
        ax = fig.add_subplot()
        draw(ax)
        ax.legend(loc=loc, bbox_to_anchor=anchor)
        return fig

    curve = lambda ax: ax.plot([0, 1], [1, 0], gid="falling", label="a curve")  # noqa: E731
    band = lambda ax: ax.fill_between([0, 1], [0.8, 0.8], [1, 1], gid="band", label="a band")  # noqa: E731
    image = lambda ax: ax.imshow(np.ones((2, 2)), gid="map") and ax.plot([], [], label="x")  # noqa: E731
    assert legends_over_data(figure(curve, "upper left")) == [("a curve", "falling")]
    assert legends_over_data(figure(band, "upper center")) == [("a band", "band")]
    assert ("x", "map") in legends_over_data(figure(image, "center"))
    for draw in (curve, band, image):
        assert legends_over_data(figure(draw, "upper left", (1.02, 1.0))) == []
    assert (
        legends_over_data(figure(curve, "lower left")) == []
    )  # the curve runs from upper left to lower right


# --------------------------------------------------------------------------------------------
# Fig. 2a / 2b
# --------------------------------------------------------------------------------------------
def test_fig2a_every_panel_marks_infinity_at_each_singular_instant(paper_plans):
    c1 = paper_plans["case1"]
    fig = plots.torque_figure(c1)
    for ax in fig.axes:
        marks = [t for t in ax.texts if t.get_gid() == "infinity"]
        assert len(marks) == len(c1.singular_times) == 2  # tau1 and tau2 too, not only tau3
        np.testing.assert_allclose(sorted(t.xy[0] for t in marks), np.sort(c1.singular_times))
        assert all("infty" in t.get_text() for t in marks)
        names = sorted(t.get_text() for t in ax.texts if t.get_gid() == "singular label")
        assert names == ["$\\phi_{s1}$", "$\\phi_{s2}$"]
    _no_overlap(fig)


def test_fig2b_names_the_crossings_and_gives_the_peaks(paper_plans):
    c2 = paper_plans["case2"]
    fig = plots.torque_figure(c2)
    t, tau = c2.trajectory.time, c2.dynamics.tau
    for i in range(3):
        ax = style.find_line(fig, f"tau{i + 1}").axes
        names = sorted(x.get_text() for x in ax.texts if x.get_gid() == "singular label")
        assert names == ["$\\phi_{s1}$", "$\\phi_{s2}$"]
        (dot,) = [ln for ln in ax.get_lines() if ln.get_gid() == "peak"]
        k = int(np.argmax(np.abs(tau[:, i])))
        assert dot.get_xdata()[0] == t[k] and dot.get_ydata()[0] == tau[k, i]
        (label,) = [x for x in ax.texts if x.get_gid() == "peak label"]
        assert f"{abs(tau[k, i]):.3g} N m" in label.get_text()
        lo, hi = ax.get_ylim()
        assert lo < tau[:, i].min() and tau[:, i].max() < hi
    _no_overlap(fig)


def test_torque_figures_register_hover_values(paper_plans):
    fig = plots.torque_figure(paper_plans["case2"])
    assert len(fig.hover_values) == 3
    ax, edges, titles = fig.hover_values[0]
    assert len(titles) == len(edges) - 1 >= 40 and titles[0].startswith("t = ") and "τ₃ = " in titles[0]


# --------------------------------------------------------------------------------------------
# Fig. 3a / 3b
# --------------------------------------------------------------------------------------------
def test_fig3a_legend_names_the_cases_and_marks_case1_crossings(paper_plans):
    c1, c2 = paper_plans["case1"], paper_plans["case2"]
    fig = plots.phi_figure(c2, reference=c1, title="Fig. 3a – Case 2 and Case 1")
    labels = _legend_labels(fig)
    assert "Case 1 (Eq. 8)" in labels and "Case 2 (Eq. 9)" in labels
    assert not any(s in " ".join(labels) for s in ("polynomial", "crossing"))  # the method names are gone
    assert "singular instant, Case 1 (Eq. 8)" in labels and "singular instant, Case 2 (Eq. 9)" in labels
    ref = style.find_lines(fig, "singular_reference")
    np.testing.assert_allclose(sorted(ln.get_xdata()[0] for ln in ref), np.sort(c1.singular_times))
    (pts,) = style.find_lines(fig, "singular_point_reference")
    np.testing.assert_allclose(pts.get_xdata(), c1.singular_times)
    np.testing.assert_allclose(
        np.mod(pts.get_ydata(), 360), np.mod(np.degrees(c1.singular_phi), 360), atol=0.05
    )
    _no_overlap(fig)


def test_fig3b_labels_the_q13_turning_points_with_their_values(paper_plans):
    c1, c2 = paper_plans["case1"], paper_plans["case2"]
    fig = plots.q13_figure(c2, reference=c1)
    s = orientation_singularities(PAPER_DESIGN, C)
    labels = style.find_texts(fig, "q13 value")
    assert len(labels) == 2
    text = " ".join(t.get_text() for t in labels)
    for q in np.degrees(s.q13):  # -91.17 deg = 268.8 deg, -32.21 deg = 327.8 deg: the paper's 269 / 328
        assert f"{q:.2f}°" in text and f"{np.mod(q, 360):.1f}°" in text
    assert "268.8°" in text and "327.8°" in text
    (dots,) = style.find_lines(fig, "singular_point")
    for t, x, y in zip(
        labels, dots.get_xdata(), dots.get_ydata(), strict=False
    ):  # each label next to its own dot
        other = [(a, b) for a, b in zip(dots.get_xdata(), dots.get_ydata(), strict=False) if (a, b) != (x, y)]
        r = renderer(fig)
        c = np.mean(t.get_window_extent(r).get_points(), axis=0)
        own = np.hypot(*(c - t.axes.transData.transform((x, y))))
        assert all(own < np.hypot(*(c - t.axes.transData.transform(o))) for o in other)
        box, frame = t.get_window_extent(r), t.axes.get_window_extent(r)
        assert frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0 and box.y1 <= frame.y1
    assert "Case 1 (Eq. 8)" in _legend_labels(fig)
    _no_overlap(fig)


# --------------------------------------------------------------------------------------------
# the optimised plan against Case 2
# --------------------------------------------------------------------------------------------
def test_fig_optimal_legend_entries_objective_and_legend_off_the_curves(paper_plans):
    c2, opt = paper_plans["case2"], paper_plans["optimal"]
    fig = plots.torque_comparison_figure(
        [c2, opt],
        labels=["Case 2", "optimised"],
        title="Case 2 against optimised",
        objective="objective: minimise the peak |τ|",
    )
    labels = _legend_labels(fig)
    assert {"Case 2", "optimised", "singular instants, Case 2", "singular instants, optimised"} <= set(labels)
    assert "minimise the peak" in fig._suptitle.get_text()
    r = renderer(fig)
    (leg,) = fig.legends
    box = leg.get_window_extent(r)
    for ax in fig.axes:  # the one legend sits outside every panel: it covers no curve
        assert not box.overlaps(ax.get_window_extent(r))
        assert "peak" in ax.get_title()
    for i, ax in enumerate(fig.axes):
        assert f"{c2.peak_tau[i]:.3g}" in ax.get_title() and f"{opt.peak_tau[i]:.3g}" in ax.get_title()
    _no_overlap(fig)


# --------------------------------------------------------------------------------------------
# the robot drawings
# --------------------------------------------------------------------------------------------
def _robot_texts(fig):
    ax = fig.axes[0]
    return ax, [t for t in ax.texts if t.get_text()]


@pytest.mark.parametrize("which", ["start", "singular 1", "singular 2"])
def test_robot_labels_do_not_overprint(which):
    s = orientation_singularities(PAPER_DESIGN, C)
    phi = PAPER_START_POSE[2] if which == "start" else s.phi[int(which[-1]) - 1]
    pose = np.array([*C, phi])
    fig = plots.robot_figure(
        PAPER_DESIGN,
        pose,
        title=f"{which}: φ = {np.degrees(phi):.2f}°, q₁₃ = −32.21°",
        singular=which != "start",
    )
    ax, texts = _robot_texts(fig)
    _no_overlap(fig, texts + [ax.title])  # B3 and phi, O3 and the title, ...
    r = renderer(fig)
    page = fig.bbox
    tb = ax.title.get_window_extent(r)
    assert page.x0 <= tb.x0 and tb.x1 <= page.x1  # the title fits the figure
    title = ax.title.get_window_extent(r)
    frame = ax.get_window_extent(r)
    j = inverse_geometry(PAPER_DESIGN, pose)
    O, A, B = PAPER_DESIGN.base, j.A, j.B
    links = [(O[i], A[i]) for i in range(3)] + [(A[i], B[i]) for i in range(3)] + [(B[0], B[2])]
    px = ax.transData.transform
    for t in texts:
        box = t.get_window_extent(r)
        assert not box.overlaps(title), t.get_text()
        assert frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0 and box.y1 <= frame.y1, (
            t.get_text()
        )
        if t.get_gid() in ("label C", "label B3") or re.fullmatch(r"label [OA]\d", t.get_gid() or ""):
            hit = [k for k, (p, q) in enumerate(links) if box_hits_segment(box, px(p), px(q))]
            assert hit == [], (t.get_text(), hit)  # no link covers a point's name (C in robot_start)


@pytest.mark.parametrize("k", [0, 1])
def test_singular_robot_marks_the_alignment(k):
    s = orientation_singularities(PAPER_DESIGN, C)
    pose = np.array([*C, s.phi[k]])
    fig = plots.robot_figure(PAPER_DESIGN, pose, title="singular", singular=True)
    (line,) = style.find_lines(fig, "alignment")
    j = inverse_geometry(PAPER_DESIGN, pose)
    A3, Cp, B3 = j.A[2], j.B[0], j.B[2]
    xy = line.get_xydata()
    d = (xy[1] - xy[0]) / np.hypot(*(xy[1] - xy[0]))
    for p in (A3, Cp, B3):  # the three points on the marked line, between its ends
        v = p - xy[0]
        assert abs(v[0] * d[1] - v[1] * d[0]) < 1e-9
        assert 0 < np.dot(v, d) < np.hypot(*(xy[1] - xy[0]))
    (text,) = style.find_texts(fig, "label aligned")
    assert "aligned" in text.get_text()
    start = plots.robot_figure(PAPER_DESIGN, PAPER_START_POSE, title="start")
    assert style.find_lines(start, "alignment") == []


def test_tidy_labels_over_a_whole_turn():
    """At every 30 deg of the paper's turn, no two labels of the robot overprint."""
    from matplotlib.figure import Figure

    for phi in np.radians(np.arange(90, 450, 30)):
        fig = Figure(figsize=(4.2, 4.2), layout="constrained")
        ax = fig.add_subplot()
        art = draw_robot(ax, PAPER_DESIGN, np.array([*C, phi]), labels=True)
        ax.set_aspect("equal")
        ax.margins(0.1)
        ax.set_title("a title")
        tidy_labels(ax, art)
        _no_overlap(fig, list(art.labels.values()) + [ax.title])


# --------------------------------------------------------------------------------------------
# the simulated runs against their plans (fake results: the figure's logic, not MuJoCo)
# --------------------------------------------------------------------------------------------
def _fake_run(plan, *, lost_at=None):
    t = np.linspace(0.0, plan.spec.duration, 3001)
    phi_plan = np.interp(t, plan.trajectory.time, plan.trajectory.x[:, 2])
    err = 1e-6 * np.sin(7 * t)
    if lost_at is not None:
        err = np.where(t > lost_at, 0.5 * (t - lost_at) * 40, err)
    C_plan = np.column_stack([np.interp(t, plan.trajectory.time, plan.trajectory.x[:, i]) for i in (0, 1)])
    planned = [[float(ts), 1] for ts in plan.singular_times]
    details = {
        "planned_flips": planned,
        "simulated_flips": planned[:1] if lost_at else planned,
        "phi_tolerance": 0.05,
        "time_phi_error_exceeded": None if lost_at is None else lost_at + 0.0026,
    }
    return SimpleNamespace(
        time=t,
        phi=phi_plan + err,
        phi_error=err,
        C=C_plan + 1e-7,
        crossings_made=lost_at is None,
        details=details,
    )


def test_simulation_figures_show_each_run_against_its_plan(paper_plans):
    runs = [
        ("Case 2, feedforward", paper_plans["case2"], _fake_run(paper_plans["case2"])),
        ("Case 1, torques clipped", paper_plans["case1"], _fake_run(paper_plans["case1"], lost_at=0.45)),
    ]
    fig = tracking.simulation_phi_figure(runs)
    for k, (_, plan, res) in enumerate(runs):
        np.testing.assert_allclose(
            style.find_line(fig, f"phi_plan_{k}").get_ydata(), np.degrees(plan.trajectory.x[:, 2])
        )
        sim = style.find_line(fig, f"phi_sim_{k}")
        assert len(sim.get_xdata()) <= 700  # thinned
        np.testing.assert_allclose(sim.get_ydata(), np.interp(sim.get_xdata(), res.time, np.degrees(res.phi)))
        marks = style.find_lines(fig, f"crossing_plan_{k}")
        np.testing.assert_allclose(sorted(m.get_xdata()[0] for m in marks), plan.singular_times)
    assert style.find_lines(fig, "lost_0") == []
    (lost,) = style.find_lines(fig, "lost_1")  # Case 1's loss is marked where it happens
    assert lost.get_xdata()[0] == pytest.approx(0.4526)
    assert "lost the motion" in fig.axes[1].get_title() and "crossed as planned" in fig.axes[0].get_title()
    _no_overlap(fig)
    fig = tracking.tracking_error_figure(runs)
    e = style.find_line(fig, "phi_error_1").get_ydata()
    assert e.max() > 100 * np.degrees(0.05)  # the loss, on a log axis
    (tol,) = style.find_lines(fig, "tolerance")
    assert tol.get_ydata()[0] == pytest.approx(np.degrees(0.05))
    assert len(style.find_lines(fig, "crossing")) == 2 * len(paper_plans["case2"].singular_times)
    assert all(ax.get_yscale() == "log" for ax in fig.axes)
    assert "m)" in fig.axes[1].get_ylabel() and "deg" in fig.axes[0].get_ylabel()
    _no_overlap(fig)


# --------------------------------------------------------------------------------------------
# the report's inline SVG
# --------------------------------------------------------------------------------------------
def test_inline_svg_ids_are_prefixed_and_unique_and_hover_bands_added(paper_plans, tmp_path):
    fig = plots.torque_figure(paper_plans["case2"])
    (path,) = [p for p in plots.save_figure(fig, tmp_path, "f2", formats=("svg",))]
    svg = inline_svg(path.read_text(), "f2", fig)
    assert svg.startswith("<svg") and svg.endswith("</svg>") and "<?xml" not in svg and "<metadata" not in svg
    ids = re.findall(r'\sid="([^"]+)"', svg)
    assert len(ids) == len(set(ids)) and all(i == "svg-f2" or i.startswith("f2-") for i in ids)
    for ref in re.findall(r"url\(#([^)]+)\)", svg) + re.findall(r'href="#([^"]+)"', svg):
        assert ref in ids  # every reference resolves inside this figure
    assert 'data-gid="tau3"' in svg
    titles = re.findall(r'<rect class="hv"[^>]*><title>([^<]+)</title></rect>', svg)
    assert len(titles) == sum(len(t) for _, _, t in fig.hover_values) and "τ₂ = " in titles[0]
    assert len(inline_svg(path.read_text(), "f2")) < 0.8 * len(path.read_text())  # trimmed
    scales = lambda t: sorted(re.findall(r"scale\([^)]*\)", t))  # noqa: E731
    assert scales(svg) == scales(path.read_text())  # glyph sizes untouched (0.015625 is not 0.02)


def test_pngs_are_twice_screen_resolution(paper_plans, tmp_path):
    from PIL import Image

    fig = plots.torque_figure(paper_plans["case2"])
    (png,) = plots.save_figure(fig, tmp_path, "f", formats=("png",))
    w, h = Image.open(png).size
    assert (w, h) == (round(9.0 * 220), round(3.8 * 220))


# --------------------------------------------------------------------------------------------
# the sweep's plots: readable labels, the paper's design on the slice
# --------------------------------------------------------------------------------------------
def _sweep_table(spec):
    pd = pytest.importorskip("pandas")
    from decoupled_rrr.sweep import PARAMETERS, sample_designs

    rows = sample_designs(spec)
    t = pd.DataFrame(rows, columns=list(PARAMETERS))
    rng = np.random.default_rng(3)
    t["fraction_full_rotation"] = rng.uniform(0, 1, len(t))
    t["all_full_rotation"] = t["fraction_full_rotation"] > 0.7
    t["peak_tau"] = rng.uniform(2, 20, len(t))
    t["pareto"] = False
    t.loc[t["fraction_full_rotation"].idxmax(), "pareto"] = True
    return t


def test_sweep_plots_speak_to_a_reader_and_mark_the_paper_design():
    pytest.importorskip("dask")
    from decoupled_rrr.sweep import design_row, parse_spec, plot_pareto, plot_slice

    spec = parse_spec(
        {
            "parameters": {"R": [0.06, 0.16], "L2_3": [0.22, 0.42], "yO3": [0.5, 0.7]},
            "sampling": {"method": "grid", "levels": {"R": 3, "L2_3": 3, "yO3": 2}},
            "workspace": {
                "shape": "box",
                "xmin": -0.12,
                "xmax": 0.06,
                "ymin": 0.30,
                "ymax": 0.48,
                "resolution": 0.03,
            },
        }
    )
    table = _sweep_table(spec)
    fig = plot_slice(spec, table, "R", "L2_3")
    ax = fig.axes[0]
    words = " ".join(
        [
            ax.get_xlabel(),
            ax.get_ylabel(),
            ax.get_title(),
            *_legend_labels(fig),
            *(a.get_ylabel() for a in fig.axes[1:]),
        ]
    )
    for raw in ("all_full_rotation", "fraction_full_rotation", "peak |tau|"):
        assert raw not in words
    assert "|C B₃|" in ax.get_xlabel() and "(m)" in ax.get_xlabel() and "|A₃ B₃|" in ax.get_ylabel()
    assert "every workspace point turns fully" in _legend_labels(fig)
    (star,) = [ln for ln in ax.get_lines() if ln.get_gid() == "paper-design"]
    row = design_row(PAPER_DESIGN)
    assert star.get_xdata()[0] == row[0] and star.get_ydata()[0] == row[6]  # R = 0.1, L2_3 = 0.33
    assert "the paper's design (Section 3.2)" in _legend_labels(fig)
    r = renderer(fig)
    (leg,) = fig.legends
    assert not leg.get_window_extent(r).overlaps(ax.get_window_extent(r))  # off the data
    assert legends_over_data(fig) == []
    fig = plot_pareto(table)
    assert legends_over_data(fig) == []
    assert fig.axes[0].get_ylabel() == "peak |τ| over the selected points (N m)"
    assert "fraction of the workspace where the platform turns fully" == fig.axes[0].get_xlabel()
