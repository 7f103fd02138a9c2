"""What a ``reproduce`` run found, as data: the paper comparison and the content of ``summary.json``.

Pure functions of the run's state (:class:`decoupled_rrr.report.state.Run`); the
HTML (:mod:`decoupled_rrr.report.html`) renders what these return.
"""

from __future__ import annotations

import dataclasses
import math
import platform
from importlib.metadata import version

import numpy as np

from ..design import PAPER_DESIGN, PAPER_START_POSE, Design
from ..dynamics import point_masses, reduced_parameters
from ..paper import (
    PAPER_CITATION,
    PAPER_PHI_END_DEG,
    PAPER_PHI_START_DEG,
    PAPER_S_COEFFICIENTS,
    PAPER_SEGMENT_TIMES,
    PAPER_SINGULAR_DEG,
    implied_singular_angles,
    poly_value,
    printed_s_coefficients,
    s3_high_order_from_printed_low_order,
    segment_coefficients,
)
from ..planning import Method
from ..singularities import orientation_singularities
from .player import PLAYER_STEP, frame_indices
from .text import deg, num, seconds

__all__ = ["VERSION", "design_dict", "robot_poses", "run_outcome", "summary"]

VERSION = version("decoupled-rrr")
"""The package's version, as installed (pyproject.toml is where it is written)."""


def _deg(a) -> np.ndarray:
    return np.degrees(np.asarray(a, dtype=float))


def _wrap360(a_deg):
    return np.mod(np.asarray(a_deg, dtype=float), 360.0)


def design_dict(design: Design) -> dict:
    """The design's fields (SI, as :class:`~decoupled_rrr.design.Design` holds them) but its
    ``source``, for summary.json."""
    return {f.name: getattr(design, f.name) for f in dataclasses.fields(design) if f.name != "source"}


def robot_poses(run):
    """(stem, title, pose) of the start and of each singular configuration."""
    out = [
        (
            "robot_start",
            f"start: φ = {deg(np.degrees(PAPER_START_POSE[2]), 2)}",
            np.array([run.C[0], run.C[1], PAPER_START_POSE[2]]),
        )
    ]
    for k, (phi, q13) in enumerate(zip(run.sing.phi, run.sing.q13, strict=True)):
        out.append(
            (
                f"robot_singular_{k + 1}",
                f"singular {k + 1}: φ = {deg(np.degrees(phi), 2)}, q₁₃ = {deg(np.degrees(q13), 2)}",
                np.array([run.C[0], run.C[1], phi]),
            )
        )
    return out


def run_outcome(details: dict, crossings_made: bool) -> str:
    """What a MuJoCo run did, in words and in the report's units (deg, s)."""
    planned, made = details.get("planned_flips", []), details.get("simulated_flips", [])
    if crossings_made:
        return (
            f"crossed both singularities as planned ({len(made)} platform-mode flips, "
            "at the planned instants)"
        )
    parts = []
    if not details.get("completed", True):
        parts.append("MuJoCo stopped on a diverging state")
    lost = details.get("time_phi_error_exceeded")
    if lost is not None:
        parts.append(
            f"its φ error passed the {deg(math.degrees(details['phi_tolerance']), 1)} tolerance at "
            f"t = {seconds(lost)}"
        )
    parts.append(f"its platform flipped {len(made)} times for {len(planned)} planned")
    if "final_phi" in details:
        parts.append(
            f"it ended at φ = {deg(math.degrees(details['final_phi']), 0)} instead of "
            f"{deg(math.degrees(details['final_phi_planned']), 0)}"
        )
    return "lost the motion: " + "; ".join(parts)


def _plan_summary(plan) -> dict:
    """``Plan.summary()`` and what the report adds; an unbounded actuator's ``peak_tau``,
    ``peak_tau_max`` and ``rms_tau`` are infinite (null in summary.json: the integral of c^2/(t - t_s)^2
    diverges), its ``pole_coefficient_Nms`` says how it grows."""
    summary = plan.summary()
    s = summary.as_dict()
    s["peak_tau_max"] = float(np.max(summary.peak_tau))
    s["knots"] = plan.motion.phi.knots.tolist()
    s["power_coefficients"] = plan.motion.phi.power_coefficients().tolist()
    if plan.method is not Method.POLYNOMIAL:
        coeffs, delta = segment_coefficients(plan)
        s["s_coefficients"] = coeffs.tolist()
        s["segment_angles_deg"] = _deg(delta).tolist()
    rms = np.sqrt(
        np.mean(
            np.where(np.isfinite(plan.dynamics.tau), plan.dynamics.tau, np.nan) ** 2,
            axis=0,
            where=np.isfinite(plan.dynamics.tau),
        )
    )
    s["rms_tau"] = np.where(plan.unbounded_actuators, np.inf, rms).tolist()
    return s


def _pole_strength(plan) -> list[dict]:
    """Case 1 near each singular instant: the model's pole coefficients c (N m s, one per actuator,
    ``Plan.pole_coefficients``) and |tau_3| |t - t_s| on the nearest samples, which tends to c_3."""
    t, tau = plan.trajectory.time, plan.dynamics.tau[:, 2]
    out = []
    for ts, c in zip(plan.pole_times, plan.pole_coefficients, strict=True):
        k0 = int(np.argmin(np.abs(t - ts)))
        rows = []
        for k in (k0 - 8, k0 - 4, k0 - 2, k0 - 1, k0 + 1, k0 + 2, k0 + 4, k0 + 8):
            if 0 <= k < len(t) and np.isfinite(tau[k]):
                rows.append(
                    {
                        "t": float(t[k]),
                        "dt": float(t[k] - ts),
                        "tau3": float(tau[k]),
                        "product": float(abs(tau[k]) * abs(t[k] - ts)),
                    }
                )
        out.append(
            {"t_s": float(ts), "tau3_at_t_s": tau[k0], "pole_coefficient_Nms": c.tolist(), "samples": rows}
        )
    return out


def _paper_comparison(run) -> dict:
    """The seed's printed values beside the model's, with the computation that shows each difference."""
    c1, c2 = run.plans["case1"], run.plans["case2"]
    p = reduced_parameters(run.design)
    model_phi = _deg(run.sing.phi)
    q13_wrapped = _wrap360(_deg(run.sing.q13))
    implied = implied_singular_angles(
        PAPER_S_COEFFICIENTS[1][1],
        PAPER_S_COEFFICIENTS[2][1],
        start_deg=PAPER_PHI_START_DEG,
        turn_deg=PAPER_PHI_END_DEG - PAPER_PHI_START_DEG,
    )
    other_mode = orientation_singularities(
        run.design, run.C, working=(run.design.working[0], run.design.working[1], -run.design.working[2])
    )
    ours, delta = segment_coefficients(c2)
    printed = printed_s_coefficients()
    h = np.diff(PAPER_SEGMENT_TIMES)
    ends = []
    for k in range(3):
        ends.append(
            {
                "segment": k + 1,
                "printed": [poly_value(printed[k], h[k], d) for d in range(4)],
                "ours": [poly_value(ours[k], float(np.diff(c2.motion.phi.knots)[k]), d) for d in range(4)]
                if len(ours) > k
                else None,
            }
        )
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = (
            np.where(printed != 0, (ours[:3] - printed) / np.abs(printed), np.nan) if len(ours) >= 3 else None
        )
    refit = s3_high_order_from_printed_low_order() if len(ours) >= 3 else None
    pm = point_masses(run.design) if all(0 < r < 1 for r in run.design.r2) else None
    L1 = np.asarray(run.design.L1)
    K_printed = (
        (pm[1] * np.asarray(run.design.r2) * (1 - np.asarray(run.design.r2)) * L1**2).tolist() if pm else None
    )
    K_check = (
        (pm[1] * np.asarray(run.design.r2) * (1 - np.asarray(run.design.r2)) * L1).tolist() if pm else None
    )
    case1_far = c1.dynamics.tau[
        np.all(
            np.abs(c1.trajectory.time[:, None] - c1.singular_times[None]) > 0.02 * c1.spec.duration, axis=1
        )
    ]
    return {
        "paper_design": run.design == PAPER_DESIGN,
        "singular_angles": {
            "paper_deg": list(PAPER_SINGULAR_DEG),
            "model_phi_deg": model_phi.tolist(),
            "model_q13_deg_0_360": q13_wrapped.tolist(),
            "implied_by_printed_coefficients_deg": list(implied),
            "other_leg3_mode_phi_deg": _deg(other_mode.phi).tolist(),
        },
        "coefficients": {
            "printed": printed.tolist(),
            "ours": ours.tolist(),
            "relative_difference": None if rel is None else rel.tolist(),
            "segment_angles_deg": _deg(delta).tolist(),
            "end_values": ends,
            "s3_high_order_from_printed_low_order": refit,
        },
        "tau12_claim": {
            "paper": "tau1 = tau2 = 0 when C is fixed",
            "case2_peak_tau": c2.peak_tau.tolist(),
            "case1_peak_tau_away_from_singularities": np.max(np.abs(case1_far), axis=0).tolist()
            if len(case1_far)
            else None,
            "I_r4": p.I_r4,
            "K3": float(p.K[2]),
            "I_r3": p.I_r3,
        },
        "eq6_typo": {"I_r3": p.I_r3, "I_r4": p.I_r4},
        "I_r2_units": {
            "ours_kg_m": p.K.tolist(),
            "printed_formula_kg_m2": K_printed,
            "ours_from_point_masses": K_check,
        },
        "case1_pole": _pole_strength(c1),
    }


def _simulation_summary(run) -> dict:
    if run.sim_skipped is not None:
        return {"ran": False, "skipped_reason": run.sim_skipped, "runs": {}, "verdict": run.sim_skipped}
    runs = {}
    for name, (text, plan, res) in run.sims.items():
        runs[name] = {
            "description": text,
            "plan": plan.method.value,
            "crossings_made": bool(res.crossings_made),
            "peak_phi_error": res.peak_phi_error,
            "peak_phi_error_deg": math.degrees(res.peak_phi_error),
            "peak_closure_error": res.peak_closure_error,
            "outcome": res.details.get("outcome"),
            "outcome_text": run_outcome(res.details, bool(res.crossings_made)),
            "details": res.details,
        }
    ok2 = runs["case2_feedforward"]["crossings_made"]
    okopt = runs["optimal_feedforward"]["crossings_made"]
    bad1 = not runs["case1_clipped"]["crossings_made"]
    c1 = runs["case1_clipped"]
    verdict = (
        f"Case 2 {'crosses both singularities and completes the turn' if ok2 else 'does not track its plan'} "
        "in MuJoCo on its planned torques alone "
        f"(peak φ error {num(runs['case2_feedforward']['peak_phi_error_deg'], 2)}°); "
        f"the optimised plan {'does too' if okopt else 'does not'} "
        f"(peak φ error {num(runs['optimal_feedforward']['peak_phi_error_deg'], 2)}°); "
        "Case 1, its torques clipped, "
        + (
            run_outcome(c1["details"], False).replace("lost the motion: ", "loses the motion: ")
            if bad1
            else "still tracks"
        )
        + "."
    )
    return {
        "ran": True,
        "skipped_reason": None,
        "runs": runs,
        "verdict": verdict,
        "all_as_expected": bool(ok2 and okopt and bad1),
    }


def summary(run) -> dict:
    """The content of ``summary.json`` (before :func:`decoupled_rrr.io.json_io.json_ready`)."""
    c2, opt = run.plans["case2"], run.plans["optimal"]
    peak2, peako = float(np.max(c2.peak_tau)), float(np.max(opt.peak_tau))
    anim = run.animation
    return {
        "generator": "decoupled-rrr reproduce",
        "version": VERSION,
        "paper": PAPER_CITATION,
        "design": design_dict(run.design),
        "design_source": run.design.source,
        "start_pose": {
            "x": float(run.C[0]),
            "y": float(run.C[1]),
            "phi_deg": float(np.degrees(PAPER_START_POSE[2])),
        },
        "singularities": {
            "C": run.C.tolist(),
            "phi": run.sing.phi.tolist(),
            "phi_deg": _deg(run.sing.phi).tolist(),
            "q13_deg": _deg(run.sing.q13).tolist(),
            "extended": run.sing.extended.tolist(),
            "t_s": run.sing.t_s.tolist(),
            "full_rotation": {
                "possible": run.fullrot.possible,
                "q13_range_deg": _deg(run.fullrot.q13_range).tolist(),
                "margin": run.fullrot.margin,
            },
        },
        "plans": {name: _plan_summary(plan) for name, plan in run.plans.items()},
        "optimised_vs_case2": {
            "peak_tau_case2": peak2,
            "peak_tau_optimal": peako,
            "reduction": 1.0 - peako / peak2 if peak2 > 0 else None,
        },
        "paper_comparison": _paper_comparison(run),
        "simulation": _simulation_summary(run),
        "animation": None
        if anim is None
        else {
            "gif": anim.gif.name,
            "mp4": anim.mp4.name if anim.mp4 else None,
            "frames": len(anim.times),
            "fps": anim.fps,
            "size": list(anim.size),
        },
        "robustness": run.robustness,
        "player": {
            "plans": list(run.plans),
            "frame_step": PLAYER_STEP,
            "frames": {k: len(frame_indices(p, PLAYER_STEP)) for k, p in run.plans.items()},
        },
        "figures": sorted(run.inline),
        "files": sorted(run.files + ["summary.json", "report.html"]),
        "timings": dict(run.timings),
        "environment": {"python": platform.python_version(), "platform": platform.platform()},
    }
