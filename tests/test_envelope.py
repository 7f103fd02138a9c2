"""The crossing envelope (decoupled_rrr.robustness.crossing_envelope, issue 25 item 1): --vary's errors, the
grid, common random numbers (the same robot at every condition), the tables against pandas and
scipy, the limits against a plain-loop oracle and a hand-made table, resume and reuse of parts keyed
by condition, the folder read back, the heat map's data and the command line. One envelope (Case 2,
computed torque, 2 x 2 conditions, 2 seeds: 8 closed-loop runs) is run once for the module."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from legend_check import legends_over_data
from pandas.testing import assert_frame_equal
from process_group import alive_in_group
from scipy import stats

from decoupled_rrr import robustness as rb
from decoupled_rrr.design import PAPER_DESIGN, design_to_toml
from decoupled_rrr.errors import InputError
from decoupled_rrr.formats.folders import FolderKind, folder_kind
from decoupled_rrr.formats.plans import write_plan
from decoupled_rrr.io.json_io import json_ready
from decoupled_rrr.planning import MotionSpec, plan_motion
from decoupled_rrr.robustness import crossing_envelope as ev
from decoupled_rrr.robustness import envelope_grid as eg
from decoupled_rrr.robustness import envelope_plots as ep
from decoupled_rrr.simulation.closed_loop import run_closed_loop
from decoupled_rrr.simulation.conditions import Conditions, Sensor, perturbed_design

ROOT = Path(__file__).resolve().parents[1]
EXE = shutil.which("decoupled-rrr", path=str(Path(sys.executable).parent)) or "decoupled-rrr"

SPEC_TEXT = 'seed = 3\nseeds = 2\n[[controllers]]\nkind = "computed_torque"\n'
VARY = ["rate_hz=250,1000", "delay_periods=1,3"]


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    root = tmp_path_factory.mktemp("envelope")
    write_plan(plan_motion(PAPER_DESIGN, MotionSpec()), root / "case2")
    (root / "spec.toml").write_text(SPEC_TEXT)
    return root


@pytest.fixture(scope="module")
def reference(folders):
    spec = rb.load_spec(folders / "spec.toml")
    return rb.run_envelope(
        spec, [folders / "case2"], folders / "env", vary=VARY, scheduler="synchronous", chunk=2
    )


def _parts(out: Path) -> list[Path]:
    return sorted(out.glob("chunks/envelope-*/part-*.parquet"))


# ---- --vary and the grid ---------------------------------------------------------------------
@pytest.mark.parametrize(
    "texts, named",
    [
        (["rate_hz"], "'rate_hz'"),
        (["=1,2"], "'=1,2'"),
        (["rate=1,2"], "--vary rate:"),
        (["rate_hz=250,abc"], "'abc'"),
        (["rate_hz=250,,500"], "empty value"),
        (["delay_periods=1.5"], "'1.5'"),
        (["encoder_bits=2"], "encoder_bits"),
        (["mass_error=1.5"], "mass_error"),
        (["sensors=platform"], "sensors"),
        (["rate_hz=500,500.0"], "500 is given twice"),
        (["rate_hz=500", "rate_hz=1000"], "rate_hz is given twice"),
        ([], "at least one --vary"),
    ],
)
def test_bad_vary_is_one_line_naming_the_field_or_value(texts, named):
    with pytest.raises(InputError) as exc:
        eg.parse_vary(texts)
    msg = str(exc.value)
    assert named in msg and "\n" not in msg, msg


def test_grid_combinations_replace_the_spec_conditions():
    grid = eg.parse_vary(["rate_hz=250,1000", "sensors=actuators,actuators+platform", "length_error=0,1e-3"])
    assert len(grid) == 8 and grid.values[1] == ((Sensor.ACTUATORS,), (Sensor.ACTUATORS, Sensor.PLATFORM))
    base = Conditions(viscous=0.03)
    conds = grid.conditions(base)
    combos = grid.combinations()
    assert combos[1] == {"rate_hz": 250.0, "sensors": (Sensor.ACTUATORS,), "length_error": 1e-3}
    for combo, c in zip(combos, conds, strict=True):
        assert c == dataclasses.replace(base, **combo) and c.viscous == 0.03
    assert grid.as_dict()["sensors"] == [["actuators"], ["actuators", "platform"]]
    # 2 kHz is valid on its own but not with the default 0.2 ms step: the combination is named
    fast = eg.parse_vary(["rate_hz=1000,2000"])
    with pytest.raises(InputError, match=r"--vary at rate_hz=2000: .*timestep"):
        fast.conditions(Conditions())
    assert fast.conditions(Conditions(timestep=1e-4))[1].steps_per_period == 5


def test_the_same_robot_at_every_condition():
    """Common random numbers: one seed, one robot; an error bound scales the same draws."""
    base = Conditions()

    def robot(c, seed=17):
        return perturbed_design(PAPER_DESIGN, c, np.random.default_rng(seed))

    same = robot(base)
    for change in (
        {"rate_hz": 250.0},
        {"delay_periods": 3},
        {"encoder_bits": 12},
        {"sensors": ("actuators",)},
        {"viscous": 0.05, "coulomb": 0.1},
    ):
        assert design_to_toml(robot(dataclasses.replace(base, **change))) == design_to_toml(same), change
    assert design_to_toml(robot(base, seed=18)) != design_to_toml(same)
    double = robot(
        dataclasses.replace(base, length_error=2 * base.length_error, mass_error=2 * base.mass_error)
    )
    for name in ("L1", "L2", "R"):
        d1 = np.asarray(getattr(same, name)) - np.asarray(getattr(PAPER_DESIGN, name))
        d2 = np.asarray(getattr(double, name)) - np.asarray(getattr(PAPER_DESIGN, name))
        assert np.all(np.abs(d1) > 0) and np.allclose(d2, 2 * d1, rtol=1e-9, atol=1e-15), name
    for name in ("m1", "m2", "mp"):
        r1 = np.asarray(getattr(same, name)) / np.asarray(getattr(PAPER_DESIGN, name)) - 1
        r2 = np.asarray(getattr(double, name)) / np.asarray(getattr(PAPER_DESIGN, name)) - 1
        assert np.allclose(r2, 2 * r1, rtol=1e-9, atol=1e-15), name


# ---- the envelope ----------------------------------------------------------------------------
def test_rows_are_real_runs_on_the_same_robots(reference, folders):
    runs = reference.runs
    assert reference.complete and len(runs) == 8 and reference.computed == 4
    assert list(runs.columns[:6]) == ["plan", "controller", "kind", "condition", "rate_hz", "delay_periods"]
    for _, r in runs.groupby("condition"):  # the same two robots at each condition
        assert r["rng_seed"].tolist() == rb.run_seeds(3, range(2)).tolist()
    (plan,) = rb.load_plans([folders / "case2"])
    spec = rb.load_spec(folders / "spec.toml")
    row = runs[(runs["rate_hz"] == 250.0) & (runs["delay_periods"] == 3)].iloc[1]
    conditions = Conditions(rate_hz=250.0, delay_periods=3)
    direct = run_closed_loop(
        PAPER_DESIGN, plan.trajectory, plan.tau, spec.controllers[0], conditions, seed=int(row["rng_seed"])
    )
    for k, v in direct.row().items():
        assert row[k] == v, k
    # not vacuous: the grid has conditions that cross and one that does not
    assert runs["success"].any() and not runs["success"].all()
    assert_frame_equal(pd.read_parquet(reference.output / "envelope.parquet"), runs)


def test_cells_match_pandas_and_scipy(reference):
    cells = reference.cells
    assert_frame_equal(pd.read_parquet(reference.output / "envelope_cells.parquet"), cells)
    for (k,), r in reference.runs.groupby(["condition"]):
        c = cells[cells["condition"] == k].iloc[0]
        n, ok = len(r), int(r["success"].sum())
        assert (c["runs"], c["successes"], c["rate_hz"]) == (n, ok, r["rate_hz"].iloc[0])
        lower = 0.0 if ok == 0 else stats.beta.ppf(0.05, ok, n - ok + 1)  # one-sided Clopper-Pearson
        assert c["success_lower_95"] == pytest.approx(lower, abs=1e-12)
        assert c["peak_phi_error_max"] == r["peak_phi_error"].max()
        assert c["peak_tau_max"] == r["peak_tau"].max()


def _oracle(cells: pd.DataFrame, names, ordered, field: str, others_free: bool):
    """Plain loops: walk the field's values from the mildest; stop at the first that fails."""
    best = None
    for v in ordered[field]:
        ok = True
        for _, c in cells.iterrows():
            if c[field] != v:
                continue
            if not others_free and any(c[o] != ordered[o][0] for o in names if o != field):
                continue
            ok = ok and c["successes"] == c["runs"]
        if not ok:
            break
        best = v
    return best


def test_limits_against_a_plain_loop_oracle(reference):
    s = reference.summary
    ordered = {"rate_hz": [1000.0, 250.0], "delay_periods": [1, 3]}  # mildest first
    for field in ordered:
        got = s["limits"]["computed_torque"][field]
        assert got["tried"] == ordered[field] and got["direction"] in ("slowest", "largest")
        for key, free in (("limit", False), ("limit_whatever_the_others", True)):
            assert got[key] == _oracle(reference.cells, list(ordered), ordered, field, free), (field, key)
    assert s["limits_by_plan"]["case2"] == s["limits"] and "within the grid tried" in s["limits_note"]
    assert "Clopper-Pearson" in s["bound"]


def test_limits_of_a_hand_made_table():
    grid = eg.parse_vary(["encoder_bits=16,12,10", "length_error=0.001,0.0005"])
    combos = grid.combinations()  # (16, 1e-3) (16, 5e-4) (12, 1e-3) (12, 5e-4) (10, 1e-3) (10, 5e-4)
    ok = {"a": [1, 1, 1, 1, 0, 1], "b": [1, 0, 1, 1, 1, 1], "c": [0, 0, 0, 0, 0, 0]}
    cells = pd.DataFrame(
        [
            {"controller": c, "condition": k, **combo, "runs": 4, "successes": 4 * v}
            for c, flags in ok.items()
            for k, (combo, v) in enumerate(zip(combos, flags, strict=True))
        ]
    )
    lim = eg.envelope_limits(cells, grid)
    a, b, c = lim["a"], lim["b"], lim["c"]
    assert a["encoder_bits"]["limit"] == 10 and a["encoder_bits"]["whole_range_crossed"]  # at 0.5 mm
    assert a["encoder_bits"]["limit_whatever_the_others"] == 12  # 10 bits fail at 1 mm
    assert a["length_error"]["limit"] == 0.001 and a["length_error"]["limit_whatever_the_others"] == 0.0005
    assert a["encoder_bits"]["tried"] == [16, 12, 10] and a["length_error"]["tried"] == [0.0005, 0.001]
    # b fails at (16 bits, 0.5 mm), the mildest corner: a lucky pass beyond a failure is no limit
    assert b["encoder_bits"]["limit"] is None and b["length_error"]["limit"] is None
    assert c["encoder_bits"]["limit"] is None and "no value tried" in eg.limits_text(c)
    assert eg.limits_text(a).startswith(
        "coarsest encoder_bits 10 (the grid's edge), largest length_error 0.001"
    )
    # each value in summary.json carries the unit of its [conditions] field (Conditions' metadata)
    from decoupled_rrr.io.units import units_of

    written = units_of({"grid": grid.as_dict(), "limits": lim, "cells": 6}, keys=ev.SUMMARY_KEYS)
    unit = {f.name: f.metadata["unit"] for f in dataclasses.fields(Conditions)}
    assert unit["length_error"] == "m" and unit["encoder_bits"] == "1"
    for ctrl in ok:
        for name, other in (("encoder_bits", "length_error"), ("length_error", "encoder_bits")):
            for key in ("limit", "limit_whatever_the_others", "tried", f"others_at.{other}"):
                path = f"limits.{ctrl}.{name}.{key}"
                want = unit[other] if key.startswith("others_at") else unit[name]
                assert written.get(path) == want or lim[ctrl][name][key.split(".")[0]] is None, path
    assert written["grid.length_error"] == "m" and written["limits.a.length_error.limit"] == "m"


def test_read_back_returns_the_same_object(reference):
    back = rb.read_envelope(reference.output)
    assert isinstance(back, rb.EnvelopeResult) and back.grid == reference.grid and back.complete
    assert_frame_equal(back.runs, reference.runs)
    assert_frame_equal(back.cells, reference.cells)
    assert back.summary == json_ready(reference.summary)
    assert folder_kind(reference.output) is FolderKind.ENVELOPE
    with pytest.raises(InputError, match="not an envelope folder"):
        rb.read_envelope(reference.output / "chunks")
    assert "limits of computed_torque" in repr(back)


def test_resume_and_parts_keyed_by_condition(reference, folders, tmp_path, monkeypatch):
    out = tmp_path / "env"
    shutil.copytree(reference.output, out)
    spec = rb.load_spec(folders / "spec.toml")
    calls = []
    real = ev.run_envelope_part

    def counting(*args):
        calls.append(args[4])  # the conditions
        return real(*args)

    monkeypatch.setattr(ev, "run_envelope_part", counting)
    # a smaller grid inside the first: every part is reused, nothing runs
    sub = rb.run_envelope(
        spec,
        [folders / "case2"],
        out,
        vary=["rate_hz=1000", "delay_periods=1,3"],
        scheduler="synchronous",
        chunk=2,
    )
    assert sub.complete and sub.computed == 0 and sub.reused == 2 and not calls
    ref = reference.runs[reference.runs["rate_hz"] == 1000.0].drop(columns="condition").reset_index(drop=True)
    assert_frame_equal(sub.runs.drop(columns="condition"), ref)
    # two parts lost (an interrupted run): a part limit stops, a rerun finishes with the same rows
    lost = [p for p in _parts(out) if p.name.endswith("0000000-0000002.parquet")][:2]
    for p in lost:
        p.unlink()
    half = rb.run_envelope(
        spec, [folders / "case2"], out, vary=VARY, scheduler="synchronous", chunk=2, max_parts=1
    )
    assert not half.complete and half.summary == {"complete": False, "parts_done": 3, "parts_total": 4}
    assert not (out / "summary.json").exists() and folder_kind(out) is FolderKind.ENVELOPE
    rest = rb.run_envelope(spec, [folders / "case2"], out, vary=VARY, scheduler="synchronous", chunk=2)
    assert rest.complete and rest.computed == 1 and rest.reused == 3 and len(calls) == 2
    assert_frame_equal(rest.runs, reference.runs)


def test_heat_map_draws_the_cells(reference):
    fig = ep.plot_envelope(reference.cells, reference.grid, "case2", "computed_torque")
    assert legends_over_data(fig) == []  # issue 26
    cmap = ep.colormap()
    drawn = {a.get_gid(): a for ax in fig.axes for a in ax.patches}
    for _, c in reference.cells.iterrows():
        k = int(c["condition"])
        cell = drawn[f"cell:case2:computed_torque:{k}"]
        assert np.allclose(cell.get_facecolor(), cmap(c["success_rate"]))
        assert (f"all:case2:computed_torque:{k}" in drawn) == (c["successes"] == c["runs"])
        # x: rate_hz, y: delay_periods, in the grid's order
        j, i = (
            reference.grid.values[0].index(c["rate_hz"]),
            reference.grid.values[1].index(c["delay_periods"]),
        )
        assert cell.get_xy() == (j - 0.5, i - 0.5)
    texts = [t.get_text() for t in fig.axes[0].texts]
    assert sorted(texts) == sorted(
        f"{c['successes']}/{c['runs']}\n≥{c['success_lower_95']:.2f}" for _, c in reference.cells.iterrows()
    )
    files = json.loads((reference.output / "summary.json").read_text())["files"]
    assert "envelope-case2-computed_torque.png" in files and "envelope-case2-computed_torque.svg" in files


def test_cli_vary_reuses_the_parts_and_refuses_bad_input(reference, folders, tmp_path):
    out = tmp_path / "env"
    shutil.copytree(reference.output, out)
    args = [EXE, "robustness", "--plan", folders / "case2", "--spec", folders / "spec.toml", "--output", out]
    r = subprocess.run(
        [*map(str, args), "--vary", VARY[0], "--vary", VARY[1], "--scheduler", "synchronous"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    assert "computed_torque: slowest rate_hz" in r.stdout and "within the grid tried" in r.stdout
    assert "0 part(s) computed, 4 reused" in r.stdout
    r = subprocess.run(
        [*map(str, args), "--vary", "delay_period=1,2"], capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "delay_period" in r.stderr, r.stderr


@pytest.mark.slow
def test_the_same_command_on_a_two_process_local_cluster(reference, folders, tmp_path):
    """``decoupled-rrr robustness --vary ... --scheduler tcp://...`` unchanged on a dask.distributed
    LocalCluster of 2 worker processes: the rows of the local run."""
    from distributed import LocalCluster

    out = tmp_path / "env"
    args = [EXE, "robustness", "--plan", folders / "case2", "--spec", folders / "spec.toml", "--output", out]
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        r = subprocess.run(
            [
                *map(str, args),
                "--vary",
                "rate_hz=250",
                "--vary",
                VARY[1],
                "--scheduler",
                cluster.scheduler_address,
            ],
            capture_output=True,
            text=True,
            timeout=300,
        )
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert "dask.distributed cluster" in s["scheduler"] and "2 workers" in s["scheduler"]
    assert s["parts"]["computed"] == 2
    runs = pd.read_parquet(out / "envelope.parquet").drop(columns="condition")
    ref = reference.runs[reference.runs["rate_hz"] == 250.0].drop(columns="condition").reset_index(drop=True)
    assert_frame_equal(runs, ref)


@pytest.mark.slow
def test_ctrl_c_then_rerun_resumes_with_the_same_rows(reference, folders, tmp_path):
    """SIGINT (Ctrl-C) to the command once a part is written: exit 130, the parts stay, a rerun
    computes only the missing ones, and its first two robots are the uninterrupted envelope's."""
    out = tmp_path / "env"
    args = [EXE, "robustness", "--plan", folders / "case2", "--spec", folders / "spec.toml", "--output", out]
    args = [
        *map(str, args),
        "--vary",
        VARY[0],
        "--vary",
        VARY[1],
        "--workers",
        "2",
        "--seeds",
        "6",
        "--quiet",
    ]
    p = subprocess.Popen(  # SIGINT as a terminal gives it (a background shell job would ignore it)
        args,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),  # noqa: PLW1509
    )
    try:
        deadline = time.monotonic() + 300
        while not _parts(out):
            if time.monotonic() > deadline or p.poll() is not None:
                pytest.fail(f"no part was written (exit {p.poll()}): {p.stderr.read() if p.poll() else ''}")
            time.sleep(0.2)
        os.kill(p.pid, signal.SIGINT)
        _, err = p.communicate(timeout=60)
        done = len(_parts(out))
        if p.returncode == 0:
            pytest.skip("the envelope finished before the interrupt arrived")
        assert p.returncode == 130 and "interrupted" in err and "Traceback" not in err, err
        assert 1 <= done < 8 and not (out / "summary.json").exists()  # parts of seeds [0, 5) and [5, 6)
        assert not alive_in_group(p.pid, 5.0), "a worker outlived the command"
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(p.pid, signal.SIGKILL)
    spec = rb.load_spec(folders / "spec.toml").with_seeds(6)
    rest = rb.run_envelope(spec, [folders / "case2"], out, vary=VARY, scheduler="threads", workers=2, chunk=5)
    assert rest.complete and rest.reused == done and rest.computed == 8 - done
    first = rest.runs[rest.runs["seed"] < 2].reset_index(drop=True)  # the same robots as the reference's
    assert_frame_equal(first, reference.runs)
