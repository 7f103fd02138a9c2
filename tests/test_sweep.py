"""Design sweep (decoupled_rrr.sweep): the vectorised kernel against the foundation's functions,
independence from chunking and scheduling (local schedulers and a real 2-process LocalCluster),
resume after an interruption, the spec's errors and the command line as a subprocess."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import random_design, singularity_sines
from legend_check import legends_over_data
from pandas.testing import assert_frame_equal

from decoupled_rrr import sweep
from decoupled_rrr.design import PAPER_DESIGN
from decoupled_rrr.errors import InputError, UnreachableError
from decoupled_rrr.planning import Method, plan_turn
from decoupled_rrr.singularities import full_rotation, full_rotation_region, singularity_indicators
from decoupled_rrr.sweep import (
    FIVEBAR_TOL,
    PARAMETERS,
    SpecError,
    design_row,
    evaluate_points,
    load_spec,
    make_design,
    pareto_front,
    parse_spec,
    run_sweep,
    sample_designs,
    select_points,
    workspace_points,
)

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


def small_spec(**sections) -> dict:
    """A sweep small enough for a test: 3 x 3 x 2 = 18 designs, a 7 x 7 box, 12 geometric chunks."""
    spec = {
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
        "chunks": {"designs": 5, "points": 17, "torque": 2},
        "torque": {"selected": 2, "top_k": 3, "method": "crossing", "samples": 101},
    }
    for k, v in sections.items():
        merged = {**spec.get(k, {}), **v}
        spec[k] = {key: val for key, val in merged.items() if val is not None}  # None removes a key
    return spec


def reach_margins(design, pts):
    """From the definitions, per point C (shape (P, 2)): whether legs 1 and 2 reach C (d_i = |O_i C|
    inside (|L1i - L2i|, L1i + L2i)), the smaller of those two margins (m) and leg 3's margin over a
    whole turn (m): |O3 B3| sweeps [|d_3 - R|, d_3 + R], which must lie inside leg 3's annulus."""
    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    L1, L2 = design.L1, design.L2
    d = [np.hypot(*(pts - O).T) for O in design.base]
    m = [np.minimum(d[i] - abs(L1[i] - L2[i]), L1[i] + L2[i] - d[i]) for i in range(2)]
    m5 = np.minimum(m[0], m[1])
    m3 = np.minimum(np.abs(d[2] - design.R) - abs(L1[2] - L2[2]), L1[2] + L2[2] - (d[2] + design.R))
    return m5 > 0, m5, m3


def direct_verdict(design, C, tol=FIVEBAR_TOL):
    """Full rotation at C by the foundation: full_rotation(...).possible and the five-bar away from
    its Type 2 singularity; also the five-bar's sine from the IGM's points (None where legs 1 and 2
    do not reach C)."""
    fr = full_rotation(design, C)
    if not reach_margins(design, C)[0][0]:
        return False, None
    s5 = float(singularity_sines(design, np.array([C[0], C[1], 0.0]))[1])
    return bool(fr.possible and abs(s5) > tol), s5


def handful_of_designs(rng):
    """The paper's robot, three random ones with full-rotation points and a short-leg-3 one."""
    designs = [
        PAPER_DESIGN,
        PAPER_DESIGN.replace(L2=(0.33, 0.33, 0.22), R=0.12, Ip=0.002),
    ]  # Ip >= mp (rp R)^2
    designs += [random_design(rng, working=PAPER_DESIGN.working, full_rotation=True) for _ in range(3)]
    return designs


# ----------------------------------------------------------------------------------------------
# kernel against the foundation
# ----------------------------------------------------------------------------------------------


def test_kernel_matches_foundation_point_by_point(rng):
    """Per (design, point): the verdict equals full_rotation + the five-bar check; margins equal
    their definitions (reach_margins); the grid equals full_rotation_region."""
    designs = handful_of_designs(rng)
    params = np.stack([design_row(d) for d in designs])
    x = np.linspace(-0.35, 0.45, 17)
    y = np.linspace(0.0, 0.7, 15)
    X, Y = np.meshgrid(x, y)
    pts = np.stack([X.ravel(), Y.ravel()], -1)
    v = evaluate_points(params, pts, PAPER_DESIGN.working)
    assert v.full_rotation.shape == (len(designs), len(pts))
    for k, d in enumerate(designs):
        expected = np.array([direct_verdict(d, C)[0] for C in pts])
        np.testing.assert_array_equal(v.full_rotation[k], expected, err_msg=f"design {k}")
        reach, m5, m3 = reach_margins(d, pts)
        np.testing.assert_array_equal(v.reach[k], reach)
        np.testing.assert_array_equal(v.leg3_margin[k], m3)
        np.testing.assert_array_equal(v.type1_margin[k], np.minimum(m5, m3))
        region = full_rotation_region(d, x, y)
        np.testing.assert_array_equal(v.full_rotation[k].reshape(X.shape), region.full_rotation)
        np.testing.assert_array_equal(v.leg3_margin[k].reshape(X.shape), region.margin)
    # the check is not vacuous: both verdicts occur, for every design
    assert v.full_rotation.any(1).all() and (~v.full_rotation).any(1).all()


def test_kernel_sines_match_singularity_indicators(rng):
    """type1_sine and fivebar_sine against singularity_indicators (leg 3 over a sampled turn)."""
    designs = handful_of_designs(rng)
    params = np.stack([design_row(d) for d in designs])
    pts = rng.uniform([-0.3, 0.1], [0.4, 0.6], (40, 2))
    v = evaluate_points(params, pts, PAPER_DESIGN.working)
    phi = np.linspace(0.0, 2 * np.pi, 2001)
    checked = 0
    for k, d in enumerate(designs):
        for j, C in enumerate(pts):
            if not v.full_rotation[k, j]:
                continue
            pose = np.stack([np.full_like(phi, C[0]), np.full_like(phi, C[1]), phi], -1)
            ind = singularity_indicators(d, pose)
            np.testing.assert_allclose(v.fivebar_sine[k, j], ind.fivebar[0], rtol=0, atol=1e-12)
            legs12 = np.abs(ind.type1[0, :2]).min()
            leg3 = np.abs(ind.type1[:, 2]).min()
            # the closed-form minimum over the turn is a lower bound of the sampled one, and close
            closed = v.type1_sine[k, j]
            assert closed <= min(legs12, leg3) + 1e-12
            np.testing.assert_allclose(closed, min(legs12, leg3), atol=2e-4)
            checked += 1
    assert checked >= 20


def test_fivebar_tolerance_as_full_rotation_region(rng):
    """A wide tolerance on the five-bar's Type 2 sine removes the same points as the foundation's."""
    d = PAPER_DESIGN
    x, y = np.linspace(-0.35, 0.45, 33), np.linspace(0.0, 0.7, 29)
    X, Y = np.meshgrid(x, y)
    pts = np.stack([X.ravel(), Y.ravel()], -1)
    loose = evaluate_points(design_row(d), pts, d.working)
    for tol in (0.2, 0.5):
        v = evaluate_points(design_row(d), pts, d.working, fivebar_tol=tol)
        region = full_rotation_region(d, x, y, fivebar_tol=tol)
        np.testing.assert_array_equal(v.full_rotation.reshape(X.shape), region.full_rotation)
        assert (loose.full_rotation & ~v.full_rotation).sum() > 10  # the tolerance removes points


def test_chunk_reduction_over_sub_blocks(monkeypatch):
    """evaluate_chunk's reductions over cache-sized sub-blocks equal one reduction over the block."""
    rows = sample_designs(parse_spec(small_spec()))
    pts = workspace_points(parse_spec(small_spec()).workspace)
    v = evaluate_points(rows, pts, PAPER_DESIGN.working)
    monkeypatch.setattr(sweep.kernel, "_BLOCK", 10)  # 1 design x 10 points per kernel call
    out = sweep.evaluate_chunk(rows, pts, PAPER_DESIGN.working, FIVEBAR_TOL, 100)
    assert out["design"].tolist() == list(range(100, 100 + len(rows)))
    np.testing.assert_array_equal(out["n_full"], v.full_rotation.sum(1))
    np.testing.assert_array_equal(out["n_reach"], v.reach.sum(1))
    np.testing.assert_array_equal(out["n_mode_pos"], (v.reach & (v.fivebar_sine > FIVEBAR_TOL)).sum(1))
    np.testing.assert_array_equal(out["type1_margin"], v.type1_margin.min(1))
    np.testing.assert_array_equal(out["type1_sine"], v.type1_sine.min(1))
    np.testing.assert_array_equal(out["fivebar_sine"], np.abs(v.fivebar_sine).min(1))
    np.testing.assert_array_equal(out["leg3_margin"], v.leg3_margin.min(1))


def test_single_design_call_matches_batched():
    pts = workspace_points(sweep.Workspace(center=(-0.1, 0.45), radius=0.05, resolution=0.01))
    row = design_row(PAPER_DESIGN)
    one = evaluate_points(row, pts, PAPER_DESIGN.working)
    many = evaluate_points(np.stack([row, row * 1.1]), pts, PAPER_DESIGN.working)
    assert one.full_rotation.shape == (len(pts),)
    np.testing.assert_array_equal(one.type1_margin, many.type1_margin[0])


def test_sweep_verdict_matches_direct_check(tmp_path):
    """all_full_rotation / fraction of a handful of designs (one whose workspace straddles the
    five-bar's Type 2 curve) against full_rotation at every workspace point."""
    P = PAPER_DESIGN
    designs = [
        P,
        P.replace(R=0.15, yO3=0.75, Ip=0.003),
        P.replace(L2=(0.33, 0.33, 0.25)),
        P.replace(xO2=0.25),
        P.replace(xO2=0.02),
        P.replace(xO2=0.2, L2=(0.33, 0.33, 0.2)),
        P.replace(L1=(0.36, 0.36, 0.4), R=0.06),
    ]
    rows = np.stack([design_row(d) for d in designs])
    sample = {p: rows[:, k].tolist() for k, p in enumerate(PARAMETERS) if np.ptp(rows[:, k]) > 0}
    # this disc contains points in both five-bar assembly modes for the paper's design
    spec = parse_spec(
        {
            "sample": sample,
            "workspace": {"center": [0.05, 0.15], "radius": 0.06, "resolution": 0.015},
            "torque": {"enabled": False},
            "chunks": {"designs": 2, "points": 10},
        }
    )
    res = run_sweep(spec, tmp_path, scheduler="synchronous")
    pts = workspace_points(spec.workspace)
    verdicts = []
    for k, d in enumerate(designs):
        direct = [direct_verdict(d, C) for C in pts]
        ok = np.array([a for a, _ in direct])
        signs = {np.sign(s) for _, s in direct if s is not None and abs(s) > FIVEBAR_TOL}
        row = res.table.iloc[k]
        assert row["fraction_full_rotation"] == ok.mean()
        assert row["fivebar_mode_change"] == (len(signs) == 2)
        assert row["all_full_rotation"] == (ok.all() and len(signs) == 1)
        verdicts.append((bool(row["all_full_rotation"]), bool(row["fivebar_mode_change"]), ok.mean()))
    # not vacuous: the paper's design covers the disc but straddles the five-bar's Type 2 curve
    assert verdicts[0] == (False, True, 1.0)
    assert (
        any(v[0] for v in verdicts)
        and any(0 < v[2] < 1 for v in verdicts)
        and any(v[2] == 0 for v in verdicts)
    )


# ----------------------------------------------------------------------------------------------
# chunking and scheduling
# ----------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The small sweep on the synchronous scheduler with one chunk per stage."""
    out = tmp_path_factory.mktemp("reference")
    spec = parse_spec(small_spec(chunks={"designs": 100, "points": 1000, "torque": 10}))
    return run_sweep(spec, out, scheduler="synchronous")


def test_reference_sweep_is_not_trivial(reference):
    t = reference.table
    assert len(t) == 18 and (t["n_points"] == 49).all()
    assert 0 < t["all_full_rotation"].sum() < len(t)
    assert (t["torque_status"] == "ok").sum() == 3
    assert np.isfinite(t.loc[t["torque_status"] == "ok", "peak_tau"]).all()
    assert t["pareto"].sum() >= 1


@pytest.mark.parametrize(
    "scheduler, chunks",
    [
        ("threads", {"designs": 5, "points": 17, "torque": 2}),
        ("processes", {"designs": 7, "points": 11, "torque": 1}),
        ("synchronous", {"designs": 1, "points": 49, "torque": 3}),
    ],
)
def test_same_table_for_any_chunking_and_local_scheduler(reference, tmp_path, scheduler, chunks):
    spec = parse_spec(small_spec(chunks=chunks))
    res = run_sweep(spec, tmp_path, scheduler=scheduler)
    assert res.computed["geometry"] == len(_parts(tmp_path)) > 1
    assert scheduler in res.summary["scheduler"]
    assert_frame_equal(res.table, reference.table)
    assert_frame_equal(pd.read_parquet(tmp_path / "designs.parquet"), reference.table)


@pytest.mark.slow
def test_same_table_on_a_two_process_local_cluster(reference, tmp_path):
    """A real dask.distributed LocalCluster with 2 worker processes, a third chunking."""
    from distributed import Client, LocalCluster

    spec = parse_spec(small_spec(chunks={"designs": 4, "points": 20, "torque": 1}))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        res = run_sweep(spec, tmp_path, scheduler=cluster.scheduler_address)
        with Client(cluster.scheduler_address) as client:
            workers = client.scheduler_info()["workers"]
            pids = set(client.run(os.getpid).values())
    assert len(workers) == 2 and len(pids) == 2 and os.getpid() not in pids
    assert "cluster" in res.summary["scheduler"]
    assert res.computed == {
        "geometry": 5 * 2,
        "torque": 3,
    }  # 18 designs in 5 chunks, 49 points in 2 (balanced spans)
    assert_frame_equal(res.table, reference.table)


def test_chunks_are_balanced_with_no_small_tail():
    """The chunk count follows the point count (issue 13): 513 points at 256 are 2 chunks, not
    256 + 256 + 1."""
    from decoupled_rrr.sweep.settings import spans

    assert spans(513, 256) == [(0, 256), (256, 513)]
    assert spans(0, 8) == [] and spans(3, 256) == [(0, 3)]
    for n in (1, 2, 7, 100, 255, 256, 257, 383, 384, 511, 512, 513, 767, 1000, 4097):
        for size in (1, 2, 5, 17, 128, 256, 1024):
            got = spans(n, size)
            lengths = [b - a for a, b in got]
            assert (
                got[0][0] == 0
                and got[-1][1] == n
                and all(got[i][1] == got[i + 1][0] for i in range(len(got) - 1))
            )
            assert max(lengths) - min(lengths) <= 1  # balanced
            assert max(lengths) <= -(-3 * size // 2) and (min(lengths) >= size // 2 or len(got) == 1)
            assert len(got) == max(1, round(n / size + 1e-9))


def test_sweep_blocks_follow_the_balanced_spans(tmp_path, monkeypatch):
    spec = parse_spec(
        small_spec(chunks={"designs": 5, "points": 48, "torque": 2})
    )  # 49 points: 1 chunk, not 48 + 1
    calls = []
    real = sweep.runner.evaluate_chunk

    def spy(params, points, *args):
        calls.append((len(params), len(points)))
        return real(params, points, *args)

    monkeypatch.setattr(sweep.runner, "evaluate_chunk", spy)
    run_sweep(spec, tmp_path, scheduler="synchronous")
    assert sorted(calls) == sorted([(5, 49), (4, 49), (5, 49), (4, 49)])


# ----------------------------------------------------------------------------------------------
# resume
# ----------------------------------------------------------------------------------------------


def _parts(out, stage="geometry"):
    return sorted((out / "chunks").glob(f"{stage}-*/part-*.parquet"))


def _counting(monkeypatch, name):
    calls = []
    real = getattr(sweep, name)

    def wrapper(*args):
        calls.append(args[-1] if name == "evaluate_chunk" else tuple(args[2]))
        return real(*args)

    monkeypatch.setattr(sweep.runner, name, wrapper)  # where run_sweep looks it up
    return calls


def test_resume_after_chunk_limit(reference, tmp_path, monkeypatch):
    out = tmp_path
    spec = parse_spec(small_spec())
    first = run_sweep(spec, out, scheduler="threads", max_chunks=5)
    assert not first.complete and first.computed["geometry"] == 5
    assert not (out / "designs.parquet").exists() and not (out / "summary.json").exists()
    parts = _parts(out)
    assert len(parts) == 5
    mtimes = {p: p.stat().st_mtime_ns for p in parts}
    calls = _counting(monkeypatch, "evaluate_chunk")
    second = run_sweep(spec, out, scheduler="threads")
    assert second.complete
    assert second.reused["geometry"] == 5 and second.computed["geometry"] == 12 - 5
    assert len(calls) == 7
    assert {p: p.stat().st_mtime_ns for p in parts} == mtimes  # finished chunks untouched
    assert_frame_equal(second.table, reference.table)
    # a third run recomputes nothing and gives the same table
    third = run_sweep(spec, out, scheduler="threads")
    assert third.computed == {"geometry": 0, "torque": 0} and len(calls) == 7
    assert_frame_equal(third.table, reference.table)


def test_resume_after_a_failing_chunk(reference, tmp_path, monkeypatch):
    out = tmp_path
    spec = parse_spec(small_spec())
    real = sweep.evaluate_chunk

    def flaky(params, points, working, tol, start):
        if (
            start == 9 and len(points) == 17
        ):  # the last point block of the third design block (balanced spans)
            raise RuntimeError("worker lost")
        return real(params, points, working, tol, start)

    monkeypatch.setattr(sweep.runner, "evaluate_chunk", flaky)
    with pytest.raises(RuntimeError, match="worker lost"):
        run_sweep(spec, out, scheduler="synchronous")
    written = _parts(out)
    assert 0 < len(written) < 12
    assert not list(out.rglob("*.part")) and not (out / "designs.parquet").exists()
    mtimes = {p: p.stat().st_mtime_ns for p in written}
    monkeypatch.setattr(sweep.runner, "evaluate_chunk", real)
    calls = _counting(monkeypatch, "evaluate_chunk")
    res = run_sweep(spec, out, scheduler="synchronous")
    assert len(calls) == 12 - len(written) and res.reused["geometry"] == len(written)
    assert {p: p.stat().st_mtime_ns for p in written} == mtimes
    assert_frame_equal(res.table, reference.table)


def test_resume_after_a_failing_torque_chunk(reference, tmp_path, monkeypatch):
    out = tmp_path
    spec = parse_spec(small_spec())
    real = sweep.torque_chunk
    state = {"n": 0}

    def flaky(*args):
        state["n"] += 1
        if state["n"] == 2:
            raise RuntimeError("planner crashed")
        return real(*args)

    monkeypatch.setattr(sweep.runner, "torque_chunk", flaky)
    with pytest.raises(RuntimeError, match="planner crashed"):
        run_sweep(spec, out, scheduler="synchronous")
    assert len(_parts(out)) == 12 and len(_parts(out, "torque")) == 1
    monkeypatch.setattr(sweep.runner, "torque_chunk", real)
    geo = _counting(monkeypatch, "evaluate_chunk")
    tq = _counting(monkeypatch, "torque_chunk")
    res = run_sweep(spec, out, scheduler="synchronous")
    assert geo == [] and len(tq) == 1 and res.reused == {"geometry": 12, "torque": 1}
    assert_frame_equal(res.table, reference.table)


def test_changed_spec_or_corrupt_part_is_recomputed(reference, tmp_path):
    out = tmp_path
    spec = parse_spec(small_spec())
    run_sweep(spec, out, scheduler="synchronous")
    victim = _parts(out)[3]
    victim.write_bytes(victim.read_bytes()[:100])  # a damaged part (e.g. a foreign, truncated file)
    res = run_sweep(spec, out, scheduler="synchronous")
    assert res.computed == {"geometry": 1, "torque": 0}
    assert_frame_equal(res.table, reference.table)
    changed = parse_spec(small_spec(parameters={"R": [0.06, 0.17]}))
    res2 = run_sweep(changed, out, scheduler="synchronous")
    assert res2.reused == {"geometry": 0, "torque": 0} and res2.computed["geometry"] == 12
    assert not np.array_equal(res2.table["R"], reference.table["R"])
    masses = parse_spec(small_spec(base={"Ip": 0.005}))  # same geometry: reuses it, replans
    res3 = run_sweep(masses, out, scheduler="synchronous")
    assert res3.reused["geometry"] == 12 and res3.computed["torque"] == 2
    ok = reference.table["torque_status"] == "ok"
    assert not np.allclose(res3.table.loc[ok, "peak_tau"], reference.table.loc[ok, "peak_tau"])


# ----------------------------------------------------------------------------------------------
# torque stage, Pareto front, plots
# ----------------------------------------------------------------------------------------------


def test_torque_stage_matches_plan_turn_and_eligibility(reference):
    spec = parse_spec(small_spec())
    t = reference.table
    params = sample_designs(spec)
    pts = workspace_points(spec.workspace)
    selected = pts[select_points(pts, 2)]
    np.testing.assert_array_equal(np.asarray(reference.summary["selected_points"]), selected)
    at_selected = evaluate_points(params, selected, PAPER_DESIGN.working).full_rotation.all(1)
    ok = (t["torque_status"] == "ok").to_numpy()
    assert at_selected[ok].all()
    assert not at_selected[(t["torque_status"] == "not eligible").to_numpy()].any()
    skipped = (t["torque_status"] == "not in top-k").to_numpy()
    assert skipped.any()
    key = lambda i: (t["all_full_rotation"][i], t["fraction_full_rotation"][i], t["type1_margin"][i])  # noqa: E731
    assert min(key(i) for i in np.flatnonzero(ok)) >= max(key(i) for i in np.flatnonzero(skipped))
    i = int(np.flatnonzero(ok)[-1])
    d = make_design(spec.base, params[i])
    peaks = np.array([plan_turn(d, C, method=Method.CROSSING, samples=101).peak_tau for C in selected])
    assert t["peak_tau"][i] == peaks.max()
    np.testing.assert_array_equal(
        t.loc[i, ["peak_tau_1", "peak_tau_2", "peak_tau_3"]].to_numpy(float), peaks.max(0)
    )
    assert t["peak_tau_point"][i] == int(np.argmax(peaks.max(1)))
    assert np.isnan(t.loc[~ok, "peak_tau"]).all()


def test_torque_optimal_method_and_spread_ranking(tmp_path):
    spec = parse_spec(
        small_spec(
            torque={
                "method": "optimal",
                "max_iter": 2,
                "selected": 1,
                "top_k": 3,
                "rank": "spread",
                "designs": "all",
            },
            chunks={"torque": 3},
        )
    )
    res = run_sweep(spec, tmp_path, scheduler="synchronous")
    t = res.table
    ok = t["torque_status"] == "ok"
    assert ok.sum() == 3 and t.loc[ok, "all_full_rotation"].all()
    d = make_design(spec.base, sample_designs(spec)[int(np.flatnonzero(ok)[0])])
    C = np.asarray(res.summary["selected_points"][0])
    direct = plan_turn(d, C, method=Method.OPTIMAL, samples=101, max_iter=2)
    assert t.loc[ok, "peak_tau"].iloc[0] == pytest.approx(direct.peak_tau.max(), rel=1e-12)


def test_failed_plan_is_recorded_not_raised(monkeypatch):
    from decoupled_rrr import planning

    def refuse(design, C, **kw):
        raise UnreachableError("C is out of reach", leg=1, sample=None)

    monkeypatch.setattr(planning, "plan_turn", refuse)
    out = sweep.torque_chunk(
        PAPER_DESIGN, design_row(PAPER_DESIGN)[None], [7], [(-0.1, 0.45)], sweep.TorqueSettings()
    )
    assert out["design"].tolist() == [7] and not out["torque_ok"][0] and np.isnan(out["peak_tau"][0])
    assert "UnreachableError" in out["torque_error"][0]


def test_pareto_front_against_brute_force(rng):
    for _ in range(20):
        n = int(rng.integers(1, 40))
        f = rng.integers(0, 5, n) / 4.0
        t = np.round(rng.uniform(0, 3, n), 1)
        t[rng.random(n) < 0.2] = np.nan
        dominated = np.zeros(n, dtype=bool)
        for i in range(n):
            for j in range(n):
                both = np.isfinite(t[i]) and np.isfinite(t[j])
                if both and f[j] >= f[i] and t[j] <= t[i] and (f[j] > f[i] or t[j] < t[i]):
                    dominated[i] = True
        expected = {i for i in range(n) if np.isfinite(t[i]) and not dominated[i]}
        got = set(pareto_front(f, t).tolist())
        # equal (f, t) duplicates: the front keeps one of them
        assert got <= expected and {(f[i], t[i]) for i in got} == {(f[i], t[i]) for i in expected}


def test_plots_draw_the_table(reference):
    spec = parse_spec(small_spec())
    t = reference.table
    fig = sweep.plot_pareto(t)
    assert legends_over_data(fig) == []  # issue 26
    (line,) = [ln for ln in fig.axes[0].lines if ln.get_gid() == "pareto"]
    pf = t[t["pareto"]].sort_values("peak_tau")
    np.testing.assert_array_equal(line.get_xdata(), pf["fraction_full_rotation"])
    np.testing.assert_array_equal(line.get_ydata(), pf["peak_tau"])
    fig = sweep.plot_slice(spec, t, "R", "L2_3")
    mesh = fig.axes[0].collections[0]
    # the slice holds yO3 at the level nearest the paper's 0.6 (levels 0.5, 0.7: the first)
    sl = t[t["yO3"] == 0.5].sort_values(["L2_3", "R"])
    np.testing.assert_array_equal(
        np.asarray(mesh.get_array()).ravel(), sl["fraction_full_rotation"].to_numpy()
    )
    (dots,) = [ln for ln in fig.axes[0].lines if ln.get_gid() == "all-full"]
    assert len(dots.get_xdata()) == sl["all_full_rotation"].sum()


def test_outputs_on_disk(reference):
    out = reference.output
    s = json.loads((out / "summary.json").read_text())
    assert s["complete"] and s["designs"] == 18 and s["workspace_points"] == 49
    for f in s["files"]:
        assert (out / f).is_file(), f
    for png in out.glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    ws = pd.read_parquet(out / "workspace.parquet")
    assert len(ws) == 49 and ws["selected"].sum() == 2
    assert s["pareto"] == [r for r in s["pareto"] if reference.table["pareto"][r["design"]]]
    assert not list(out.rglob("*.part"))


# ----------------------------------------------------------------------------------------------
# sampling and workspace
# ----------------------------------------------------------------------------------------------


def test_sampling_grid_random_lhs():
    grid = sample_designs(parse_spec(small_spec()))
    assert grid.shape == (18, 10)
    assert sorted(set(grid[:, 0])) == pytest.approx([0.06, 0.11, 0.16])
    np.testing.assert_array_equal(grid[:, 1], PAPER_DESIGN.L1[0])  # unswept: the base value
    ranges = {"R": [0.05, 0.15], "xO3": [-0.1, 0.2]}
    for method in ("random", "lhs"):
        a = sample_designs(
            parse_spec(
                small_spec(parameters=ranges, sampling={"method": method, "n": 40, "seed": 3, "levels": None})
            )
        )
        b = sample_designs(
            parse_spec(
                small_spec(parameters=ranges, sampling={"method": method, "n": 40, "seed": 3, "levels": None})
            )
        )
        c = sample_designs(
            parse_spec(
                small_spec(parameters=ranges, sampling={"method": method, "n": 40, "seed": 4, "levels": None})
            )
        )
        np.testing.assert_array_equal(a, b)
        assert not np.array_equal(a, c)
        assert a.shape == (40, 10) and (a[:, 0] >= 0.05).all() and (a[:, 0] <= 0.15).all()
        if method == "lhs":  # one sample per stratum along each swept axis
            for k, (lo, hi) in ((0, (0.05, 0.15)), (8, (-0.1, 0.2))):
                strata = np.floor((a[:, k] - lo) / (hi - lo) * 40).astype(int)
                assert sorted(strata) == list(range(40))


def test_fixed_parameter_and_base_override():
    spec = parse_spec(
        small_spec(parameters={"xO3": 0.02}, base={"mp": 0.7, "Ip": 0.002, "L1": [0.3, 0.31, 0.32]})
    )
    rows = sample_designs(spec)
    assert (rows[:, PARAMETERS.index("xO3")] == 0.02).all()
    assert (rows[:, PARAMETERS.index("L1_2")] == 0.31).all()
    assert spec.base.mp == 0.7 and spec.swept == ("R", "L2_3", "yO3")


def test_workspace_points():
    disc = sweep.Workspace(center=(0.1, 0.3), radius=0.05, resolution=0.01)
    p = workspace_points(disc)
    r = np.hypot(p[:, 0] - 0.1, p[:, 1] - 0.3)
    assert (r <= 0.05 + 1e-12).all() and np.isclose(r, 0.05).sum() >= 32
    assert np.any(np.all(np.isclose(p, [0.1, 0.3]), axis=1))
    box = sweep.Workspace(shape=sweep.WorkspaceShape.BOX, box=(-0.1, 0.1, 0.2, 0.25), resolution=0.04)
    b = workspace_points(box)
    assert b.shape == (6 * 3, 2) and b[:, 0].min() == -0.1 and b[:, 0].max() == 0.1 and b[:, 1].max() == 0.25
    sel = select_points(p, 3)
    assert np.allclose(p[sel[0]], [0.1, 0.3]) and np.isclose(np.hypot(*(p[sel[1]] - p[sel[0]])), 0.05)


# ----------------------------------------------------------------------------------------------
# the spec's errors
# ----------------------------------------------------------------------------------------------

BAD = [
    ("[parameters]\nR = [0.1, 0.2]\nfoo = [1, 2]\n", "parameters.foo"),
    ("[parameters]\nR = [0.2, 0.1]\n", "parameters.R"),  # empty range
    ('[parameters]\nR = "wide"\n', "parameters.R"),
    ("[parameters]\nR = [0.1, 0.2, 0.3]\n", "parameters.R"),
    ("[parameters]\nL1_3 = [-0.1, 0.2]\n", "parameters.L1_3"),
    ('[parameters]\nR = [0.1, 0.2]\n[sampling]\nmethod = "lhs"\nn = "ten"\n', "sampling.n"),
    ('[parameters]\nR = [0.1, 0.2]\n[sampling]\nmethod = "sobol"\n', "sampling.method"),
    ('[parameters]\nR = [0.1, 0.2]\n[sampling]\nmethod = "random"\n', "sampling.n"),
    ("[parameters]\nR = [0.1, 0.2]\n[sampling]\nlevels = { yO3 = 3 }\n", "sampling.levels.yO3"),
    ("[parameters]\nR = [0.1, 0.2]\n[chunks]\ndesigns = 0\n", "chunks.designs"),
    ("[parameters]\nR = [0.1, 0.2]\n[chunks]\nrows = 3\n", "chunks.rows"),
    ("[parameters]\nR = [0.1, 0.2]\n[torque]\nmax_iter = 2.5\n", "torque.max_iter"),
    ('[parameters]\nR = [0.1, 0.2]\n[torque]\ndesigns = "best"\n', "torque.designs"),
    ('[parameters]\nR = [0.1, 0.2]\n[base]\nmp = "heavy"\n', "mp"),
    ("[parameters]\nR = [0.1, 0.2]\n[base]\ncolour = 1\n", "base.colour"),
    ('[parameters]\nR = [0.1, 0.2]\n[plots]\nslices = [["R", "yO3"]]\n', "plots.slices"),
    ("[parameters]\nR = [0.1, 0.2]\n[extras]\n", "[extras]"),
    ("[sample]\nR = [0.1, 0.2]\nL2_3 = [0.3]\n", "sample.L2_3"),
    ('[parameters]\nR = [0.1, 0.2]\n[run]\nscheduler = "thread"\n', "run.scheduler"),
]
WS = "[workspace]\ncenter = [0.0, 0.35]\nradius = 0.1\nresolution = 0.02\n"


@pytest.mark.parametrize("text, key", BAD)
def test_bad_spec_names_key_and_file(tmp_path, text, key):
    f = tmp_path / "bad.toml"
    f.write_text(text + WS)
    with pytest.raises(SpecError) as exc:
        load_spec(f)
    assert key in str(exc.value) and str(f) in str(exc.value)
    assert isinstance(exc.value, InputError)


@pytest.mark.parametrize(
    "ws, key",
    [
        ("[workspace]\ncenter = [0.0, 0.35]\nresolution = 0.02\n", "workspace.radius"),
        (
            '[workspace]\nshape = "box"\nxmin = 0.1\nxmax = 0.0\nymin = 0\nymax = 1\nresolution = 0.1\n',
            "workspace.xmin",
        ),
        ("[workspace]\ncenter = [0.0, 0.35]\nradius = 0.1\nresolution = -1\n", "workspace.resolution"),
        ("", "[workspace]"),
    ],
)
def test_bad_workspace(tmp_path, ws, key):
    f = tmp_path / "bad.toml"
    f.write_text("[parameters]\nR = [0.1, 0.2]\n" + ws)
    with pytest.raises(SpecError, match=key.replace("[", r"\[").replace("]", r"\]")):
        load_spec(f)


def test_example_spec_parses():
    spec = load_spec(ROOT / "examples" / "sweep.toml")
    assert spec.swept == ("R", "L1_3", "L2_3", "yO3") and len(sample_designs(spec)) == 4 * 6 * 6 * 3
    assert spec.torque.method == "optimal"


# ----------------------------------------------------------------------------------------------
# command line, as a subprocess
# ----------------------------------------------------------------------------------------------


def _cli(*args, cwd=ROOT):
    return subprocess.run(
        [str(BIN / "decoupled-rrr"), *args], cwd=cwd, capture_output=True, text=True, timeout=120
    )


def test_cli_example_spec(tmp_path):
    out = tmp_path / "tmp"
    r = _cli("sweep", "--spec", "examples/sweep.toml", "--output", str(out), "--max-chunks", "4", "--quiet")
    assert r.returncode == 3 and "rerun to resume" in r.stderr
    assert len(_parts(out)) == 4 and not (out / "designs.parquet").exists()
    r = _cli(
        "sweep", "--spec", "examples/sweep.toml", "--output", str(out), "--progress"
    )  # a pipe: bar on request
    assert r.returncode == 0, r.stderr
    assert "432 designs" in r.stdout and "sweep: geometry" in r.stderr  # summary and progress bar
    assert "{" not in r.stdout and "8 ok" in r.stdout  # counts in words, not a Python dict
    s = json.loads((out / "summary.json").read_text())
    # the best designs printed with their swept parameters and a TOML ready for plan --design
    best = [ln for ln in r.stdout.splitlines() if ln.startswith(("least peak", "Pareto front"))]
    assert len(best) == (s["best_all_full_rotation"] is not None) + len(s["pareto"]) > 0
    for ln in best:
        assert all(f"{p} =" in ln or f"{p}=" in ln for p in s["swept_parameters"]) and "{" not in ln, ln
        assert (out / re.search(r"best/design_\d+\.toml", ln).group(0)).is_file(), ln
    # 432 designs in 3 chunks of 144, 513 points in 2 (256 + 257, no 1-point tail): 6 chunks
    assert s["chunks"]["geometry"]["reused"] == 4 and s["chunks"]["geometry"]["computed"] == 6 - 4
    assert "processes" in s["scheduler"]
    t = pd.read_parquet(out / "designs.parquet")
    assert len(t) == 432 and (t["torque_status"] == "ok").sum() == 8
    assert t["all_full_rotation"].sum() == s["all_full_rotation"] > 0
    assert {"slice-L1_3-L2_3.png", "slice-R-L2_3.png", "pareto.png"} <= {p.name for p in out.iterdir()}


def test_cli_bad_spec_exit_2(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("[parameters]\nR = [0.2, 0.1]\n" + WS)
    r = _cli("sweep", "--spec", str(f), "--output", str(tmp_path / "o"), "--quiet")
    assert r.returncode == 2
    assert "parameters.R" in r.stderr and str(f) in r.stderr and "Traceback" not in r.stderr
    r = _cli("sweep", "--spec", str(tmp_path / "missing.toml"), "--output", str(tmp_path / "o"))
    assert r.returncode == 2 and "missing.toml" in r.stderr
    r = _cli(
        "sweep",
        "--spec",
        str(ROOT / "examples" / "sweep.toml"),
        "--output",
        str(tmp_path / "o"),
        "--scheduler",
        "thread",
    )
    assert r.returncode == 2 and "--scheduler" in r.stderr and "'thread'" in r.stderr
    assert not (tmp_path / "o").exists()
    r = _cli("sweep", "--help")
    assert r.returncode == 0 and "--scheduler" in r.stdout and "--spec" in r.stdout
