"""Robustness study (decoupled_rrr.robustness, issue 12): the spec's errors, seeds, resume and
invalidation of parts, statistics against direct computations (pandas, scipy), the plots' data and
the command line as a subprocess. Every study here runs the real closed loop on the paper's Case 2."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from legend_check import legends_over_data
from pandas.testing import assert_frame_equal

from decoupled_rrr import robustness as rb
from decoupled_rrr.design import PAPER_DESIGN
from decoupled_rrr.errors import InputError
from decoupled_rrr.planning import plan_motion
from decoupled_rrr.planning.spec import load_spec as load_motion_spec
from decoupled_rrr.robustness.results import result_lines
from decoupled_rrr.simulation.closed_loop import run_closed_loop
from decoupled_rrr.simulation.conditions import Conditions, ControllerKind, ControllerSpec, Sensor

ROOT = Path(__file__).resolve().parents[1]
EXE = shutil.which("decoupled-rrr", path=str(Path(sys.executable).parent)) or "decoupled-rrr"

TWO = (ControllerSpec(kind="feedforward"), ControllerSpec(kind="joint_pd"))


def small_spec(**kw) -> rb.RobustnessSpec:
    """Three seeds of feedforward and joint PD: six runs."""
    args = {"seed": 11, "seeds": 3, "conditions": Conditions(), "controllers": TWO} | kw
    return rb.RobustnessSpec(**args)


def _parts(out: Path) -> list[Path]:
    return sorted(out.glob("chunks/runs-*/part-*.parquet"))


def _counting(monkeypatch):
    """Count the tasks run (synchronous or threaded scheduler: run_part runs in this process)."""
    calls = []
    real = rb.study.run_part

    def wrapper(*args):
        calls.append(args[5])  # the seed indices
        return real(*args)

    monkeypatch.setattr(rb.study, "run_part", wrapper)
    return calls


@pytest.fixture(scope="module")
def reference(case2_folder, tmp_path_factory):
    """The small study, one seed per part, on the synchronous scheduler."""
    out = tmp_path_factory.mktemp("reference")
    return rb.run_robustness(small_spec(), [case2_folder], out, scheduler="synchronous", chunk=1)


# ----------------------------------------------------------------------------------------------
# the spec
# ----------------------------------------------------------------------------------------------

GOOD = "seed = 1\n"


@pytest.mark.parametrize(
    "text, key",
    [
        ("seeds = 3\n", "seed is missing"),
        (GOOD + "seeds = 0\n", "seeds"),
        (GOOD + "seeds = 2.5\n", "seeds"),
        (GOOD + "color = 3\n", "'color'"),
        (GOOD + "[conditions]\nrate_hz = -1.0\n", "conditions.rate_hz"),
        (GOOD + "[conditions]\ndelay_periods = 1.5\n", "conditions.delay_periods"),
        (GOOD + "[conditions]\nmass_error = 1.2\n", "conditions.mass_error"),
        (GOOD + '[conditions]\nsensors = ["platform"]\n', "conditions.sensors"),
        (GOOD + '[conditions]\nsensors = ["actuators", "lidar"]\n', "conditions.sensors"),
        (GOOD + "[conditions]\ntimestep = 3e-4\n", "timestep"),
        (GOOD + "[conditions]\nrate = 100.0\n", "conditions.rate"),
        (GOOD + '[[controllers]]\nkind = "pid"\n', "controllers[0].kind"),
        (
            GOOD + '[[controllers]]\nkind = "joint_pd"\n[[controllers]]\nkind = "joint_pd"\nkp = 1.0\n',
            "controllers[1].name",
        ),
        (GOOD + '[[controllers]]\nkind = "joint_pd"\nkp = -2.0\n', "controllers[0].kp"),
        (GOOD + '[[controllers]]\nkind = "feedforward"\nkp = 2.0\n', "controllers[0].kp"),
        (GOOD + '[[controllers]]\nkind = "computed_torque"\nsine_full = 1.5\n', "controllers[0].sine_full"),
        (GOOD + '[[controllers]]\nkind = "joint_pd"\ngain = 2.0\n', "controllers[0].gain"),
        (GOOD + "controllers = 3\n", "controllers"),
        (GOOD + "[conditions\n", "not valid TOML"),
    ],
)
def test_bad_spec_names_key_and_file(tmp_path, text, key):
    f = tmp_path / "study.toml"
    f.write_text(text)
    with pytest.raises(rb.SpecError) as exc:
        rb.load_spec(f)
    msg = str(exc.value)
    assert key in msg and str(f) in msg and "\n" not in msg, msg


def test_spec_defaults_and_examples():
    s = rb.parse_spec({"seed": 4})
    assert s.seeds == rb.DEFAULT_SEEDS == 300 and s.conditions == Conditions()
    three = [ControllerKind.FEEDFORWARD, ControllerKind.JOINT_PD, ControllerKind.COMPUTED_TORQUE]
    assert [c.kind for c in s.controllers] == three  # the default kinds (lqr runs on request)
    full = rb.load_spec(ROOT / "examples" / "robustness.toml")
    assert full.conditions == Conditions() and full.controllers == rb.default_controllers()
    enc = rb.load_spec(ROOT / "examples" / "robustness_encoders.toml")
    assert enc.conditions == Conditions(sensors=(Sensor.ACTUATORS,)) and enc.seed == full.seed
    assert [c.kind for c in enc.controllers] == three
    assert full.with_seeds(7).seeds == 7 and full.with_seeds(7).controllers == full.controllers
    named = rb.parse_spec(
        {
            "seed": 1,
            "controllers": [
                {"kind": "joint_pd", "name": "soft", "kp": 20.0},
                {"kind": "joint_pd", "kd": 1.0},
            ],
        }
    )
    assert [(c.name, c.kp, c.kd) for c in named.controllers] == [
        ("soft", 20.0, 10.0),
        ("joint_pd", 200.0, 1.0),
    ]


def test_fast_crossing_example_crosses_fast():
    spec = load_motion_spec(ROOT / "examples" / "optimal_fast_crossing.toml")
    assert spec.min_speed == 3.5 and spec.method.value == "optimal" and spec.duration == 1.5
    plan = plan_motion(PAPER_DESIGN, spec)
    t = plan.trajectory
    speeds = [abs(np.interp(ts, t.time, t.xd[:, 2])) for ts in plan.singular_times]
    assert len(speeds) == 2 and min(speeds) >= 3.5 - 1e-6, speeds


# ----------------------------------------------------------------------------------------------
# seeds
# ----------------------------------------------------------------------------------------------


def test_run_seeds_distinct_and_independent_of_the_study():
    s = rb.run_seeds(5, range(200))
    assert s.dtype == np.int64 and (s >= 0).all() and len(set(s.tolist())) == 200
    np.testing.assert_array_equal(rb.run_seeds(5, [150, 3]), s[[150, 3]])
    assert not set(rb.run_seeds(6, range(200)).tolist()) & set(s.tolist())
    assert rb.run_seed(5, 7) == s[7]


def test_plan_digest_follows_the_samples(case2_folder):
    (p,) = rb.load_plans([case2_folder])
    assert p.name == "case2" and len(p.crossings) == 2 and p.digest == rb.plan_digest(p.trajectory, p.tau)
    tau = p.tau.copy()
    tau[700, 1] += 1e-12
    assert rb.plan_digest(p.trajectory, tau) != p.digest


def test_bad_plans_are_refused(case2_folder, tmp_path):
    with pytest.raises(InputError, match="given twice"):
        rb.load_plans([case2_folder, case2_folder])
    with pytest.raises(InputError, match="no trajectory.csv"):
        rb.load_plans([tmp_path])
    bad = tmp_path / "unbounded"
    shutil.copytree(case2_folder, bad)
    lines = (bad / "trajectory.csv").read_text().splitlines()
    col = lines[0].split(",").index("tau2_Nm")
    row = lines[5].split(",")
    row[col] = "inf"
    lines[5] = ",".join(row)
    (bad / "trajectory.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match="not finite"):
        rb.load_plans([bad])


# ----------------------------------------------------------------------------------------------
# the study: reproducible, resumable, invalidated by a changed input
# ----------------------------------------------------------------------------------------------


def test_rows_are_real_runs_distinct_per_seed(reference, case2_folder):
    runs = reference.runs
    assert reference.complete and list(runs.columns[:4]) == ["plan", "controller", "kind", "seed"]
    assert len(runs) == 6 and runs["seed"].tolist() == [0, 1, 2] * 2
    assert runs["controller"].tolist() == ["feedforward"] * 3 + ["joint_pd"] * 3
    assert runs["rng_seed"].nunique() == 3  # the same 3 robots for both controllers (common random numbers)
    for ctrl, r in runs.groupby("controller"):
        assert r["rng_seed"].tolist() == rb.run_seeds(11, range(3)).tolist(), ctrl
        assert r["peak_phi_error"].nunique() == 3, ctrl  # different robots, different errors
    (plan,) = rb.load_plans([case2_folder])
    row = runs.iloc[4]
    assert row["rng_seed"] == rb.run_seed(11, 1)
    direct = run_closed_loop(
        PAPER_DESIGN, plan.trajectory, plan.tau, TWO[1], Conditions(), seed=int(row["rng_seed"])
    )
    for k, v in direct.row().items():
        assert row[k] == v, k
    assert_frame_equal(pd.read_parquet(reference.output / "runs.parquet"), runs)


def test_same_rows_for_any_grouping_and_scheduler(reference, case2_folder, tmp_path):
    again = rb.run_robustness(small_spec(), [case2_folder], tmp_path, scheduler="threads", workers=2, chunk=2)
    assert again.computed == 4 and len(_parts(tmp_path)) == 4  # seeds [0, 2) and [2, 3) per controller
    assert_frame_equal(again.runs, reference.runs)


def test_resume_after_a_failure_and_a_part_limit(reference, case2_folder, tmp_path, monkeypatch):
    real = rb.study.run_part
    state = {"n": 0}

    def flaky(*args):
        state["n"] += 1
        if state["n"] == 3:
            raise RuntimeError("worker lost")
        return real(*args)

    monkeypatch.setattr(rb.study, "run_part", flaky)
    with pytest.raises(RuntimeError, match="worker lost"):
        rb.run_robustness(small_spec(), [case2_folder], tmp_path, scheduler="synchronous", chunk=1)
    done = _parts(tmp_path)
    assert len(done) == 2 and not (tmp_path / "runs.parquet").exists() and not list(tmp_path.rglob("*.part"))
    mtimes = {p: p.stat().st_mtime_ns for p in done}
    monkeypatch.setattr(rb.study, "run_part", real)
    calls = _counting(monkeypatch)
    half = rb.run_robustness(
        small_spec(), [case2_folder], tmp_path, scheduler="synchronous", chunk=1, max_parts=1
    )
    assert not half.complete and half.computed == 1 and half.reused == 2 and len(calls) == 1
    assert half.summary == {"complete": False, "parts_done": 3, "parts_total": 6}
    assert not (tmp_path / "summary.json").exists()
    rest = rb.run_robustness(small_spec(), [case2_folder], tmp_path, scheduler="synchronous", chunk=1)
    assert rest.complete and rest.computed == 3 and rest.reused == 3 and len(calls) == 4
    assert {p: p.stat().st_mtime_ns for p in done} == mtimes  # finished parts untouched
    assert_frame_equal(rest.runs, reference.runs)
    assert rest.summary["parts"]["runs_computed"] == 3
    final = rb.run_robustness(small_spec(), [case2_folder], tmp_path, scheduler="synchronous", chunk=1)
    assert final.computed == 0 and len(calls) == 4
    assert_frame_equal(final.runs, reference.runs)


def test_changed_inputs_recompute_what_they_change(reference, case2_folder, tmp_path, monkeypatch):
    out = tmp_path / "study"
    shutil.copytree(reference.output, out)
    calls = _counting(monkeypatch)
    gains = small_spec(controllers=(TWO[0], ControllerSpec(kind="joint_pd", kp=60.0)))
    res = rb.run_robustness(gains, [case2_folder], out, scheduler="synchronous", chunk=1)
    assert res.reused == 3 and res.computed == 3 and len(calls) == 3  # only joint_pd's parts
    ff = res.runs["controller"] == "feedforward"
    assert_frame_equal(res.runs[ff], reference.runs[ff])
    assert not np.allclose(res.runs.loc[~ff, "peak_phi_error"], reference.runs.loc[~ff, "peak_phi_error"])
    more = rb.run_robustness(small_spec(seeds=4), [case2_folder], out, scheduler="synchronous", chunk=1)
    assert more.reused == 6 and more.computed == 2 and len(calls) == 5  # seed 3 of each controller
    assert_frame_equal(more.runs[more.runs["seed"] < 3].reset_index(drop=True), reference.runs)
    friction = small_spec(conditions=Conditions(viscous=0.03))
    res = rb.run_robustness(friction, [case2_folder], out, scheduler="synchronous", chunk=1, max_parts=0)
    assert res.reused == 0 and not res.complete and len(calls) == 5
    assert not any((out / f).exists() for f in rb.OUTPUT_FILES)  # the other study's outputs are gone


def test_outputs_and_summary_match_pandas(reference):
    out = reference.output
    s = json.loads((out / "summary.json").read_text())
    assert s["complete"] and s["files"] == list(rb.OUTPUT_FILES)
    assert all((out / f).is_file() for f in s["files"]) and not list(out.rglob("*.part"))
    assert s["conditions"] == Conditions().as_dict() and s["seed"] == 11 and s["seeds"] == 3
    assert (out / "success_rate.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "phi_error.svg").read_text().lstrip().startswith("<?xml")
    runs = pd.read_parquet(out / "runs.parquet")
    for (plan, ctrl), r in runs.groupby(["plan", "controller"]):
        got = s["results"][plan][ctrl]
        n, ok = len(r), int(r["success"].sum())
        assert (got["runs"], got["successes"], got["kind"]) == (n, ok, r["kind"].iloc[0])
        assert got["success_rate"] == pytest.approx(r["success"].mean(), abs=0)
        assert got["p_fail_upper_95"] == pytest.approx(rb.clopper_pearson_upper(n - ok, n), rel=1e-15)
        for q in ("peak_phi_error", "final_phi_error", "peak_C_error", "final_C_error"):
            assert got[q]["median"] == pytest.approx(r[q].median(), rel=1e-12)
            assert got[q]["p95"] == pytest.approx(r[q].quantile(0.95), rel=1e-12)
            assert got[q]["max"] == pytest.approx(r[q].max(), rel=1e-12)
        assert got["peak_tau_max"] == pytest.approx(r["peak_tau"].max(), rel=1e-12)
        line = next(x for x in result_lines(s, out) if x.startswith(f"{plan} / {ctrl}:"))
        assert f"peak |C - C_plan| median {got['peak_C_error']['median']:.3g} p95" in line, line
        assert f"final max {got['final_C_error']['max']:.3g} m" in line, line


def test_summary_of_a_hand_made_table():
    runs = pd.DataFrame(
        {
            "plan": ["a"] * 5 + ["b"] * 2,
            "controller": ["pd"] * 5 + ["ff"] * 2,
            "kind": ["joint_pd"] * 5 + ["ff"] * 2,
            "success": [True, True, False, True, True, False, False],
            "peak_phi_error": [1.0, 2.0, 3.0, 4.0, 5.0, 0.5, np.nan],
            "final_phi_error": [0.0, 0.0, 0.0, 0.0, 10.0, 1.0, 3.0],
            "peak_tau": [1.0, 7.0, 2.0, 3.0, 4.0, 1.0, 1.0],
        }
    )
    s = rb.summarise(runs)
    a = s["a"]["pd"]
    assert (a["runs"], a["successes"], a["success_rate"]) == (5, 4, 0.8)
    assert a["peak_phi_error"] == {"median": 3.0, "p95": pytest.approx(4.8), "max": 5.0}
    assert a["final_phi_error"] == {"median": 0.0, "p95": pytest.approx(8.0), "max": 10.0}
    assert a["peak_tau_max"] == 7.0
    b = s["b"]["ff"]
    assert b["p_fail_upper_95"] == 1.0 and b["success_rate"] == 0.0
    assert b["peak_phi_error"] == {"median": 0.5, "p95": 0.5, "max": 0.5}  # NaN ignored


@pytest.mark.parametrize("k, n", [(0, 1), (0, 300), (1, 10), (3, 300), (49, 50), (12, 40), (50, 50)])
def test_clopper_pearson_against_scipy(k, n):
    from scipy.stats import beta, binom

    p = rb.clopper_pearson_upper(k, n)
    if k == n:
        assert p == 1.0
        return
    assert p == pytest.approx(beta.ppf(0.95, k + 1, n - k), rel=1e-9)
    assert binom.cdf(k, n, p) == pytest.approx(0.05, rel=1e-7)  # the definition
    if k == 0:
        assert p == pytest.approx(1 - 0.05 ** (1 / n), rel=1e-12)


def test_clopper_pearson_refuses_nonsense():
    for k, n in ((-1, 5), (6, 5), (0, 0)):
        with pytest.raises(ValueError):
            rb.clopper_pearson_upper(k, n)


def test_envelope_of_runs_of_unequal_length():
    t = np.arange(5) * 0.1
    errors = [
        np.array([0.0, 1.0, -2.0, 3.0, 4.0]),
        np.array([0.0, 3.0, 1.0]),
        np.array([1.0, 2.0, 6.0, 1.0, np.nan]),
    ]
    time, med, mx, count = rb.envelope([t, t[:3], t], errors)
    np.testing.assert_array_equal(time, t)
    np.testing.assert_array_equal(count, [3, 3, 3, 2, 1])
    np.testing.assert_allclose(med, [0.0, 2.0, 2.0, 2.0, 4.0])
    np.testing.assert_allclose(mx, [1.0, 3.0, 6.0, 3.0, 4.0])


# ----------------------------------------------------------------------------------------------
# plots
# ----------------------------------------------------------------------------------------------


def test_plots_draw_the_tables(reference, case2_folder):
    env = pd.read_parquet(reference.output / "envelopes.parquet")
    (plan,) = rb.load_plans([case2_folder])
    fig = rb.plot_envelopes(env, {"case2": plan.crossings})
    lines = {ln.get_gid(): ln for ax in fig.axes for ln in ax.lines}
    runs = reference.runs
    for ctrl in ("feedforward", "joint_pd"):
        e = env[env["controller"] == ctrl]
        assert e["runs"].max() == 3
        np.testing.assert_array_equal(lines[f"median:case2:{ctrl}"].get_xdata(), e["time"])
        np.testing.assert_array_equal(lines[f"median:case2:{ctrl}"].get_ydata(), e["median"])
        np.testing.assert_array_equal(lines[f"max:case2:{ctrl}"].get_ydata(), e["max"])
        # the envelope's maximum is the runs' peak error
        assert np.nanmax(e["max"]) == pytest.approx(
            runs.loc[runs["controller"] == ctrl, "peak_phi_error"].max()
        )
    marks = [ln for ax in fig.axes for ln in ax.lines if ln.get_gid() == "crossing:case2"]
    assert len(marks) == 2 * 2 and sorted({ln.get_xdata()[0] for ln in marks}) == list(plan.crossings)
    assert legends_over_data(fig) == []  # issue 26
    summary = json.loads((reference.output / "summary.json").read_text())["results"]
    fig = rb.plot_success(summary)
    assert legends_over_data(fig) == []  # issue 26
    bars = {p.get_gid(): p for p in fig.axes[0].patches if p.get_gid()}
    for ctrl, r in summary["case2"].items():
        assert bars[f"success:case2:{ctrl}"].get_height() == r["success_rate"]
    ticks = {ln.get_gid(): ln for ln in fig.axes[0].lines}
    assert (
        ticks["lower95:case2:joint_pd"].get_ydata()[0] == 1 - summary["case2"]["joint_pd"]["p_fail_upper_95"]
    )


def test_success_plot_of_two_plans():
    def mk(rate):
        return {
            "kind": "joint_pd",
            "runs": 10,
            "successes": int(10 * rate),
            "success_rate": rate,
            "p_fail_upper_95": rb.clopper_pearson_upper(10 - int(10 * rate), 10),
        }

    summary = {"p1": {"a": mk(0.3), "b": mk(1.0)}, "p2": {"a": mk(0.9), "b": mk(0.0)}}
    fig = rb.plot_success(summary)
    heights = {p.get_gid(): p.get_height() for p in fig.axes[0].patches if p.get_gid()}
    assert heights == {"success:p1:a": 0.3, "success:p1:b": 1.0, "success:p2:a": 0.9, "success:p2:b": 0.0}


# ----------------------------------------------------------------------------------------------
# command line, as a subprocess
# ----------------------------------------------------------------------------------------------


def _cli(*args, timeout=240):
    return subprocess.run([EXE, *map(str, args)], capture_output=True, text=True, timeout=timeout, cwd=ROOT)


def test_cli_help_and_bad_input(tmp_path, case2_folder):
    r = _cli("robustness", "--help")
    assert r.returncode == 0 and "--plan" in r.stdout and "--seeds" in r.stdout and "--scheduler" in r.stdout
    bad = tmp_path / "bad.toml"
    bad.write_text("seed = 1\n[conditions]\nencoder_bits = 2\n")
    r = _cli("robustness", "--plan", case2_folder, "--spec", bad, "--output", tmp_path / "o")
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert r.stderr.count("\n") == 1 and "conditions.encoder_bits" in r.stderr and str(bad) in r.stderr
    r = _cli("robustness", "--plan", tmp_path / "nowhere", "--output", tmp_path / "o")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "nowhere" in r.stderr
    r = _cli("robustness", "--plan", case2_folder, "--output", tmp_path / "o", "--scheduler", "thread")
    assert r.returncode == 2 and "--scheduler" in r.stderr
    r = _cli("robustness", "--plan", case2_folder, "--output", tmp_path / "o", "--seeds", "0")
    assert r.returncode == 2 and "--seeds" in r.stderr
    assert not (tmp_path / "o").exists()


def test_cli_small_study_on_a_planned_folder(tmp_path):
    plan = tmp_path / "plan"
    r = _cli("plan", "--output", plan)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "study"
    args = (
        "robustness",
        "--plan",
        plan,
        "--spec",
        ROOT / "examples" / "robustness.toml",
        "--output",
        out,
        "--seeds",
        "2",
        "--workers",
        "2",
    )
    r = _cli(*args, "--max-parts", "1", "--quiet")
    assert r.returncode == 3 and "rerun to resume" in r.stderr and r.stdout == "", r.stderr
    r = _cli(*args, "--progress")  # stderr is a pipe: the bar only on request
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["seeds"] == 2 and s["seed"] == 2012 and "processes" in s["scheduler"]
    assert (s["parts"]["computed"], s["parts"]["reused"], s["runs"]) == (2, 1, 6)
    runs = pd.read_parquet(out / "runs.parquet")
    assert runs.groupby("controller").size().to_dict() == {
        "computed_torque": 2,
        "feedforward": 2,
        "joint_pd": 2,
    }
    assert set(runs["plan"]) == {"plan"} and runs["crossings_planned"].eq(2).all()
    for ctrl in ("feedforward", "joint_pd", "computed_torque"):
        assert f"plan / {ctrl}: " in r.stdout
    assert "robustness: runs" in r.stderr  # the progress bar


@pytest.mark.slow
def test_same_rows_on_a_two_process_local_cluster(reference, case2_folder, tmp_path):
    """The ``tcp://`` path: a dask.distributed LocalCluster of 2 worker processes."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        res = rb.run_robustness(
            small_spec(seeds=2, controllers=TWO[:1]),
            [case2_folder],
            tmp_path,
            scheduler=cluster.scheduler_address,
            chunk=1,
        )
        assert "dask.distributed cluster" in res.summary["scheduler"] and res.computed == 2
    assert_frame_equal(res.runs, reference.runs.iloc[:2])


def test_a_plan_for_another_design_is_refused(case2_folder, tmp_path):
    (plan,) = rb.load_plans([case2_folder])
    if plan.design is None:
        pytest.skip("plan folders of this version do not record their design")
    other = PAPER_DESIGN.replace(mp=0.6)
    with pytest.raises(InputError, match="another design"):
        rb.run_robustness(small_spec(), [case2_folder], tmp_path, design=other, scheduler="synchronous")
    assert not list(tmp_path.iterdir())
