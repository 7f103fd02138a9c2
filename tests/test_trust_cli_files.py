"""Trust at the command line (issue 11), continued from ``test_trust_cli.py``: partial and stale
files, CSV and TOML quirks, designs that plan and export alike, messages in the user's terms, and
properties over malformed files and paths asserting the contract: exit code, one line on stderr, no
traceback, no NaN in what is written, nothing half-written.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_trust_cli import COLS, HEALTH, PHI_S, ROOT, SMALL, cli, csv_file, no_parts, one_line, rows, run

from decoupled_rrr.design import PAPER_DESIGN, save_design
from decoupled_rrr.errors import DesignError, InputError
from decoupled_rrr.formats.plans import PLAN_FILES, read_trajectory_csv, write_plan
from decoupled_rrr.planning import MotionSpec, plan_motion


# ---- 6. partial and stale files -----------------------------------------------------------------
def test_partial_files_of_an_interrupted_writer_are_removed_by_the_next(tmp_path):
    old = [tmp_path / ".o.csv.ab12_xyz.part", tmp_path / ".P.q9w8e7r6.part"]
    old[0].write_text("half")
    old[1].mkdir()
    (old[1] / "trajectory.csv").write_text("half")
    kept = [
        tmp_path / ".o.csv.zzzzzzzz.part",
        tmp_path / ".other.part",
        tmp_path / "x.abcdefgh.part",
        tmp_path / ".o.csv.abc.part",
        tmp_path / ".o.csv.ABCDEFGH.part",
    ]
    for k in kept:
        k.write_text("not ours")
    for p in old + kept[1:] + [old[1] / "trajectory.csv"]:
        os.utime(p, (time.time() - 3600,) * 2)
    os.utime(kept[0], (time.time() + 3600,) * 2)  # newer than the writer: may be another's at work
    run(
        "torques",
        "--trajectory",
        csv_file(tmp_path / "in.csv", rows()),
        "--output",
        "o.csv",
        cwd=tmp_path,
        code=0,
    )
    assert not any(p.exists() for p in old) and all(k.exists() for k in kept)


def test_a_sweep_with_another_spec_removes_the_slices_it_no_longer_draws(tmp_path):
    from test_sweep import small_spec

    from decoupled_rrr.sweep import parse_spec, run_sweep

    for slices in ([["R", "L2_3"], ["R", "yO3"]], [["L2_3", "yO3"]]):
        run_sweep(
            parse_spec(small_spec(plots={"slices": slices}, torque={"enabled": False})),
            tmp_path,
            scheduler="synchronous",
        )
    assert sorted(p.name for p in tmp_path.glob("slice-*.png")) == ["slice-L2_3-yO3.png"]


# ---- 7. files ---------------------------------------------------------------------------------
def test_csv_quirks(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    csv_file(a, rows())
    np.testing.assert_array_equal(
        read_trajectory_csv(csv_file(b, rows(), bom=True))[0].x, read_trajectory_csv(a)[0].x
    )
    with pytest.raises(InputError, match=r"column 'x' appears twice \(columns 2 and 11\)"):
        read_trajectory_csv(csv_file(b, [r + [1.0] for r in rows()], header=COLS + ["x"]))
    b.write_text(a.read_text().replace("0.01,", "1_000,", 1))
    with pytest.raises(InputError, match=r"line 3: column 't' is not a plain number .*'1_000'"):
        read_trajectory_csv(b)


def test_every_toml_reader_refuses_latin1_in_one_line(tmp_path):
    bad = tmp_path / "latin1.toml"
    bad.write_bytes(b"# caf\xe9\n")
    for args in (
        ["plan", "--design", bad, "--output", "P"],
        ["plan", "--spec", bad, "--output", "P"],
        ["sweep", "--spec", bad, "--output", tmp_path / "SW"],
    ):
        assert "is not UTF-8" in one_line(cli(*args)[2], args[0])
    readers = [p for p in (ROOT / "src").rglob("*.py") if "tomllib" in p.read_text()]
    assert [p.name for p in readers] == ["toml_schema.py"]  # the one reader, read_toml, decodes


def test_plan_and_export_refuse_the_same_non_rigid_platform(tmp_path):
    f = tmp_path / "d.toml"
    save_design(PAPER_DESIGN, f)
    f.write_text(re.sub(r"(?m)^Ip = \S+", "Ip = 0.0005", f.read_text()))
    msgs = [
        one_line(cli(*a)[2], a[0])
        for a in (
            ["plan", "--design", f, "--output", tmp_path / "P"],
            ["export-mjcf", "--design", f, "--output", tmp_path / "m.xml"],
        )
    ]
    assert msgs[0].split("error:")[1] == msgs[1].split("error:")[1]
    assert all(n in msgs[0] for n in ("'Ip', 'mp', 'rp', 'R'", str(f), "rigid body"))
    with pytest.raises(DesignError, match="'R'.*<= 1000 m"):  # not an OverflowError in the singularities
        PAPER_DESIGN.replace(R=1e300)


@settings(max_examples=40, deadline=None)
@given(mass=st.floats(-300, 7), inertia=st.floats(-300, 13), rp=st.floats(0, 1), R=st.floats(0.05, 0.1))
def test_a_design_that_plans_also_exports(mass, inertia, rp, R):
    """Any design Design accepts compiles in MuJoCo (export-mjcf) at a reachable pose."""
    import mujoco

    from decoupled_rrr.simulation import build_mjcf

    try:
        d = PAPER_DESIGN.replace(mp=10.0**mass, m2=(1.0, 1.0, 10.0**mass), Ip=10.0**inertia, rp=rp, R=R)
    except DesignError:
        return
    mujoco.MjModel.from_xml_string(build_mjcf(d))


# ---- 8. messages in the user's terms -------------------------------------------------------------
def test_messages_name_the_users_fields_not_internal_ones(tmp_path):
    at_rest = csv_file(tmp_path / "rest.csv", [[0, -0.1, 0.45, PHI_S[0], 0, 0, 0, 0, 0, 0]])
    line = one_line(cli("torques", "--trajectory", at_rest, "--output", tmp_path / "o.csv")[2], "torques")
    assert "line 2" in line and "add the jerk columns xddd, yddd, phiddd" in line and "(xddd)" not in line
    (tmp_path / "s.toml").write_text("[crossing]\ntimes = [1.0, 0.5]\n")
    line = one_line(cli("plan", "--spec", tmp_path / "s.toml", "--output", tmp_path / "P")[2], "plan")
    assert "[1.0, 0.5]" in line and "np.float64" not in line


# ---- properties: malformed files and paths -------------------------------------------------------
TOKENS = [
    "1_000",
    "nan",
    "inf",
    "-inf",
    "",
    "abc",
    "\u0661",
    "1e999",
    "0x10",
    " 1 ",
    "1e-320",
    "1,2",
    '"',
    "t",
]


@settings(max_examples=80, deadline=None, suppress_health_check=HEALTH)
@given(data=st.data())
def test_torques_on_a_malformed_csv_keeps_the_contract(tmp_path, data):
    text = ",".join(COLS) + "\n" + "".join(",".join(map(repr, r)) + "\n" for r in rows(4))
    for _ in range(data.draw(st.integers(1, 3))):
        lines = [line.split(",") for line in text.split("\n")]
        op = data.draw(st.sampled_from(["cell", "header", "bom", "cut", "byte", "dup"]))
        i = 0 if op == "header" else data.draw(st.integers(1, max(len(lines) - 1, 1))) % len(lines)
        j = data.draw(st.integers(0, max(len(lines[i]) - 1, 0)))
        if op in ("cell", "header"):  # one cell of one line replaced by a token
            lines[i][j] = data.draw(st.sampled_from(TOKENS))
        elif op == "byte":  # a byte that is not UTF-8
            lines[i][j] += "\udce9"
        text = "\n".join(",".join(cells) for cells in lines)
        text = {
            "bom": "\ufeff" + text,
            "cut": text[: data.draw(st.integers(0, len(text)))],
            "dup": text.replace("xdd,", "x,", 1),
        }.get(op, text)
    src, out = tmp_path / "in.csv", tmp_path / "o.csv"
    out.unlink(missing_ok=True)
    src.write_bytes(text.encode("utf-8", "surrogateescape"))
    code, _, err = cli("torques", "--trajectory", src, "--output", out)
    assert code in (0, 2) and "Traceback" not in err
    if "_" in text or "\u0661" in text:  # not a plain number (Python's float reads both)
        assert code == 2, err
    if code == 2:
        one_line(err, "torques")
        assert not out.exists()
    else:
        assert all(s.startswith("decoupled-rrr torques: warning: ") for s in err.splitlines())
        assert not np.isnan(np.genfromtxt(out, delimiter=",", skip_header=1)).any()
    no_parts(tmp_path)


VALUES = [
    "nan",
    "inf",
    "-1",
    "0",
    "1e300",
    "1e-300",
    '"x"',
    "true",
    "[]",
    "[nan, 1, 1]",
    "{ a = 1 }",
    "3.5",
    "1000000000000",
    "-1e300",
    "0.5",
]
KEYS = [
    "duration",
    "samples",
    "method",
    "phi.start_deg",
    "phi.turns",
    "crossing.rate",
    "crossing.times",
    "crossing.jerk",
    "optimal.min_segment",
    "limits.tau_max",
    "path.point",
    "path.kind",
    "nope",
    "phi.nope",
]


@settings(max_examples=40, deadline=None, suppress_health_check=HEALTH)
@given(key=st.sampled_from(KEYS), value=st.sampled_from(VALUES), cut=st.integers(0, 400))
def test_plan_on_a_malformed_spec_keeps_the_contract(tmp_path, key, value, cut):
    sections = {"": {"samples": "101"}, "phi": {}, "crossing": {}, "optimal": {}, "limits": {}, "path": {}}
    where, _, name = key.rpartition(".")
    sections[where][name] = value
    text = "".join(
        (f"[{s}]\n" if s else "") + "".join(f"{k} = {v}\n" for k, v in kv.items())
        for s, kv in sections.items()
    )
    (tmp_path / "s.toml").write_text(text[:cut] if cut < 40 else text)
    P = tmp_path / "P"
    if not P.exists():
        write_plan(plan_motion(PAPER_DESIGN, MotionSpec(samples=101)), P)
    before = {p.name: p.read_bytes() for p in P.iterdir()}
    code, _, err = cli("plan", "--spec", tmp_path / "s.toml", "--output", P)
    assert code in (0, 2, 3) and "Traceback" not in err, err
    if code == 2:
        one_line(err, "plan")
        assert {p.name: p.read_bytes() for p in P.iterdir()} == before
    else:
        assert sorted(p.name for p in P.iterdir()) == sorted(PLAN_FILES)
        assert not np.isnan(np.genfromtxt(P / "trajectory.csv", delimiter=",", skip_header=1)).any()
        json.loads(
            (P / "summary.json").read_text(), parse_constant=lambda c: pytest.fail(f"{c} in summary.json")
        )
    no_parts(tmp_path)


PARTS = ["FILE", "DIR", "FIFO", "missing", "-", "..", "P", "x" * 260, "/proc/self", "sub", "."]


@settings(max_examples=40, deadline=None, suppress_health_check=HEALTH)
@given(
    parts=st.lists(st.sampled_from(PARTS), min_size=1, max_size=3),
    cmd=st.sampled_from(["plan", "torques", "export-mjcf"]),
)
def test_any_output_path_is_written_or_refused_in_one_line(tmp_path, parts, cmd):
    root = tmp_path / "w"
    shutil.rmtree(root, ignore_errors=True)
    (root / "DIR").mkdir(parents=True)
    (root / "FILE").write_text("x")
    os.mkfifo(root / "FIFO")
    out = parts[0] if parts[0].startswith("/") else str(root / parts[0])
    out = os.path.join(out, *parts[1:])
    csv_file(tmp_path / "in.csv", rows())
    (tmp_path / "s.toml").write_text(SMALL)
    args = {
        "plan": ["--spec", tmp_path / "s.toml"],
        "torques": ["--trajectory", tmp_path / "in.csv"],
        "export-mjcf": [],
    }[cmd]
    code, _, err = cli(cmd, *args, "--output", out)
    assert code in (0, 2) and "Traceback" not in err, err
    if code == 2:
        one_line(err, cmd)
    else:
        assert os.path.isdir(out) if cmd == "plan" else os.path.isfile(out)
    no_parts(root)
