"""The report's interactive player: the plans' samples as data for ``templates/player.js``.

The player draws the robot as SVG from the plan's own samples (every ``step``-th sample plus
each singular instant, which is a sample of every plan), a torque plot and a phi plot with a
cursor in step, and highlights the singular configurations; Case 1, Case 2 and the optimised
plan are selectable. Everything it shows is in :func:`player_data`, embedded in the page as a
JSON data block (not executed); the script is small, inlined and allowed by its hash in the
page's Content-Security-Policy (:func:`script_hash`).

Numbers are rounded for the wire: positions to 0.1 mm, torques to 1 mN m, angles to 0.01 deg,
times to 0.1 ms. Case 1's torque is infinite at its singular samples: ``null`` there.
"""

from __future__ import annotations

import base64
import hashlib
import json
from importlib.resources import files

import numpy as np

from ..geometry import inverse_geometry

__all__ = ["player_data", "player_json", "player_script", "script_hash", "frame_indices", "PLAYER_STEP"]

PLAYER_STEP = 5
"""Every PLAYER_STEP-th sample of a plan is a frame of the player (the paper's 1 ms samples: 5 ms)."""


def frame_indices(plan, step: int = PLAYER_STEP) -> np.ndarray:
    """Indices of the plan's samples shown: every ``step``-th, the last, and each singular instant."""
    t = plan.trajectory.time
    n = len(t)
    sing = np.searchsorted(t, plan.singular_times)
    return np.unique(np.concatenate([np.arange(0, n, step), [n - 1], sing[sing < n]])).astype(int)


def _round(a, digits: int) -> list:
    a = np.asarray(a, dtype=float)
    out = np.round(a, digits).tolist()
    if not np.all(np.isfinite(a)):  # inf -> None (JSON null)
        flat = np.ravel(a)
        out = np.array(out, dtype=object).ravel()
        out[~np.isfinite(flat)] = None
        out = out.reshape(a.shape).tolist()
    return out


def _plan_entry(key: str, plan, step: int) -> dict:
    from ..figures.plots import plan_label  # matplotlib: only when the page is made
    from ..figures.style import torque_axis_limit

    k = frame_indices(plan, step)
    tr = plan.trajectory
    j = inverse_geometry(plan.design, tr.x[k])
    pts = np.concatenate([j.A[:, 0], j.A[:, 1], j.A[:, 2], j.B[:, 0], j.B[:, 2]], axis=1)  # A1 A2 A3 C B3
    tau = plan.dynamics.tau[k]
    lims = [torque_axis_limit(plan, i) for i in range(3)]
    finite = np.isfinite(plan.dynamics.tau)
    bound = (
        max(v for v in lims if v is not None)
        if any(v is not None for v in lims)
        else float(np.max(np.abs(plan.dynamics.tau[finite])))
    )
    t = tr.time[k]
    sing = [int(np.argmin(np.abs(t - ts))) for ts in plan.singular_times]
    return {
        "key": key,
        "label": plan_label(plan),
        "t": _round(t, 4),
        "p": _round(pts.ravel(), 4),
        "tau": _round(tau.ravel(), 3),
        "phi": _round(np.degrees(tr.x[k, 2]), 2),
        "q13": _round(np.degrees(np.unwrap(plan.dynamics.q[:, 2]))[k], 2),
        "sing": sing,
        "ts": _round(plan.singular_times, 4),
        "phis": _round(np.degrees(plan.singular_phi), 2),
        "taulim": round(1.08 * bound, 2),
        "unbounded": bool(plan.unbounded),
    }


def player_data(plans: dict, *, step: int = PLAYER_STEP, selected: str = "case2") -> dict:
    """The player's data: the base, the view box and each plan's frames (module doc).

    Parameters
    ----------
    plans : dict of key to Plan
        Plans of one design, shown in this order (the report: case1, case2, optimal).
    step : int
        Every ``step``-th sample of a plan is a frame (the paper's 1 ms samples: 5 ms frames).
    selected : str
        The plan shown first.
    """
    entries = [_plan_entry(key, plan, step) for key, plan in plans.items()]
    design = next(iter(plans.values())).design
    base = np.asarray(design.base, dtype=float)
    allp = np.concatenate([np.reshape(e["p"], (-1, 2)) for e in entries] + [base])
    lo, hi = allp.min(0), allp.max(0)
    pad = 0.08 * float(np.max(hi - lo))
    return {
        "base": _round(base, 4),
        "view": _round([lo[0] - pad, lo[1] - pad, hi[0] + pad, hi[1] + pad], 4),
        "R": float(design.R),
        "selected": selected if selected in plans else entries[0]["key"],
        "plans": entries,
    }


def player_json(data: dict) -> str:
    """``data`` as compact JSON that is safe inside a ``<script type="application/json">`` block."""
    text = json.dumps(data, separators=(",", ":"), allow_nan=False)
    return text.replace("</", "<\\/").replace("<!--", "<\\!--")


def player_script() -> str:
    """The player's JavaScript (``templates/player.js``), as inlined in the page."""
    return files("decoupled_rrr.report").joinpath("templates", "player.js").read_text(encoding="utf-8")


def script_hash(script: str) -> str:
    """The CSP source ``'sha256-...'`` that allows exactly this inline script."""
    return (
        "'sha256-" + base64.b64encode(hashlib.sha256(script.encode("utf-8")).digest()).decode("ascii") + "'"
    )
