"""Design: the paper's defaults, TOML round trip, and every bad-input path (names field and file)."""

from __future__ import annotations

import math
import re
import tomllib

import numpy as np
import pytest
from conftest import random_design, random_poses

from decoupled_rrr.design import (
    PAPER_DESIGN,
    PAPER_START_POSE,
    Design,
    design_to_toml,
    load_design,
    save_design,
)
from decoupled_rrr.errors import DesignError, InputError

# The layout of issue 2, copied verbatim: tools and tests rely on it.
ISSUE_TOML = """\
[geometry]                  # metres; O1 = (0, 0), O2 = (xO2, 0), O3 = (xO3, yO3)
R = 0.1                     # |C B3|
L1 = [0.33, 0.33, 0.33]     # |O_i A_i|, legs 1..3
L2 = [0.33, 0.33, 0.33]     # |A_i B_i|, with B1 = B2 = C
xO2 = 0.1
xO3 = 0.05
yO3 = 0.6
[mass]
m1 = [1.0, 1.0, 1.0]        # kg, links O_i A_i
m2 = [1.0, 1.0, 1.0]        # kg, links A_i B_i
I1 = [0.009, 0.009, 0.009]  # kg m^2, about each link's own centre of mass
I2 = [0.009, 0.009, 0.009]
r1 = [0.5, 0.5, 0.5]        # O_i S_1i = r1 * L1
r2 = [0.5, 0.5, 0.5]        # A_i S_2i = r2 * L2
mp = 0.5                    # kg
Ip = 0.0017                 # kg m^2, about C
rp = 0.5                    # C S_p = rp * R
[modes]
working = [1, -1, 1]        # one sign per leg; docs/conventions.md says what a sign means
"""


# --------------------------------------------------------------------------------------------
# reference values
# --------------------------------------------------------------------------------------------
def test_defaults_are_the_papers_section_3_2():
    # Briot et al. 2012, Section 3.2: R = 0.1 m; L1i = L2i = 0.33 m; xO2 = 0.1 m; xO3 = 0.05 m;
    # yO3 = 0.6 m; m1i = m2i = 1 kg; mp = 0.5 kg; I1i = I2i = 0.009 kg m^2; Ip = 0.0017 kg m^2;
    # rji = rp = 0.5.
    d = Design()
    assert d == PAPER_DESIGN
    assert d.R == 0.1
    assert d.L1 == (0.33, 0.33, 0.33) and d.L2 == (0.33, 0.33, 0.33)
    assert (d.xO2, d.xO3, d.yO3) == (0.1, 0.05, 0.6)
    assert d.m1 == (1.0, 1.0, 1.0) and d.m2 == (1.0, 1.0, 1.0)
    assert d.I1 == (0.009, 0.009, 0.009) and d.I2 == (0.009, 0.009, 0.009)
    assert d.r1 == (0.5, 0.5, 0.5) and d.r2 == (0.5, 0.5, 0.5)
    assert (d.mp, d.Ip, d.rp) == (0.5, 0.0017, 0.5)
    # default working modes, documented in docs/conventions.md
    assert d.working == (1, -1, 1)
    np.testing.assert_array_equal(d.base, [[0.0, 0.0], [0.1, 0.0], [0.05, 0.6]])


def test_paper_start_pose():
    # Section 3.2: x(t0) = [-0.1 m, 0.45 m, 90 deg]
    np.testing.assert_allclose(PAPER_START_POSE, [-0.1, 0.45, math.radians(90.0)], rtol=0, atol=1e-15)


def test_issue_layout_loads_to_the_paper_design(tmp_path):
    p = tmp_path / "paper.toml"
    p.write_text(ISSUE_TOML)
    d = load_design(p)
    assert d == PAPER_DESIGN
    assert d.source == str(p)


def test_design_is_frozen():
    with pytest.raises(AttributeError):
        PAPER_DESIGN.R = 0.2  # type: ignore[misc]


def test_replace_validates_again():
    assert PAPER_DESIGN.replace(R=0.11).R == 0.11  # R <= 0.1166: Ip >= mp (rp R)^2 (a rigid platform)
    with pytest.raises(DesignError, match="'R'"):
        PAPER_DESIGN.replace(R=-0.2)


def test_the_platforms_inertia_about_its_centre_of_mass(rng):
    # Section 3.2: Ip = 0.0017 kg m^2 about C, mp = 0.5 kg at C S_p = rp R = 0.05 m
    assert PAPER_DESIGN.Ip_com == pytest.approx(0.0017 - 0.5 * 0.05**2, rel=1e-14)
    for _ in range(20):
        d = random_design(rng)
        assert d.Ip_com >= -1e-15 and d.Ip_com + d.mp * (d.rp * d.R) ** 2 == pytest.approx(d.Ip, rel=1e-14)
        # the same body on a longer or shorter platform: its own inertia kept, Ip about C rebuilt
        R = d.R * rng.uniform(0.8, 1.0)
        e = d.replace(R=R, mp=2 * d.mp, Ip_com=d.Ip_com)
        assert e.Ip_com == pytest.approx(d.Ip_com, rel=1e-12, abs=1e-18)
        assert e.Ip == pytest.approx(d.Ip_com + 2 * d.mp * (d.rp * R) ** 2, rel=1e-14)
    # an independent engine: MuJoCo's platform body holds that inertia about its centre of mass
    mujoco = pytest.importorskip("mujoco")
    from decoupled_rrr.simulation import build_mjcf

    d = random_design(rng)
    m = mujoco.MjModel.from_xml_string(build_mjcf(d, random_poses(rng, d, 1)[0]))
    body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "platform")
    assert max(d.Ip_com, 1e-12) == pytest.approx(m.body_inertia[body].max(), rel=1e-12)


# --------------------------------------------------------------------------------------------
# TOML round trip
# --------------------------------------------------------------------------------------------
def test_round_trip_random_designs(rng, tmp_path):
    for k in range(20):
        d = random_design(rng)
        p = tmp_path / f"d{k}.toml"
        save_design(d, p)
        back = load_design(p)
        assert back == d  # exact: floats are written with repr
        assert back.working == d.working


def test_saved_file_has_the_issue_layout(tmp_path):
    p = tmp_path / "d.toml"
    save_design(PAPER_DESIGN, p)
    got = tomllib.loads(p.read_text())
    want = tomllib.loads(ISSUE_TOML)
    assert got == want
    assert list(got) == ["geometry", "mass", "modes"]
    for section in want:
        assert list(got[section]) == list(want[section])


def test_save_is_atomic_and_overwrites(tmp_path):
    p = tmp_path / "sub" / "d.toml"
    save_design(PAPER_DESIGN, p)
    save_design(PAPER_DESIGN.replace(R=0.105), p)
    assert load_design(p).R == 0.105
    assert [f.name for f in p.parent.iterdir()] == ["d.toml"]  # no temporary left behind


def test_modes_section_omitted_gives_the_default(tmp_path):
    text = ISSUE_TOML.split("[modes]")[0]
    p = tmp_path / "nomodes.toml"
    p.write_text(text)
    d = load_design(p)
    assert d.working == Design().working == (1, -1, 1)
    # and a non-default design without [modes] keeps the default modes, not something else
    p2 = tmp_path / "nomodes2.toml"
    p2.write_text(design_to_toml(PAPER_DESIGN.replace(working=(-1, -1, -1))).split("[modes]")[0])
    assert load_design(p2).working == (1, -1, 1)


# --------------------------------------------------------------------------------------------
# bad input: every path names the field (key) and the file
# --------------------------------------------------------------------------------------------
def _edit(text: str, key: str, value: str) -> str:
    """Replace the value of ``key = ...`` (first occurrence) in the issue's TOML."""
    new, n = re.subn(rf"(?m)^{re.escape(key)} = [^#\n]*", f"{key} = {value}", text, count=1)
    assert n == 1, key
    return new


def _drop(text: str, key: str) -> str:
    new, n = re.subn(rf"(?m)^{re.escape(key)} = .*\n", "", text, count=1)
    assert n == 1, key
    return new


def _load_error(tmp_path, text: str, name: str = "bad.toml") -> str:
    p = tmp_path / name
    p.write_text(text)
    with pytest.raises(DesignError) as info:
        load_design(p)
    msg = str(info.value)
    assert str(p) in msg, f"file not named in: {msg}"
    return msg


BAD_VALUES = [
    # (key, TOML value, text that must appear in the message)
    ("R", '"0.1"', "'R'"),  # string for a number
    ("xO3", "[0.05]", "'xO3'"),  # list for a number
    ("mp", "true", "'mp'"),  # boolean is not a number
    ("Ip", "{ a = 1 }", "'Ip'"),  # table for a number
    ("L1", "0.33", "'L1'"),  # number for a list
    ("I2", '"0.009"', "'I2'"),  # string for a list
    ("m2", "[1.0, 1.0]", "'m2'"),  # list of wrong length
    ("r1", "[0.5, 0.5, 0.5, 0.5]", "'r1'"),
    ("L2", '[0.33, "x", 0.33]', "L2[1]"),  # wrong type inside a list
    ("working", "[1, -1]", "'working'"),
    ("working", "1", "'working'"),
    ("R", "nan", "'R'"),  # non-finite
    ("yO3", "inf", "'yO3'"),
    ("m1", "[1.0, -inf, 1.0]", "m1[1]"),
    ("R", "-0.1", "'R'"),  # negative length
    ("R", "0.0", "'R'"),  # zero length
    ("xO2", "-0.1", "'xO2'"),  # O2 must lie along +x0
    ("L1", "[0.33, 0.33, -0.33]", "L1[2]"),
    ("L2", "[0.0, 0.33, 0.33]", "L2[0]"),
    ("m2", "[1.0, -1.0, 1.0]", "m2[1]"),  # negative mass
    ("m1", "[0.0, 1.0, 1.0]", "m1[0]"),  # zero mass
    ("mp", "-0.5", "'mp'"),
    ("I1", "[0.009, 0.009, -0.009]", "I1[2]"),  # negative inertia
    ("Ip", "-0.0017", "'Ip'"),
    ("r1", "[1.5, 0.5, 0.5]", "r1[0]"),  # ratio outside [0, 1]
    ("r2", "[0.5, -0.01, 0.5]", "r2[1]"),
    ("rp", "1.0001", "'rp'"),
    ("working", "[1, 0, 1]", "working[1]"),  # sign not +-1
    ("working", "[1, -1, 2]", "working[2]"),
    ("working", "[1, -1, true]", "working[2]"),
    ("working", '[1, "-1", 1]', "working[1]"),
    ("working", "[1, -1, 0.5]", "working[2]"),
]


@pytest.mark.parametrize("key, value, named", BAD_VALUES, ids=[f"{k}={v}" for k, v, _ in BAD_VALUES])
def test_bad_value_names_field_and_file(tmp_path, key, value, named):
    msg = _load_error(tmp_path, _edit(ISSUE_TOML, key, value))
    assert named in msg, msg


@pytest.mark.parametrize("key", ["R", "L1", "yO3", "m2", "Ip", "rp", "working"])
def test_missing_key_names_key_and_file(tmp_path, key):
    msg = _load_error(tmp_path, _drop(ISSUE_TOML, key))
    assert "missing" in msg and key in msg, msg


@pytest.mark.parametrize("section, key", [("geometry", "foo"), ("mass", "Ip2"), ("modes", "assembly")])
def test_unknown_key_names_key_and_file(tmp_path, section, key):
    bad, n = re.subn(rf"(?m)^(\[{section}\].*\n)", rf"\g<1>{key} = 1\n", ISSUE_TOML, count=1)
    assert n == 1
    msg = _load_error(tmp_path, bad)
    assert "unknown" in msg and f"{section}.{key}" in msg, msg


def test_key_in_the_wrong_section_is_unknown(tmp_path):
    # mp belongs to [mass]; moving it to [geometry] is an unknown key there and a missing one in [mass]
    bad = _drop(ISSUE_TOML, "mp").replace("yO3 = 0.6\n", "yO3 = 0.6\nmp = 0.5\n")
    msg = _load_error(tmp_path, bad)
    assert "geometry.mp" in msg, msg


def test_unknown_section_names_section_and_file(tmp_path):
    msg = _load_error(tmp_path, ISSUE_TOML + "[extra]\nx = 1\n")
    assert "extra" in msg, msg


@pytest.mark.parametrize("section", ["geometry", "mass"])
def test_missing_section_names_section_and_file(tmp_path, section):
    parts = re.split(r"(?m)^(?=\[)", ISSUE_TOML)
    text = "".join(p for p in parts if not p.startswith(f"[{section}]"))
    msg = _load_error(tmp_path, text)
    assert "missing" in msg and section in msg, msg


def test_section_that_is_not_a_table(tmp_path):
    text = "geometry = 1\n[mass]" + ISSUE_TOML.split("[mass]")[1]
    msg = _load_error(tmp_path, text)
    assert "[geometry]" in msg and "table" in msg, msg


@pytest.mark.parametrize(
    "text",
    [
        "[geometry\nR = 0.1\n",
        ISSUE_TOML.replace("R = 0.1 ", "R = 0.1 0.2 ", 1),
        ISSUE_TOML.replace("xO2 = 0.1\n", "xO2 = 0.1\nxO2 = 0.2\n"),
        ISSUE_TOML.replace("L1 = [0.33, 0.33, 0.33]", "L1 = [0.33, 0.33, 0.33"),
    ],
    ids=["unclosed-header", "two-values", "duplicate-key", "unclosed-list"],
)
def test_invalid_toml_names_the_file(tmp_path, text):
    msg = _load_error(tmp_path, text)
    assert "TOML" in msg, msg


def test_unreadable_file_names_the_file(tmp_path):
    missing = tmp_path / "nope.toml"
    with pytest.raises(DesignError) as info:
        load_design(missing)
    assert str(missing) in str(info.value)
    with pytest.raises(DesignError) as info:
        load_design(tmp_path)  # a folder, not a file
    assert str(tmp_path) in str(info.value)


def test_design_errors_are_input_errors(tmp_path):
    # the command line turns InputError into exit code 2
    assert issubclass(DesignError, InputError) and issubclass(DesignError, ValueError)


# --------------------------------------------------------------------------------------------
# the constructor validates too (no file to name)
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "changes, named",
    [
        ({"R": float("nan")}, "'R'"),
        ({"R": "0.1"}, "'R'"),
        ({"L1": (0.3, 0.3)}, "'L1'"),
        ({"L1": 0.3}, "'L1'"),
        ({"L2": (0.3, 0.3, float("inf"))}, "L2[2]"),
        ({"m1": (1.0, 0.0, 1.0)}, "m1[1]"),
        ({"I2": (0.0, -1e-9, 0.0)}, "I2[1]"),
        ({"rp": -0.5}, "'rp'"),
        ({"working": (1, 1, 0)}, "working[2]"),
        ({"working": (1, 1)}, "'working'"),
    ],
)
def test_constructor_names_the_field(changes, named):
    with pytest.raises(DesignError) as info:
        Design(**changes)
    assert named in str(info.value)


def test_boundary_values_are_accepted():
    # inertias may be zero (Ip down to mp (rp R)^2), ratios may be 0 or 1; numpy scalars and ints are numbers
    d = Design(I1=(0.0, 0.0, 0.0), Ip=0.005, r1=(0.0, 1.0, 0.5), rp=1.0, R=np.float64(0.1), yO3=1, xO3=-0.2)
    assert d.I1 == (0.0, 0.0, 0.0) and d.r1 == (0.0, 1.0, 0.5) and d.rp == 1.0
    assert isinstance(d.R, float) and isinstance(d.yO3, float)
    assert d.xO3 == -0.2  # O3 may be anywhere


def test_ints_in_toml_are_accepted(tmp_path):
    p = tmp_path / "ints.toml"
    p.write_text(_edit(_edit(ISSUE_TOML, "m1", "[1, 2, 3]"), "yO3", "1"))
    d = load_design(p)
    assert d.m1 == (1.0, 2.0, 3.0) and d.yO3 == 1.0


def test_conventions_doc_shows_the_issue_layout(tmp_path):
    # docs/conventions.md must carry the design file layout of issue 2, loadable as it stands
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "conventions.md").read_text()
    blocks = re.findall(r"```toml\n(.*?)```", doc, flags=re.S)
    assert len(blocks) == 1
    assert blocks[0] == ISSUE_TOML
    p = tmp_path / "doc.toml"
    p.write_text(blocks[0])
    assert load_design(p) == PAPER_DESIGN
