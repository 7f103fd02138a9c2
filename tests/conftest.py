"""Shared fixtures and random-state factories for the test suite.

Everything random is drawn from a seeded :class:`numpy.random.Generator`, so a failing test fails
again on the next run. Other test modules import the plain functions directly::

    from conftest import random_design, random_poses, random_rotation_point, polynomial_path

Factories
---------
random_design(rng, *, working=None, full_rotation=False)
    A valid random design near the paper's proportions, for which :func:`random_poses` finds
    reachable, non-singular poses (and, with ``full_rotation=True``, points C where the platform
    can make a full turn).
random_poses(rng, design, n, *, min_sine=0.1)
    ``(n, 3)`` poses [x, y, phi] reachable in the design's working modes and away from every
    singularity: each joint angle's sine (legs, five-bar, platform) is at least ``min_sine``.
random_rotation_point(rng, design, *, margin=0.01)
    A point C, shape (2,), reached by the five-bar away from its singularities, where leg 3 can
    follow a full platform turn with ``margin`` (m) to spare.
polynomial_path(rng, pose0, *, amplitude=(0.01, 0.01, 0.3))
    A smooth random cubic trajectory starting at ``pose0``: a callable ``path(t) -> (x, xd, xdd,
    xddd)``, each of shape ``t.shape + (3,)``.

The singularity sines are computed here from the leg points directly (not with the package's
``singularity_indicators``), so that the factories do not depend on the code under test beyond
the inverse geometry.
"""

from __future__ import annotations

import html.parser
import json
import zlib
from pathlib import Path

import numpy as np
import pytest
from reproduce_run import reproduced  # noqa: F401  (fixture of page and summary)

from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE, Design
from decoupled_rrr.geometry import inverse_geometry

SEED = 20120625
"""Base seed of every random test (the paper's HAL submission date)."""


# --------------------------------------------------------------------------------------------
# parallel runs (make test: pytest -n 2 --dist loadgroup, then the serial tests alone)
# --------------------------------------------------------------------------------------------
SHARED_REPRODUCE = {
    "test_browser.py",
    "test_fivebar_everywhere.py",
    "test_folders.py",
    "test_report.py",
    "test_report_text.py",
}
"""Test files that read the one ``reproduce`` run of :mod:`reproduce_run` (made once per process):
under pytest-xdist they share a worker, so that the run is made once."""


def pytest_collection_modifyitems(config, items):
    """Each test file runs on one xdist worker (its module fixtures are made once), the files of
    :data:`SHARED_REPRODUCE` all on the same one."""
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            name = item.path.name
            item.add_marker(pytest.mark.xdist_group("reproduce" if name in SHARED_REPRODUCE else name))


# --------------------------------------------------------------------------------------------
# fixtures
# --------------------------------------------------------------------------------------------
@pytest.fixture
def rng(request) -> np.random.Generator:
    """A generator seeded from :data:`SEED` and the test's name: reproducible, distinct per test."""
    return np.random.default_rng([SEED, zlib.crc32(request.node.nodeid.encode())])


@pytest.fixture(scope="module")
def case2():
    """The paper's Case 2 (Eq. 9, the crossing plan of Section 3.2), planned once per test module."""
    from decoupled_rrr.planning import Method, plan_paper

    return plan_paper(method=Method.CROSSING)


@pytest.fixture(scope="module")
def case1():
    """The paper's Case 1 (Eq. 8, the polynomial plan: the torque unbounded at the singular
    instants), planned once per test module."""
    from decoupled_rrr.planning import Method, plan_paper

    return plan_paper(method=Method.POLYNOMIAL)


@pytest.fixture(scope="module")
def paper_plans() -> dict:
    """The paper's three plans, ``{"case1", "case2", "optimal"}``, planned once per test module
    (independently of any run that uses them)."""
    from decoupled_rrr.planning import Method, plan_paper

    return {
        "case1": plan_paper(method=Method.POLYNOMIAL),
        "case2": plan_paper(method=Method.CROSSING),
        "optimal": plan_paper(method=Method.OPTIMAL),
    }


@pytest.fixture(scope="module")
def example_plan():
    """The plan of ``examples/fivebar_crossing.toml`` (through the five-bar's singularity), planned
    once per test module."""
    from decoupled_rrr.planning import plan_motion
    from decoupled_rrr.planning.spec import load_spec

    return plan_motion(
        PAPER_DESIGN, load_spec(Path(__file__).resolve().parents[1] / "examples" / "fivebar_crossing.toml")
    )


@pytest.fixture(scope="module")
def case2_folder(case2, tmp_path_factory) -> Path:
    """Case 2's plan folder (``decoupled-rrr plan --output DIR``), written once per test module."""
    from decoupled_rrr.formats.plans import write_plan

    folder = tmp_path_factory.mktemp("plans") / "case2"
    write_plan(case2, folder)
    return folder


@pytest.fixture(scope="module")
def scherbot():
    """The Scherbot (``examples/robots/scherbot.toml``), a five-bar from its robot file."""
    from decoupled_rrr.robots import load_robot

    return load_robot(Path(__file__).resolve().parents[1] / "examples" / "robots" / "scherbot.toml")


@pytest.fixture(scope="module")
def summary(reproduced) -> dict:  # noqa: F811  (the fixture, by name)
    """The ``summary.json`` of the shared ``reproduce`` run."""
    return json.loads((reproduced.output / "summary.json").read_text())


class ReportPage(html.parser.HTMLParser):
    """A report page parsed once for every reader of it.

    Attributes
    ----------
    raw : str
        The HTML.
    tags : list of (str, dict)
        Every tag with its attributes; ``styles`` the text of the <style> elements, ``scripts``
        (attributes, text) of each <script>.
    parts, paragraphs, by_id
        The visible text (no script, style or SVG) in pieces, that of each paragraph (p, li,
        figcaption) and that of each element with an id; ``text`` all of it, whitespace collapsed.
    """

    SKIP = {"script", "style", "svg"}

    def __init__(self, raw: str):
        super().__init__(convert_charrefs=True)
        self.raw = raw
        self.tags: list[tuple[str, dict]] = []
        self.styles: list[str] = []
        self.scripts: list[tuple[dict, str]] = []
        self.parts: list[str] = []
        self.paragraphs: list[str] = []
        self.by_id: dict[str, str] = {}
        self._in_style, self._script = False, None
        self._skip, self._stack, self._p = 0, [], None
        self.feed(raw)
        self.close()
        self.text = " ".join("".join(self.parts).split())

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.append((tag, a))
        self._in_style = tag == "style"
        if tag == "script":
            self._script = (a, [])
        if tag in self.SKIP:
            self._skip += 1
        self._stack.append((tag, a.get("id"), []))
        if tag in ("p", "li", "figcaption") and self._p is None:
            self._p = (tag, [])

    def handle_endtag(self, tag):
        if tag == "style":
            self._in_style = False
        if tag == "script" and self._script is not None:
            self.scripts.append((self._script[0], "".join(self._script[1])))
            self._script = None
        while self._stack:
            t, id_, text = self._stack.pop()
            if id_:
                self.by_id[id_] = " ".join("".join(text).split())
            if self._stack:
                self._stack[-1][2].extend(text)
            if t in self.SKIP:
                self._skip -= 1
            if self._p is not None and t == self._p[0]:
                self.paragraphs.append(" ".join("".join(self._p[1]).split()))
                self._p = None
            if t == tag:
                break

    def handle_data(self, data):
        if self._in_style:
            self.styles.append(data)
        if self._script is not None:
            self._script[1].append(data)
        if self._skip:
            return
        self.parts.append(data)
        if self._stack:
            self._stack[-1][2].append(data)
        if self._p is not None:
            self._p[1].append(data)


@pytest.fixture(scope="module")
def page(reproduced) -> ReportPage:  # noqa: F811  (the fixture, by name)
    """``report.html`` of the shared ``reproduce`` run (``reproduce_run.py``), parsed."""
    return ReportPage((reproduced.output / "report.html").read_text(encoding="utf-8"))


@pytest.fixture
def paper_design() -> Design:
    """The paper's robot (Section 3.2)."""
    return PAPER_DESIGN


@pytest.fixture
def paper_pose() -> np.ndarray:
    """The paper's start pose [-0.1 m, 0.45 m, 90 deg] (Section 3.2), a fresh copy."""
    return PAPER_START_POSE.copy()


# --------------------------------------------------------------------------------------------
# geometry helpers (independent of the package's singularity code)
# --------------------------------------------------------------------------------------------
def cross2(a, b):
    """z component of the cross product of 2-D vectors, shape (...)."""
    a, b = np.asarray(a), np.asarray(b)
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def sine(a, b):
    """Sine of the angle from vector a to vector b, shape (...)."""
    return cross2(a, b) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))


def singularity_sines(design: Design, pose, *, working=None):
    """Sines of the angles that vanish at singularities, computed from the IGM's points.

    Returns ``(legs, fivebar, orientation)`` with shapes ``(..., 3)``, ``(...)``, ``(...)``: the
    angle O_i A_i B_i of each leg (Type 1), A_1 C A_2 (five-bar Type 2) and C B_3 A_3
    (orientation Type 2). NaN where a leg does not reach.
    """
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        j = inverse_geometry(design, pose, working=working, mask=True)
    O = design.base
    OA = j.A - O
    AB = j.B - j.A
    C = j.B[..., 0, :]
    with np.errstate(invalid="ignore"):
        legs = sine(OA, AB)
        fivebar = sine(C - j.A[..., 0, :], C - j.A[..., 1, :])
        orientation = sine(j.B[..., 2, :] - C, j.B[..., 2, :] - j.A[..., 2, :])
    return legs, fivebar, orientation


def wrap(a):
    """Angle(s) wrapped to (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(a, dtype=float), 2.0 * np.pi)


# --------------------------------------------------------------------------------------------
# factories
# --------------------------------------------------------------------------------------------
def _random_parameters(rng: np.random.Generator, working) -> Design:
    u = rng.uniform
    if working is None:
        working = tuple(int(s) for s in rng.choice([-1, 1], size=3))
    R = u(0.05, 0.15)
    kw = dict(
        R=R,
        L1=tuple(u(0.25, 0.45, 3)),
        L2=tuple(u(0.25, 0.45, 3)),
        xO2=u(0.05, 0.25),
        xO3=u(-0.1, 0.2),
        yO3=u(0.45, 0.75),
        m1=tuple(u(0.2, 2.0, 3)),
        m2=tuple(u(0.2, 2.0, 3)),
        I1=tuple(u(0.0, 0.02, 3)),
        I2=tuple(u(0.0, 0.02, 3)),
        r1=tuple(u(0.0, 1.0, 3)),
        r2=tuple(u(0.0, 1.0, 3)),
        mp=u(0.1, 1.0),
        Ip=u(0.0, 0.005),  # about the platform's centre of mass; made about C below
        rp=u(0.0, 1.0),
        working=working,
    )
    kw["Ip"] += kw["mp"] * (kw["rp"] * R) ** 2  # a rigid platform: Ip (about C) >= mp (rp R)^2
    return Design(**kw)


def random_design(rng: np.random.Generator, *, working=None, full_rotation: bool = False) -> Design:
    """A valid random design with reachable non-singular poses (see the module docstring).

    Parameters
    ----------
    working : sequence of 3 signs, optional
        Working modes; random if not given.
    full_rotation : bool
        Also require points C where the platform can make a full turn (leg 3 a crank-rocker
        with the platform as crank).
    """
    for _ in range(200):
        d = _random_parameters(rng, working)
        if full_rotation:
            lo = abs(d.L1[2] - d.L2[2]) + d.R
            hi = d.L1[2] + d.L2[2] - d.R
            if hi - lo < 0.05:
                continue
            try:
                random_rotation_point(rng, d, attempts=2000)
            except RuntimeError:
                continue
        try:
            random_poses(rng, d, 1, attempts=20)
        except RuntimeError:
            continue
        return d
    raise RuntimeError("random_design: no valid design found")  # pragma: no cover


def _accept(design, pose, min_sine, working=None):
    legs, fivebar, orientation = singularity_sines(design, pose, working=working)
    with np.errstate(invalid="ignore"):
        ok = (
            (np.abs(legs) >= min_sine).all(-1)
            & (np.abs(fivebar) >= min_sine)
            & (np.abs(orientation) >= min_sine)
        )
    return ok


def random_poses(
    rng: np.random.Generator,
    design: Design,
    n: int,
    *,
    min_sine: float = 0.1,
    working=None,
    attempts: int = 200,
) -> np.ndarray:
    """``(n, 3)`` reachable poses away from every singularity (see the module docstring)."""
    reach = min(design.L1[0] + design.L2[0], design.L1[1] + design.L2[1])
    cx = 0.5 * design.xO2
    found = []
    count = 0
    for _ in range(attempts):
        m = max(64, 8 * n)
        pose = np.column_stack(
            [
                rng.uniform(cx - reach, cx + reach, m),
                rng.uniform(-reach, reach, m),
                rng.uniform(-np.pi, np.pi, m),
            ]
        )
        ok = _accept(design, pose, min_sine, working)
        found.append(pose[ok])
        count += int(ok.sum())
        if count >= n:
            return np.concatenate(found)[:n]
    raise RuntimeError(f"random_poses: found only {count} of {n} poses")


def random_rotation_point(
    rng: np.random.Generator,
    design: Design,
    *,
    margin: float = 0.01,
    min_sine: float = 0.1,
    attempts: int = 200,
) -> np.ndarray:
    """A point C where the platform can turn fully with ``margin`` to spare (module docstring)."""
    O3 = design.base[2]
    lo = abs(design.L1[2] - design.L2[2]) + design.R + margin
    hi = design.L1[2] + design.L2[2] - design.R - margin
    if hi <= lo:
        raise RuntimeError("random_rotation_point: leg 3 cannot follow a full turn anywhere")
    for _ in range(max(1, attempts // 64)):
        m = 256
        r = np.sqrt(rng.uniform(lo**2, hi**2, m))
        a = rng.uniform(-np.pi, np.pi, m)
        C = O3 + np.column_stack([r * np.cos(a), r * np.sin(a)])
        # the five-bar's sines do not depend on phi; leg 3 is checked over a whole turn below
        pose = np.column_stack([C, np.zeros(m)])
        legs, fivebar, _ = singularity_sines(design, pose)
        with np.errstate(invalid="ignore"):
            ok = (np.abs(legs[:, :2]) >= min_sine).all(-1) & (np.abs(fivebar) >= min_sine)
        if ok.any():
            return C[np.flatnonzero(ok)[0]]
    raise RuntimeError("random_rotation_point: none found")


def polynomial_path(rng: np.random.Generator, pose0, *, amplitude=(0.01, 0.01, 0.3)):
    """A random cubic path x(t) = pose0 + c1 t + c2 t^2 + c3 t^3 (each |c_k| <= amplitude).

    Returns a callable ``path(t) -> (x, xd, xdd, xddd)``; each output has shape ``t.shape + (3,)``.
    Over t in [0, 1] the path stays within about 3 * amplitude of ``pose0``.
    """
    pose0 = np.asarray(pose0, dtype=float)
    amp = np.asarray(amplitude, dtype=float)
    c = rng.uniform(-1.0, 1.0, (3, 3)) * amp  # rows: c1, c2, c3

    def path(t):
        t = np.asarray(t, dtype=float)[..., None]
        x = pose0 + c[0] * t + c[1] * t**2 + c[2] * t**3
        xd = c[0] + 2 * c[1] * t + 3 * c[2] * t**2
        xdd = 2 * c[1] + 6 * c[2] * t
        xddd = np.broadcast_to(6 * c[2], x.shape).copy()
        return x, xd, xdd, xddd

    return path
