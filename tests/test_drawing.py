"""Drawing: the lines drawn are the IGM's points; the region image is the region computed."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from conftest import random_design, random_poses
from legend_check import legends_over_data

pytest.importorskip("matplotlib")
from matplotlib.figure import Figure  # noqa: E402

from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE  # noqa: E402
from decoupled_rrr.errors import UnreachableError  # noqa: E402
from decoupled_rrr.figures.drawing import draw_robot  # noqa: E402
from decoupled_rrr.figures.rotation_region import REGION_COLORS, draw_rotation_region  # noqa: E402
from decoupled_rrr.geometry import inverse_geometry  # noqa: E402
from decoupled_rrr.singularities import full_rotation_region  # noqa: E402


def _ax():
    return Figure().add_subplot()


def _lines_by_gid(ax):
    return {ln.get_gid(): ln for ln in ax.get_lines()}


@pytest.mark.parametrize("labels", [False, True])
def test_drawn_lines_are_the_igm_points(rng, labels):
    for _ in range(4):
        d = random_design(rng)
        for pose in random_poses(rng, d, 3):
            ax = _ax()
            art = draw_robot(ax, d, pose, labels=labels)
            j = inverse_geometry(d, pose)
            O, A, B = d.base, j.A, j.B
            for i in range(3):
                np.testing.assert_allclose(art.proximal[i].get_xydata(), [O[i], A[i]], rtol=0, atol=1e-15)
                np.testing.assert_allclose(art.distal[i].get_xydata(), [A[i], B[i]], rtol=0, atol=1e-15)
            np.testing.assert_allclose(art.platform.get_xydata(), [B[0], B[2]], atol=1e-15)
            np.testing.assert_allclose(art.joints.get_xydata(), [A[0], A[1], A[2], B[0], B[2]], atol=1e-15)
            np.testing.assert_allclose(art.base.get_xydata(), O, atol=0)
            # legs 1 and 2 end at C, the platform has length R and angle phi
            np.testing.assert_allclose(
                art.distal[0].get_xydata()[1], art.distal[1].get_xydata()[1], atol=1e-15
            )
            cb = np.diff(art.platform.get_xydata(), axis=0)[0]
            assert np.hypot(*cb) == pytest.approx(d.R, rel=1e-12)
            assert np.angle(np.exp(1j * (np.arctan2(cb[1], cb[0]) - pose[2]))) == pytest.approx(
                0.0, abs=1e-12
            )
            # the artists are on the axes, found by their gid
            by_gid = _lines_by_gid(ax)
            for name in (
                "proximal1",
                "proximal2",
                "proximal3",
                "distal1",
                "distal2",
                "distal3",
                "platform",
                "joints",
                "base",
            ):
                assert name in by_gid


def test_working_modes_change_the_drawing(rng):
    d = random_design(rng, working=(1, 1, 1))
    pose = random_poses(rng, d, 1)[0]
    flipped = (-1, -1, -1)
    try:
        j = inverse_geometry(d, pose, working=flipped)
    except UnreachableError:  # pragma: no cover - same reach for both modes
        pytest.fail("both working modes reach the same pose")
    art = draw_robot(_ax(), d, pose, working=flipped)
    for i in range(3):
        np.testing.assert_allclose(art.proximal[i].get_xydata()[1], j.A[i], atol=1e-15)
    assert not np.allclose(art.proximal[0].get_xydata()[1], inverse_geometry(d, pose).A[0])


def test_labels_name_every_point_angle_and_axis():
    ax = _ax()
    art = draw_robot(ax, PAPER_DESIGN, PAPER_START_POSE, labels=True)
    want = {"O1", "O2", "O3", "A1", "A2", "A3", "B3", "C", "q11", "q12", "q13", "phi", "x0", "y0"}
    assert set(art.labels) == want
    j = inverse_geometry(PAPER_DESIGN, PAPER_START_POSE)
    points = {
        "O1": PAPER_DESIGN.base[0],
        "O2": PAPER_DESIGN.base[1],
        "O3": PAPER_DESIGN.base[2],
        "A1": j.A[0],
        "A2": j.A[1],
        "A3": j.A[2],
        "C": j.B[0],
        "B3": j.B[2],
    }
    for name, _p in points.items():
        t = art.labels[name]
        assert t.get_text() == ("$C$" if name == "C" else f"${name[0]}_{name[1]}$")
        # each label sits next to its own point: closer to it than to any other point
        dist = {k: np.hypot(*(np.array(t.get_position()) - q)) for k, q in points.items()}
        assert min(dist, key=dist.get) == name, (name, dist)
    assert "q_{11}" in art.labels["q11"].get_text() and "phi" in art.labels["phi"].get_text()
    assert all(t in ax.texts for t in art.labels.values())


def test_angle_arcs_run_from_x0_to_the_link():
    art = draw_robot(_ax(), PAPER_DESIGN, PAPER_START_POSE, labels=True)
    j = inverse_geometry(PAPER_DESIGN, PAPER_START_POSE)
    centers = {
        "q11": PAPER_DESIGN.base[0],
        "q12": PAPER_DESIGN.base[1],
        "q13": PAPER_DESIGN.base[2],
        "phi": j.B[0],
    }
    ends = {"q11": j.q[0], "q12": j.q[1], "q13": j.q[2], "phi": PAPER_START_POSE[2]}
    for name, arc in art.angles.items():
        xy = arc.get_xydata() - centers[name]
        r = np.hypot(xy[:, 0], xy[:, 1])
        np.testing.assert_allclose(r, r[0], rtol=1e-12)  # a circular arc about the joint
        a = np.arctan2(xy[:, 1], xy[:, 0])
        assert a[0] == pytest.approx(0.0, abs=1e-12)  # starts on the x0 direction
        assert a[-1] == pytest.approx(ends[name], abs=1e-12)  # ends on the link
        assert np.all(np.diff(np.unwrap(a)) * np.sign(ends[name]) >= 0)  # the short way, monotone


def test_no_labels_by_default():
    ax = _ax()
    art = draw_robot(ax, PAPER_DESIGN, PAPER_START_POSE)
    assert art.labels == {} and art.angles == {} and art.guides == [] and len(ax.texts) == 0
    assert len(ax.get_lines()) == 9


def test_artists_can_be_removed():
    # the animation redraws the robot each frame by removing the previous one
    ax = _ax()
    art = draw_robot(ax, PAPER_DESIGN, PAPER_START_POSE, labels=True)
    n = len(ax.get_children())
    for a in art.all():
        a.remove()
    assert len(ax.texts) == 0 and len(ax.get_lines()) == 0
    assert len(ax.get_children()) == n - len(art.all())


def test_draw_robot_errors():
    with pytest.raises(UnreachableError) as info:
        draw_robot(_ax(), PAPER_DESIGN, [0.05, -0.4, 0.3])
    assert info.value.leg == 3
    with pytest.raises(ValueError, match="shape"):
        draw_robot(_ax(), PAPER_DESIGN, np.array([PAPER_START_POSE] * 2))


def test_region_image_is_the_region():
    x = np.linspace(-0.6, 0.7, 53)
    y = np.linspace(-0.6, 0.7, 41)
    with np.errstate(invalid="ignore", divide="ignore"):
        region = full_rotation_region(PAPER_DESIGN, x, y)
        ax = _ax()
        art = draw_rotation_region(ax, PAPER_DESIGN, region, start=PAPER_START_POSE)
    data = np.asarray(art.image.get_array())
    want = np.where(region.full_rotation, 2, np.where(region.reachable, 1, 0))
    np.testing.assert_array_equal(data, want)
    assert set(np.unique(data)) == {0, 1, 2}
    # pixels centred on the grid, y upwards
    dx, dy = x[1] - x[0], y[1] - y[0]
    np.testing.assert_allclose(
        art.image.get_extent(), [x[0] - dx / 2, x[-1] + dx / 2, y[0] - dy / 2, y[-1] + dy / 2]
    )
    assert art.image.origin == "lower"
    # each category has its colour
    rgba = art.image.to_rgba(data)
    from matplotlib.colors import to_rgba

    for k in range(3):
        np.testing.assert_allclose(rgba[data == k][0], to_rgba(REGION_COLORS[k]))
    np.testing.assert_array_equal(art.base.get_xydata(), PAPER_DESIGN.base)
    start = _lines_by_gid(ax)["start"]
    np.testing.assert_array_equal(start.get_xydata(), [PAPER_START_POSE[:2]])
    # the paper's start is drawn inside the full-rotation region
    ix, iy = np.argmin(np.abs(x - PAPER_START_POSE[0])), np.argmin(np.abs(y - PAPER_START_POSE[1]))
    assert data[iy, ix] == 2
    assert ax.get_legend() is not None and legends_over_data(ax.figure) == []  # issue 26


def test_region_fivebar_singularity_curve_is_where_the_sine_vanishes():
    from conftest import singularity_sines

    x = np.linspace(-0.3, 0.4, 71)
    y = np.linspace(-0.2, 0.5, 71)
    with np.errstate(invalid="ignore", divide="ignore"):
        region = full_rotation_region(PAPER_DESIGN, x, y)
        art = draw_rotation_region(_ax(), PAPER_DESIGN, region, legend=False)
    assert art.fivebar is not None
    pts = np.vstack([p for seg in art.fivebar.allsegs[0] for p in [seg]])
    assert len(pts) > 10
    _, fivebar, _ = singularity_sines(PAPER_DESIGN, np.column_stack([pts, np.zeros(len(pts))]))
    # contour points are linear interpolations on a 0.01 m grid: the sine there is small, except
    # next to O1 and O2, where legs 1 and 2 (L1 = L2) fold and the sine jumps
    far = (
        np.min(np.hypot(*(pts[:, None, :] - PAPER_DESIGN.base[None, :2, :]).transpose(2, 0, 1)), axis=1)
        > 0.02
    )
    assert far.sum() > 10
    assert np.nanmax(np.abs(fivebar[far])) < 0.05
    # the analytic singular point C = (xO2 / 2, sqrt(L1^2 - (L2 - xO2 / 2)^2)) lies on the curve
    c = np.array([0.05, np.sqrt(0.33**2 - 0.28**2)])
    assert np.min(np.hypot(*(pts - c).T)) < 0.01


def test_core_modules_do_not_import_drawing_or_matplotlib():
    code = (
        "import sys, decoupled_rrr, decoupled_rrr.design, decoupled_rrr.geometry, decoupled_rrr.kinematics, "
        "decoupled_rrr.singularities, decoupled_rrr.dynamics; "
        "bad = [m for m in ('matplotlib', 'decoupled_rrr.figures.drawing') if m in sys.modules]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr


def test_docs_figure_script_draws_the_start_pose(tmp_path):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "docs" / "make_figures.py"
    spec = importlib.util.spec_from_file_location("make_figures", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    fig = mod.conventions_figure()
    lines = _lines_by_gid(fig.axes[0])
    j = inverse_geometry(PAPER_DESIGN, PAPER_START_POSE)
    np.testing.assert_allclose(lines["platform"].get_xydata(), [j.B[0], j.B[2]], atol=1e-15)
    assert {t.get_gid() for t in fig.axes[0].texts} >= {"label O1", "label q13", "label phi", "label x0"}
    out = mod.save(fig, tmp_path / "c.png")
    assert out.stat().st_size > 10_000
    # the region figure on a coarse grid
    region_fig = mod.rotation_region_figure(n=41)
    img = region_fig.axes[0].images[0]
    assert np.asarray(img.get_array()).shape == (41, 41)
    assert legends_over_data(fig) == [] and legends_over_data(region_fig) == []  # issue 26
