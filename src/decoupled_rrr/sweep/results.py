"""The per-design table from the chunks' results, the Pareto front, the summary and the output files."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..files.atomic import atomic_path
from ..files.json_io import write_json
from .kernel import evaluate_points
from .plots import plot_pareto, plot_slice
from .settings import PARAMETERS, Eligibility, Ranking, TorqueSettings
from .store import digest, write_parquet

__all__ = ["pareto_front", "assemble_geometry", "geometry_table", "choose_for_torque", "merge_torque",
           "make_summary", "write_outputs"]

_COUNTS = ("n_points", "n_reach", "n_full", "n_mode_pos", "n_mode_neg")
_MINIMA = ("type1_margin", "type1_sine", "fivebar_sine", "leg3_margin")


def pareto_front(fraction, peak) -> np.ndarray:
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
    for c in ("type1_margin", "type1_sine", "leg3_margin", "fivebar_sine"):
        table[c] = geo[c]
    return table


def choose_for_torque(ts: TorqueSettings, table, params, selected, working, tol):
    """Designs to plan (sorted indices) and every design's torque status."""
    N = len(table)
    status = np.full(N, "not eligible", dtype=object)
    if ts.designs is Eligibility.ALL:
        eligible = table["all_full_rotation"].to_numpy()
    else:
        eligible = evaluate_points(params, selected, working, fivebar_tol=tol).full_rotation.all(1)
    idx = np.flatnonzero(eligible)
    order = np.lexsort((idx, -table["type1_margin"].to_numpy()[idx],
                        -table["fraction_full_rotation"].to_numpy()[idx],
                        -table["all_full_rotation"].to_numpy()[idx].astype(int)))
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
        "peak_tau": np.full(N, np.nan), "peak_tau_1": np.full(N, np.nan), "peak_tau_2": np.full(N, np.nan),
        "peak_tau_3": np.full(N, np.nan), "peak_tau_point": np.full(N, -1, dtype=np.int64),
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
    """The content of ``summary.json`` (``files`` is added by :func:`write_outputs`)."""
    def row(i):
        r = table.iloc[int(i)]
        return {"design": int(r["design"]), **{p: float(r[p]) for p in PARAMETERS},
                "fraction_full_rotation": float(r["fraction_full_rotation"]),
                "all_full_rotation": bool(r["all_full_rotation"]),
                "type1_margin": float(r["type1_margin"]),
                "peak_tau": None if not np.isfinite(r["peak_tau"]) else float(r["peak_tau"])}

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


def write_outputs(spec, output: Path, table, points, selected, summary: dict) -> None:
    """``designs.parquet``, ``workspace.parquet``, the slices, ``pareto.png``, then ``summary.json``.

    Slice plots of an earlier run that this spec does not draw are removed, so that the folder
    holds one run's outputs.
    """
    import pyarrow as pa

    write_parquet(output / "designs.parquet", pa.Table.from_pandas(table, preserve_index=False),
                  {"kind": "designs", "geometry_hash": summary["geometry_hash"],
                   "torque_hash": summary["torque_hash"]})
    sel = np.zeros(len(points), dtype=bool)
    for c in np.asarray(selected):
        sel |= np.all(points == c, axis=1)
    write_parquet(output / "workspace.parquet", pa.table({"x": points[:, 0], "y": points[:, 1], "selected": sel}))
    files = ["designs.parquet", "workspace.parquet"]
    for p, q in spec.slices:
        name = f"slice-{p}-{q}.png"
        _save(plot_slice(spec, table, p, q), output / name)
        files.append(name)
    _save(plot_pareto(table), output / "pareto.png")
    files.append("pareto.png")
    for old in output.glob("slice-*.png"):  # slices of an earlier spec that this one does not draw
        if old.name not in files and old.is_file():
            old.unlink()
    summary["files"] = files + ["summary.json"]
    write_json(output / "summary.json", summary)


def _save(fig, path: Path) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
