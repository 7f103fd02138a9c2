"""A tour of the Python API on the paper's robot
================================================

Run: ``python examples/api_tour.py [OUT_DIR]``. Each step prints what it computed; with OUT_DIR it
also saves a figure there. The same calls work in a Jupyter notebook.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from decoupled_rrr import (
    PAPER_DESIGN,
    PAPER_START_POSE,
    direct_geometry,
    full_rotation,
    inverse_dynamics,
    inverse_geometry,
    orientation_singularities,
)
from decoupled_rrr.planning import CPath, Method, MotionSpec, plan_motion, plan_paper


def main(out: Path | None = None) -> dict:
    d = PAPER_DESIGN
    # 1. geometry: IGM, then every DGM solution
    j = inverse_geometry(d, PAPER_START_POSE)
    sol = direct_geometry(d, j.q)
    print("q at the start pose (deg):", np.round(np.degrees(j.q), 3))
    print("DGM solutions for C (m):", np.round(sol.C, 4).tolist())
    # 2. singularities where the platform turns
    C = PAPER_START_POSE[:2]
    s = orientation_singularities(d, C)
    fr = full_rotation(d, C)
    print("orientation singularities (deg):", np.round(np.degrees(s.phi), 4), "full rotation:", fr.possible)
    # 3. the paper's two cases
    case1, case2 = plan_paper(method=Method.POLYNOMIAL), plan_paper(method=Method.CROSSING)
    print("Case 1 unbounded:", case1.unbounded, "| Case 2 peak |tau| (N m):", np.round(case2.peak_tau, 3))
    # 4. beyond the paper: two turns clockwise while C moves along an arc, optimised
    spec = MotionSpec(
        path=CPath(kind="circle", center=tuple(C), radius=0.02, arc=np.pi, duration=3.0),
        turns=-2,
        duration=3.0,
        method=Method.OPTIMAL,
        max_iter=40,
        samples=1201,
    )
    best = plan_motion(d, spec)
    print(
        "moving C, 2 turns: crossings at t =",
        np.round(best.singular_times, 4),
        "s; peak |tau| =",
        np.round(best.peak_tau, 3),
        "N m; residual",
        f"{best.max_condition_residual:.1e}",
    )
    # 5. torques on your own trajectory (any x, xd, xdd arrays of shape (N, 3))
    tr = case2.trajectory
    r = inverse_dynamics(d, tr.x, tr.xd, tr.xdd, xddd=tr.xddd)
    print("torques finite at the singular instants:", bool(np.isfinite(r.tau[r.singular]).all()))
    if out is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 3))
        ax.plot(best.trajectory.time, best.dynamics.tau, label=["tau1", "tau2", "tau3"])
        for ts in best.singular_times:
            ax.axvline(ts, color="k", ls="--", lw=0.8)
        ax.set(xlabel="t (s)", ylabel="tau (N m)", title="two turns with C moving (optimised)")
        ax.legend()
        out.mkdir(parents=True, exist_ok=True)
        fig.savefig(out / "api_tour.png", dpi=100, bbox_inches="tight")
    return {"case2_peak": case2.peak_tau, "moving": best}


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else None)
