"""The per-design table from the chunks' results, the Pareto front, the summary and the output files."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..design import design_to_toml
from ..formats.folders import FolderKind, write_summary
from ..io.atomic import atomic_path, atomic_write_text
from .kernel import evaluate_points
from .plots import plot_pareto, plot_slice
from .sampling import make_design
from .settings import PARAMETERS, Eligibility, Ranking, TorqueSettings, WorkspaceShape
from .store import digest, write_parquet

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = [
    "pareto_front",
    "assemble_geometry",
    "geometry_table",
    "cell_area",
    "add_crossing_areas",
    "choose_for_torque",
    "merge_torque",
    "make_summary",
    "best_file",
    "best_designs",
    "best_lines",
    "row_text",
    "write_outputs",
]

_COUNTS = ("n_points", "n_reach", "n_full", "n_mode_pos", "n_mode_neg", "n_full_pos", "n_full_neg")
AREA_COLUMNS = (
    "start_mode",
    "area_full_mode_pos",
    "area_full_mode_neg",
    "area_full_today",
    "area_gained_by_crossing",
)
"""Columns of :func:`add_crossing_areas` (areas in m^2)."""
_MINIMA = ("type1_margin", "type1_sine", "fivebar_sine", "leg3_margin")


def pareto_front(fraction: ArrayLike, peak: ArrayLike) -> np.ndarray:
    """Indices of the non-dominated designs (maximise ``fraction``, minimise ``peak``), by peak.

    NaN peaks are ignored. A design is dominated if another has fraction >= and peak <= with one
    of them strict.

    Examples
    --------
    >>> pareto_front([1.0, 0.5, 1.0, 0.8], [3.0, 1.0, 2.0, 2.5]).tolist()
    [1, 2]
    """
    f = np.asarray(fraction, dtype=float)
    t = np.asarray(peak, dtype=float)
    ok = np.flatnonzero(np.isfinite(t))
    order = ok[np.lexsort((ok, -f[ok], t[ok]))]
    front, best = [], -np.inf
    for i in order:
        if f[i] > best:
            front.append(int(i))
            best = f[i]
    return np.array(front, dtype=int)


def assemble_geometry(results: dict, N: int) -> dict:
    """Per-design columns, shape (N,), from the geometric chunks' results (sums and minima)."""
    out = {c: np.zeros(N, dtype=np.int64) for c in _COUNTS}
    out.update({c: np.full(N, np.inf) for c in _MINIMA})
    for res in results.values():
        ids = np.asarray(res["design"], dtype=np.int64)
        for c in _COUNTS:
            np.add.at(out[c], ids, np.asarray(res[c], dtype=np.int64))
        for c in _MINIMA:
            np.minimum.at(out[c], ids, np.asarray(res[c], dtype=float))
    return out


def geometry_table(params, geo: dict):
    """The per-design table of the geometric stage (see the package docstring for the columns)."""
    import pandas as pd

    N = len(params)
    table = pd.DataFrame({"design": np.arange(N, dtype=np.int64)})
    for k, name in enumerate(PARAMETERS):
        table[name] = params[:, k]
    table["n_points"] = geo["n_points"]
    table["n_full_rotation"] = geo["n_full"]
    table["fraction_full_rotation"] = geo["n_full"] / geo["n_points"]
    mode_change = (geo["n_mode_pos"] > 0) & (geo["n_mode_neg"] > 0)
    table["all_full_rotation"] = (geo["n_full"] == geo["n_points"]) & ~mode_change
    table["fivebar_mode_change"] = mode_change
    table["n_full_mode_pos"], table["n_full_mode_neg"] = geo["n_full_pos"], geo["n_full_neg"]
    for c in ("type1_margin", "type1_sine", "leg3_margin", "fivebar_sine"):
        table[c] = geo[c]
    return table


def cell_area(workspace) -> float:
    """The area (m^2) each workspace point stands for: dx dy of a box's grid (``resolution**2`` along an
    axis of one value), ``resolution**2`` for a disc (whose boundary ring counts as cells too: the areas
    then exceed the disc's by at most 2 pi radius resolution)."""
    h = workspace.resolution
    if workspace.shape is not WorkspaceShape.BOX:
        return h * h
    x0, x1, y0, y1 = workspace.box
    nx = max(1, math.ceil((x1 - x0) / h - 1e-9) + 1)
    ny = max(1, math.ceil((y1 - y0) / h - 1e-9) + 1)
    return ((x1 - x0) / (nx - 1) if nx > 1 else h) * ((y1 - y0) / (ny - 1) if ny > 1 else h)


def add_crossing_areas(spec, table) -> None:
    """Add :data:`AREA_COLUMNS` to the per-design table in place: ``start_mode``, the five-bar's
    assembly mode mu at ``spec.start`` (0 where C cannot be there off the singularity); the
    full-rotation area of C in each mode, ``area_full_mode_pos`` / ``_neg`` (m^2: full-rotation points
    of that mode times :func:`cell_area`); ``area_full_today``, the start mode's (what a plan that
    never crosses the five-bar's singularity reaches), and ``area_gained_by_crossing``, the other
    mode's (what crossing the curve adds, :mod:`decoupled_rrr.planning.fivebar`); both NaN where the
    start mode is 0. The areas count a mode's whole part of the workspace: where that part is not
    connected, the ones cut off from the start are counted too (``figures.workspace.workspace_regions``
    takes the connected regions; on the paper's robot they are the same)."""
    params = table[list(PARAMETERS)].to_numpy(dtype=float)
    v = evaluate_points(
        params,
        np.asarray(spec.start, dtype=float)[None],
        tuple(int(s) for s in spec.base.working),
        fivebar_tol=spec.workspace.fivebar_tol,
    )
    s5 = v.fivebar_sine[:, 0]
    mode = np.where(v.reach[:, 0] & (np.abs(s5) > spec.workspace.fivebar_tol), np.sign(s5), 0).astype(
        np.int64
    )
    cell = cell_area(spec.workspace)
    pos, neg = table["n_full_mode_pos"].to_numpy() * cell, table["n_full_mode_neg"].to_numpy() * cell
    table["start_mode"] = mode
    table["area_full_mode_pos"], table["area_full_mode_neg"] = pos, neg
    table["area_full_today"] = np.where(mode > 0, pos, np.where(mode < 0, neg, np.nan))
    table["area_gained_by_crossing"] = np.where(mode > 0, neg, np.where(mode < 0, pos, np.nan))


def choose_for_torque(ts: TorqueSettings, table, params, selected, working, tol):
    """Designs to plan (sorted indices) and every design's torque status."""
    N = len(table)
    status = np.full(N, "not eligible", dtype=object)
    if ts.designs is Eligibility.ALL:
        eligible = table["all_full_rotation"].to_numpy()
    else:
        eligible = evaluate_points(params, selected, working, fivebar_tol=tol).full_rotation.all(1)
    idx = np.flatnonzero(eligible)
    order = np.lexsort(
        (
            idx,
            -table["type1_margin"].to_numpy()[idx],
            -table["fraction_full_rotation"].to_numpy()[idx],
            -table["all_full_rotation"].to_numpy()[idx].astype(int),
        )
    )
    ranked = idx[order]
    if ts.top_k is not None and len(ranked) > ts.top_k:
        if ts.rank is Ranking.COVERAGE:
            pick = np.arange(ts.top_k)
        else:
            pick = np.unique(np.round(np.linspace(0, len(ranked) - 1, ts.top_k)).astype(int))
        status[ranked] = "not in top-k"
        ranked = ranked[pick]
    return np.sort(ranked), status


def merge_torque(table, results: dict, status) -> None:
    """Add the torque columns (NaN / -1 / '' for designs without a plan) to the table in place."""
    N = len(table)
    cols = {
        "peak_tau": np.full(N, np.nan),
        "peak_tau_1": np.full(N, np.nan),
        "peak_tau_2": np.full(N, np.nan),
        "peak_tau_3": np.full(N, np.nan),
        "peak_tau_point": np.full(N, -1, dtype=np.int64),
        "torque_unbounded": np.zeros(N, dtype=bool),
    }
    errors = np.full(N, "", dtype=object)
    for res in results.values():
        ids = np.asarray(res["design"], dtype=np.int64)
        for c in cols:
            cols[c][ids] = res[c]
        errors[ids] = list(res["torque_error"])
        status[ids[~np.asarray(res["torque_ok"], dtype=bool)]] = "failed"
    table["torque_status"] = status.astype(str)
    for c, v in cols.items():
        table[c] = v
    table["torque_error"] = errors.astype(str)


def make_summary(spec, table, selected, pf, geom_hash, torque_hash, stages, scheduler) -> dict:
    """The content of ``summary.json`` (``files`` is added by :func:`write_outputs`); adds the columns
    of :func:`add_crossing_areas` to ``table`` first."""
    add_crossing_areas(spec, table)

    def area(v) -> float | None:
        return None if not np.isfinite(v) else float(v)

    def row(i):
        r = table.iloc[int(i)]
        return {
            "design": int(r["design"]),
            **{p: float(r[p]) for p in PARAMETERS},
            "fraction_full_rotation": float(r["fraction_full_rotation"]),
            "all_full_rotation": bool(r["all_full_rotation"]),
            "type1_margin": float(r["type1_margin"]),
            "start_mode": int(r["start_mode"]),
            **{k: area(r[k]) for k in AREA_COLUMNS[1:]},
            "peak_tau": None if not np.isfinite(r["peak_tau"]) else float(r["peak_tau"]),
            "toml": best_file(int(r["design"])),
        }

    allf = table["all_full_rotation"].to_numpy()
    tau = table["peak_tau"].to_numpy()
    cand = np.flatnonzero(allf & np.isfinite(tau))
    best = row(cand[np.argmin(tau[cand])]) if len(cand) else None
    status = table["torque_status"].value_counts().to_dict()
    return {
        "complete": True,
        "spec": spec.source,
        "spec_hash": digest(spec.normalised()),
        "geometry_hash": geom_hash,
        "torque_hash": torque_hash,
        "designs": len(table),
        "workspace_points": int(table["n_points"].iloc[0]) if len(table) else 0,
        "swept_parameters": list(spec.swept),
        "sampling": spec.sampling.method.value,
        "all_full_rotation": int(allf.sum()),
        "fivebar_mode_change": int(table["fivebar_mode_change"].sum()),
        "fraction_full_rotation_mean": float(table["fraction_full_rotation"].mean()),
        "selected_points": np.asarray(selected).tolist(),
        "torque": {
            "enabled": spec.torque.enabled,
            "eligibility": spec.torque.designs.value,
            "top_k": spec.torque.top_k,
            "rank": spec.torque.rank.value,
            "method": spec.torque.method,
            "max_iter": spec.torque.max_iter,
            "status": {str(k): int(v) for k, v in status.items()},
        },
        "best_all_full_rotation": best,
        "pareto": [row(i) for i in pf],
        "chunks": stages,
        "scheduler": scheduler,
        "spec_normalised": spec.normalised(),
    }


def best_file(design: int) -> str:
    """Where a sweep writes the TOML of its design (row) ``design``: ``best/design_<design>.toml``."""
    return f"best/design_{design}.toml"


def best_designs(summary: dict) -> list[dict]:
    """The rows of ``summary.json`` that get a TOML: the Pareto front, then the best design with
    full rotation over the whole workspace if it is not on the front (each row once)."""
    rows = list(summary["pareto"])
    b = summary.get("best_all_full_rotation")
    if b is not None and b["design"] not in {r["design"] for r in rows}:
        rows.append(b)
    return rows


def row_text(row: dict, swept) -> str:
    """A design of the summary in one line: its swept parameters (m), coverage, peak |tau|, TOML."""
    params = ", ".join(f"{p} = {row[p]:.4g}" for p in swept) + " m"
    peak = "no torque plan" if row["peak_tau"] is None else f"peak |tau| {row['peak_tau']:.4g} N m"
    return (
        f"design {row['design']} ({params}): full rotation over {100 * row['fraction_full_rotation']:.3g} % "
        f"of the workspace, {peak}; {row['toml']}"
    )


def best_lines(summary: dict, output=None) -> list[str]:
    """What ``decoupled-rrr sweep`` prints about its best designs, one line each: the least peak
    |tau| with full rotation everywhere, then the Pareto front, each with its swept parameters and
    its TOML (under ``output`` if given), ready for ``decoupled-rrr plan --design``."""
    swept = summary["swept_parameters"]
    at = (lambda r: {**r, "toml": str(Path(output) / r["toml"])}) if output is not None else (lambda r: r)  # noqa: E731
    out = []
    b = summary.get("best_all_full_rotation")
    if b is not None:
        out.append("least peak |tau| with full rotation everywhere: " + row_text(at(b), swept))
    out += [
        f"Pareto front {k + 1}/{len(summary['pareto'])}: " + row_text(at(r), swept)
        for k, r in enumerate(summary["pareto"])
    ]
    return out


def _write_best(spec, output: Path, table, summary: dict) -> list[str]:
    """``best/design_<k>.toml`` of :func:`best_designs` (commented TOML, a header naming the sweep
    row); older ones not among them are removed. Returns the files written."""
    folder = output / "best"
    names = []
    for row in best_designs(summary):
        k = int(row["design"])
        design = make_design(spec.base, table.loc[k, list(PARAMETERS)].to_numpy(dtype=float))
        peak = "none" if row["peak_tau"] is None else f"{row['peak_tau']:.6g} N m"
        head = (
            f"# Design {k} of the sweep {spec.source or ''} (row {k} of designs.parquet): full rotation over "
            f"{100 * row['fraction_full_rotation']:.4g} % of the workspace, peak |tau| {peak}.\n"
            f"# Use it with: decoupled-rrr plan --design {best_file(k)} --output DIR\n"
        )
        folder.mkdir(parents=True, exist_ok=True)
        atomic_write_text(output / best_file(k), head + design_to_toml(design, comments=True))
        names.append(best_file(k))
    for old in folder.glob("design_*.toml") if folder.is_dir() else ():  # an earlier run's best designs
        if f"best/{old.name}" not in names:
            old.unlink()
    return names


def write_outputs(spec, output: Path, table, points, selected, summary: dict) -> None:
    """``designs.parquet``, ``workspace.parquet``, the slices, ``pareto.png``, the best designs'
    TOMLs (``best/design_<k>.toml``), then ``summary.json`` (``"kind": "sweep"`` first).

    The plots are drawn before any file is written; an earlier run's ``summary.json`` goes first and
    a failure while writing removes the tables written, so that the tables never stand without
    their summary. Slice plots and best designs of an earlier run that this one does not write are
    removed, so that the folder holds one run's outputs.
    """
    import pyarrow as pa

    figures = {f"slice-{p}-{q}.png": plot_slice(spec, table, p, q) for p, q in spec.slices}
    figures["pareto.png"] = plot_pareto(table)
    sel = np.zeros(len(points), dtype=bool)
    for c in np.asarray(selected):
        sel |= np.all(points == c, axis=1)
    (output / "summary.json").unlink(missing_ok=True)
    files: list[str] = []
    try:
        write_parquet(
            output / "designs.parquet",
            pa.Table.from_pandas(table, preserve_index=False),
            {
                "kind": "designs",
                "geometry_hash": summary["geometry_hash"],
                "torque_hash": summary["torque_hash"],
            },
        )
        files.append("designs.parquet")
        write_parquet(
            output / "workspace.parquet", pa.table({"x": points[:, 0], "y": points[:, 1], "selected": sel})
        )
        files.append("workspace.parquet")
        for name, fig in figures.items():
            _save(fig, output / name)
            files.append(name)
        files += _write_best(spec, output, table, summary)
    except BaseException:
        for name in files:
            (output / name).unlink(missing_ok=True)
        raise
    for old in output.glob("slice-*.png"):  # slices of an earlier spec that this one does not draw
        if old.name not in files and old.is_file():
            old.unlink()
    summary["files"] = files + ["summary.json"]
    summary.update(write_summary(output, FolderKind.SWEEP, summary))


def _save(fig, path: Path) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
