"""The command line as a user runs it: subprocesses, exit codes, files written, errors."""

from __future__ import annotations

import csv
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from decoupled_rrr.design import PAPER_DESIGN, save_design
from decoupled_rrr.dynamics import inverse_dynamics
from decoupled_rrr.singularities import full_rotation, orientation_singularities

ROOT = Path(__file__).resolve().parents[1]
EXE = shutil.which("decoupled-rrr", path=str(Path(sys.executable).parent)) or "decoupled-rrr"


def run(*args, check_code=None):
    p = subprocess.run([EXE, *map(str, args)], capture_output=True, text=True, timeout=120)
    if check_code is not None:
        assert p.returncode == check_code, (p.returncode, p.stdout, p.stderr)
    return p


def assert_clean_error(p, *needles):
    assert p.returncode == 2, (p.returncode, p.stdout, p.stderr)
    assert "Traceback" not in p.stderr
    for n in needles:
        assert n in p.stderr, p.stderr


def test_help_lists_the_commands():
    p = run("--help", check_code=0)
    for cmd in ("singularities", "torques", "plan", "simulate", "export-mjcf", "reproduce", "sweep"):
        assert cmd in p.stdout


# ---- singularities ---------------------------------------------------------------------------
def test_singularities_json_matches_the_library():
    p = run("singularities", "--x", -0.1, "--y", 0.45, "--json", check_code=0)
    out = json.loads(p.stdout)
    s = orientation_singularities(PAPER_DESIGN, (-0.1, 0.45))
    fr = full_rotation(PAPER_DESIGN, (-0.1, 0.45))
    assert out["phi_singular_rad"] == pytest.approx(s.phi.tolist(), abs=1e-12)
    assert out["phi_singular_rad"] == sorted(out["phi_singular_rad"])
    assert all(0 <= v < 2 * math.pi for v in out["phi_singular_rad"])
    assert out["full_rotation"] is True
    assert out["q13_range_rad"] == pytest.approx(list(fr.q13_range))


def test_singularities_with_a_design_file_that_cannot_turn(tmp_path):
    f = tmp_path / "short_leg3.toml"
    save_design(PAPER_DESIGN.replace(L1=(0.33, 0.33, 0.15), L2=(0.33, 0.33, 0.15)), f)
    out = json.loads(
        run("singularities", "--design", f, "--x", -0.1, "--y", 0.45, "--json", check_code=0).stdout
    )
    assert out["full_rotation"] is False and out["q13_range_rad"] is None and "leg 3" in out["reason"]


def test_singularities_text_output():
    p = run("singularities", "--x", -0.1, "--y", 0.45, check_code=0)
    assert "128.527" in p.stdout and "356.548" in p.stdout and "full rotation: yes" in p.stdout


def test_singularities_outside_workspace_is_exit_2(tmp_path):
    """One "out of reach" message, whether the command takes a point C or a pose: the leg and its reach."""
    reach = "is out of reach of leg 1: |O1B1| must lie in [|L1-L2|, L1+L2] = [0, 0.66] m"
    p = run("singularities", "--x", 1.0, "--y", 0.45)
    assert_clean_error(p, "point C (x=1 m, y=0.45 m) " + reach)
    assert_clean_error(
        run("export-mjcf", "--pose", "1", "0.45", "0", "--output", tmp_path / "x.xml"),
        "pose (x=1 m, y=0.45 m, phi=0 rad) " + reach,
    )


def test_bad_design_file_is_exit_2_naming_key(tmp_path):
    f = tmp_path / "bad.toml"
    save_design(PAPER_DESIGN, f)
    text = f.read_text()
    assert "R = 0.1 " in text
    f.write_text(text.replace("R = 0.1 ", "R = -0.1 "))
    p = run("singularities", "--design", f, "--x", -0.1, "--y", 0.45)
    assert_clean_error(p, str(f), "'R'", "> 0")


# ---- torques -----------------------------------------------------------------------------------
def write_csv(path, header, rows):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)


COLS = ["t", "x", "y", "phi", "xd", "yd", "phid", "xdd", "ydd", "phidd"]


def regular_rows(n=20):
    t = np.linspace(0, 1, n)
    rows = []
    for tk in t:
        phi = 1.0 + 0.5 * tk
        rows.append([tk, -0.1 + 0.01 * tk, 0.45, phi, 0.01, 0.0, 0.5, 0.0, 0.0, 0.0])
    return rows


def test_torques_round_trip_matches_the_library(tmp_path):
    src, out = tmp_path / "in.csv", tmp_path / "out.csv"
    rows = regular_rows()
    write_csv(src, COLS + ["comment"], [r + ["x"] for r in rows])
    run("torques", "--trajectory", src, "--output", out, check_code=0)
    a = np.genfromtxt(out, delimiter=",", names=True)
    for c in ("q11_rad", "q12_rad", "q13_rad", "qd11_rad_s", "qdd13_rad_s2", "tau1_Nm", "tau2_Nm", "tau3_Nm"):
        assert c in a.dtype.names
    arr = np.array(rows)
    r = inverse_dynamics(PAPER_DESIGN, arr[:, 1:4], arr[:, 4:7], arr[:, 7:10])
    assert np.allclose(np.column_stack([a["tau1_Nm"], a["tau2_Nm"], a["tau3_Nm"]]), r.tau, rtol=1e-15)
    assert np.allclose(np.column_stack([a["q11_rad"], a["q12_rad"], a["q13_rad"]]), r.q)


@pytest.mark.parametrize(
    "mutate, needle",
    [
        (lambda h, r: (h[:-1], [x[:-1] for x in r]), "missing column(s) phidd"),
        (
            lambda h, r: (h, r[:3] + [r[3][:4] + ["abc"] + r[3][5:]] + r[4:]),
            "line 5: column 'xd' is not a number",
        ),
        (lambda h, r: (h, r[:2] + [[r[1][0]] + r[2][1:]] + r[3:]), "line 4: t = "),
        (lambda h, r: (h, r[:6] + [r[6][:1] + [1.5] + r[6][2:]] + r[7:]), "line 8"),
        (lambda h, r: (h, r[:2] + [r[2][:3] + [""] + r[2][4:]] + r[3:]), "line 4: column 'phi' is empty"),
        (
            lambda h, r: (h, r[:2] + [r[2][:3] + ["nan"] + r[2][4:]] + r[3:]),
            "line 4: column 'phi' is not finite",
        ),
    ],
    ids=["missing-column", "non-numeric", "t-not-increasing", "unreachable", "empty-cell", "nan"],
)
def test_torques_malformed_file_names_the_line(tmp_path, mutate, needle):
    src, out = tmp_path / "in.csv", tmp_path / "out.csv"
    h, r = mutate(list(COLS), [list(map(float, x)) for x in regular_rows()])
    write_csv(src, h, r)
    p = run("torques", "--trajectory", src, "--output", out)
    assert_clean_error(p, needle)
    assert not out.exists()
    assert not list(tmp_path.glob(".out.csv*"))  # no temporary left behind


def test_torques_missing_file_is_exit_2(tmp_path):
    assert_clean_error(
        run("torques", "--trajectory", tmp_path / "nope.csv", "--output", tmp_path / "o.csv"), "cannot read"
    )


# ---- plan --------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def paper_plan_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("plan")
    run("plan", "--output", d, check_code=0)
    return d


def test_plan_writes_summary_and_trajectory(paper_plan_dir):
    s = json.loads((paper_plan_dir / "summary.json").read_text())
    assert s["method"] == "crossing"
    assert s["singular_phi"] == pytest.approx(
        orientation_singularities(PAPER_DESIGN, (-0.1, 0.45)).phi.tolist(), abs=1e-12
    )
    assert len(s["singular_times"]) == 2 and s["max_condition_residual"] < 1e-12
    a = np.genfromtxt(paper_plan_dir / "trajectory.csv", delimiter=",", names=True)
    assert np.all(np.isin(np.round(s["singular_times"], 12), np.round(a["time_s"], 12)))
    peak = [np.abs(a[f"tau{i}_Nm"]).max() for i in (1, 2, 3)]
    # the summary's peaks are of the continuous motion (issue 20): the samples' maxima, or just above
    assert np.all(np.array(s["peak_tau"]) >= peak) and peak == pytest.approx(s["peak_tau"], rel=1e-4)


def test_plan_output_feeds_back_into_torques(paper_plan_dir, tmp_path):
    out = tmp_path / "again.csv"
    run("torques", "--trajectory", paper_plan_dir / "trajectory.csv", "--output", out, check_code=0)
    a = np.genfromtxt(paper_plan_dir / "trajectory.csv", delimiter=",", names=True)
    b = np.genfromtxt(out, delimiter=",", names=True)
    for i in (1, 2, 3):
        assert np.allclose(a[f"tau{i}_Nm"], b[f"tau{i}_Nm"], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(
    "spec",
    sorted(
        p.name
        for p in (ROOT / "examples").glob("*.toml")
        if p.name != "sweep.toml"
        and not p.name.startswith("robustness")
        and not p.name.endswith("_time.toml")
    ),
)
def test_example_specs_plan(spec, tmp_path):
    run("plan", "--spec", ROOT / "examples" / spec, "--output", tmp_path, check_code=0)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["method"] in ("polynomial", "crossing", "optimal")
    assert s["unbounded"] == (s["method"] == "polynomial")


@pytest.mark.parametrize(
    "text, needle",
    [
        ("methd = 'crossing'\n", "unknown key 'methd'"),
        ("[phi]\nturn = 1\n", "unknown key phi.turn"),
        ("[path]\nkind = 'fixed'\npoint = [0.9, 0.45]\n", "leaves the workspace of the five-bar"),
        ("[path]\nkind = 'segment'\nstart = [-0.1, 0.45]\nend = [0.1, 0.05]\n", "t = "),
        ("duration = 'long'\n", "duration must be a finite number"),
        ("method = 'fast'\n", "method must be one of"),
        ("[path]\nkind = 'circle'\ncenter = [0, 0.4]\n", "needs path.radius"),
        ("[limits]\ntau_max = [1, 2]\n", "limits.tau_max must be a list of 3 numbers"),
    ],
    ids=[
        "unknown-key",
        "unknown-subkey",
        "outside",
        "type1-or-outside",
        "wrong-type",
        "bad-method",
        "missing",
        "bad-list",
    ],
)
def test_unplannable_spec_is_exit_2(tmp_path, text, needle):
    spec = tmp_path / "spec.toml"
    spec.write_text(text)
    p = run("plan", "--spec", spec, "--output", tmp_path / "out")
    assert_clean_error(p, needle)
    assert not (tmp_path / "out" / "summary.json").exists()


def test_plan_loads_no_library_it_does_not_use(tmp_path):
    """``decoupled-rrr plan`` (the paper's Case 2 into a folder) imports none of the optional or heavy
    libraries (issue 24: its start-up is numpy's and its own work): no scipy, matplotlib, pandas,
    numba, CasADi, MuJoCo, Dask or Pinocchio, nor ``numpy.ma`` (which ``np.unique`` imports: about
    10 ms), and it still writes the folder. Called in a process that goes on (``main(argv)``), the
    command leaves the garbage collector as it was (``cli.main`` freezes it only as the program)."""
    code = (
        "import gc, sys\nfrom decoupled_rrr.cli import main\ncode = main(['plan', '--output', sys.argv[1]])\n"
        "heavy = {'scipy', 'matplotlib', 'pandas', 'numba', 'casadi', 'mujoco', 'dask', 'pinocchio'}\n"
        "loaded = heavy & {m.split('.')[0] for m in sys.modules} | {'numpy.ma'} & set(sys.modules)\n"
        "print(code, sorted(loaded), gc.get_freeze_count())"
    )
    out = tmp_path / "P"
    r = subprocess.run([sys.executable, "-c", code, str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == "0 [] 0"
    assert (out / "trajectory.csv").stat().st_size > 0
