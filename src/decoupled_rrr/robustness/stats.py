"""The study's statistics: the failure-probability bound, per-controller summaries, error envelopes."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Sequence

    import pandas as pd

__all__ = ["clopper_pearson_upper", "summarise", "envelope", "SUMMARY_QUANTITIES"]

SUMMARY_QUANTITIES = ("peak_phi_error", "final_phi_error", "peak_C_error", "final_C_error")
"""Columns of ``runs.parquet`` summarised by median, 95th percentile and maximum."""


def clopper_pearson_upper(failures: int, runs: int, *, confidence: float = 0.95) -> float:
    """One-sided Clopper-Pearson upper bound on a failure probability.

    The p for which observing at most ``failures`` in ``runs`` independent trials has probability
    1 - confidence: the ``confidence`` quantile of Beta(failures + 1, runs - failures), 1 when
    every run failed. With no failure it is ``1 - (1 - confidence) ** (1 / runs)`` (about
    3 / runs at 95 %: the rule of three).

    Examples
    --------
    >>> round(clopper_pearson_upper(0, 300), 6) == round(1 - 0.05 ** (1 / 300), 6)
    True
    >>> clopper_pearson_upper(3, 3)
    1.0
    """
    from scipy.special import betaincinv

    k, n = int(failures), int(runs)
    if n < 1 or not 0 <= k <= n:
        raise ValueError(f"need 0 <= failures <= runs and runs >= 1, got {k} of {n}")
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    if k == n:
        return 1.0
    if k == 0:
        return float(1.0 - (1.0 - confidence) ** (1.0 / n))
    return float(betaincinv(k + 1, n - k, confidence))


def _spread(values) -> dict:
    """Median, 95th percentile (linear interpolation) and maximum, ignoring NaN; None when empty."""
    v = np.asarray(values, dtype=float)
    v = v[~np.isnan(v)]
    if not len(v):
        return {"median": None, "p95": None, "max": None}
    return {"median": float(np.median(v)), "p95": float(np.percentile(v, 95)), "max": float(np.max(v))}


def summarise(runs: pd.DataFrame) -> dict:
    """Per plan and per controller (in order of first appearance) the study's numbers.

    Parameters
    ----------
    runs : pandas.DataFrame
        ``runs.parquet``: at least the columns plan, controller, kind, success, peak_phi_error,
        final_phi_error (rad) and peak_tau (N m).

    Returns
    -------
    dict
        ``{plan: {controller: {"kind", "runs", "successes", "success_rate", "p_fail_upper_95",
        "leg3_crossed", "fivebar_crossed", "peak_phi_error": {"median", "p95", "max"},
        "final_phi_error", "peak_C_error", "final_C_error": {...}, "peak_tau_max"}}}`` (the C errors in m,
        all None where the columns are absent or NaN); ``leg3_crossed`` and ``fivebar_crossed`` count
        the runs whose crossings of leg 3 (``crossings_made == crossings_planned == platform_flips``)
        and of the five-bar (``fivebar_made == fivebar_planned == fivebar_flips``) were made exactly as
        planned, in order and with no other flip (every run when the columns are absent), whatever
        else went wrong (the phi error at the goal).
    """
    out: dict = {}
    for plan in dict.fromkeys(runs["plan"]):
        of_plan = runs[runs["plan"] == plan]
        out[plan] = {}
        for ctrl in dict.fromkeys(of_plan["controller"]):
            r = of_plan[of_plan["controller"] == ctrl]
            n, ok = len(r), int(np.asarray(r["success"], dtype=bool).sum())
            tau = np.asarray(r["peak_tau"], dtype=float)
            made = {
                k: int(
                    np.sum(
                        (np.asarray(r[f"{k}_made"]) == np.asarray(r[f"{k}_planned"]))
                        & (np.asarray(r[f"{k}_made"]) == np.asarray(r[flips]))
                    )
                )
                if flips in r
                else n
                for k, flips in (("crossings", "platform_flips"), ("fivebar", "fivebar_flips"))
            }
            tau = tau[~np.isnan(tau)]
            out[plan][ctrl] = {
                "kind": str(r["kind"].iloc[0]),
                "runs": n,
                "successes": ok,
                "success_rate": ok / n,
                "p_fail_upper_95": clopper_pearson_upper(n - ok, n),
                "leg3_crossed": made["crossings"],
                "fivebar_crossed": made["fivebar"],
                **{q: _spread(r[q] if q in r else []) for q in SUMMARY_QUANTITIES},
                "peak_tau_max": float(tau.max()) if len(tau) else None,
            }
    return out


def envelope(
    times: Sequence[np.ndarray], errors: Sequence[np.ndarray]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Median and maximum over runs of |phi - phi_ref| at each control instant.

    Parameters
    ----------
    times : sequence of ndarray, shape (M_r,)
        Each run's control instants (s); they all start alike at the control rate, a run that
        stopped early has fewer.
    errors : sequence of ndarray, shape (M_r,)
        Each run's |phi - phi_ref| (rad) at those instants.

    Returns
    -------
    time : ndarray, shape (M,)
        The longest run's instants.
    median, maximum : ndarray, shape (M,)
        Over the runs that reach each instant (NaN values ignored; NaN where none has a value).
    count : ndarray of int, shape (M,)
        How many runs have a value at each instant.
    """
    lengths = [len(t) for t in times]
    if not lengths:
        empty = np.zeros(0)
        return empty, empty, empty, np.zeros(0, dtype=int)
    longest = int(np.argmax(lengths))
    time = np.asarray(times[longest], dtype=float)
    block = np.full((len(errors), len(time)), np.nan)
    for r, e in enumerate(errors):
        e = np.abs(np.asarray(e, dtype=float))
        block[r, : len(e)] = e
    count = np.sum(~np.isnan(block), axis=0)
    median, maximum = np.full(len(time), np.nan), np.full(len(time), np.nan)
    has = count > 0
    median[has] = np.nanmedian(block[:, has], axis=0)
    maximum[has] = np.nanmax(block[:, has], axis=0)
    return time, median, maximum, count
