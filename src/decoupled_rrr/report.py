"""The main job: ``decoupled-rrr reproduce`` runs the paper's example end to end and reports it.

:func:`reproduce` computes, on the built-in design (or a design file):

1. the orientation singularities at the paper's C = (-0.1, 0.45) m;
2. Case 1 (Eq. 8), Case 2 (Eq. 9) and the optimised crossing plan, with their torques;
3. the MuJoCo simulation of those plans (when :mod:`decoupled_rrr.simulation` and ``mujoco`` are
   available): Case 2 with feedforward only and with PD feedback, the optimised plan, and Case 1
   with its torques clipped at ten times Case 2's peak;

and writes into the output folder: ``fig2a``, ``fig2b``, ``fig3a``, ``fig3b`` and ``fig_optimal``
(PNG and SVG), the robot at its start and at each singular configuration (``robot_start``,
``robot_singular_1``, ...), ``animation.gif`` (and ``animation.mp4`` where ffmpeg exists),
``summary.json`` and a self-contained ``report.html`` (every image embedded as a data: URI, inline
CSS, no external reference: it opens offline and makes no network request).

The paper's printed values appear in the report beside the model's, each with its source in the
paper; every number of ours is computed at run time. The whole folder is built in a temporary
folder beside the target and moved into place at the end (:func:`decoupled_rrr.files.atomic.atomic_dir`):
a run that fails or is interrupted leaves the previous folder, or none, never a half-written one.
"""

from __future__ import annotations

import base64
import dataclasses
import datetime as _dt
import html
import json
import math
import os
import platform
import sys
import time as _time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import __version__
from .files.atomic import atomic_dir, atomic_write_text
from .design import PAPER_DESIGN, PAPER_START_POSE, Design, load_design
from .dynamics import point_masses, reduced_parameters
from .errors import InputError
from .planning import Method, plan_paper
from .singularities import full_rotation, orientation_singularities

__all__ = [
    "PAPER_CITATION",
    "PAPER_SINGULAR_DEG",
    "PAPER_S_COEFFICIENTS",
    "ReproduceResult",
    "reproduce",
    "segment_coefficients",
    "implied_singular_angles",
    "add_parser",
    "run",
]

PAPER_CITATION = (
    "S. Briot, V. Arakelian, D. Chablat, P. Wenger, \"Optimal Force Generation of 3-RRR Decoupled Planar "
    "Robots for Ensuring Unlimited Platform Rotation\", RoManSy 19, Springer, 2012, pp. 109-116 (hal-00687694)"
)

# ------------------------------------------------------------------------------------------------
# The paper's printed values (results, not inputs): each is compared with the model at run time.
# ------------------------------------------------------------------------------------------------
PAPER_SINGULAR_DEG = (269.0, 328.0)
"""Section 3.2: "Singularities will appear for phi_s1 ~ 269 deg and phi_s2 ~ 328 deg"."""

PAPER_S_COEFFICIENTS = (
    {4: 441.8819, 5: -2074.5386, 6: 3411.5717, 7: -1932.0441},
    {1: 0.1690, 2: 0.0159, 4: 443.8291, 5: -2116.1982, 6: 3521.1306, 7: -2011.4236},
    {1: 2.4400, 2: 3.8429, 4: 15.8838, 5: -316.3353, 6: 746.8231, 7: -506.5084},
)
"""Section 3.2, the polynomials s_1, s_2, s_3 printed after Eq. (9): coefficient of (t - t_k)^n by n,
t_k = 0, 0.5, 1 s (the printed "0.1690t" of s_2 is 0.1690 (t - t_f1)); powers not printed are 0."""

PAPER_SEGMENT_TIMES = (0.0, 0.5, 1.0, 1.5)
"""Section 3.2: t_0 = 0, t_f1 = 0.5 s, t_f2 = 1 s, t_f3 = 1.5 s."""

PAPER_PHI_START_DEG, PAPER_PHI_END_DEG = 90.0, 450.0
"""Eq. (9): phi runs from 90 deg to 450 deg."""

FEEDBACK = (50.0, 4.0)
"""PD gains (N m/rad, N m s/rad) of the feedback run: kd ~ 2 sqrt(kp J) for the actuators' own
inertia J = I_r1i = 0.072 kg m^2 of the paper's design (critically damped, ~26 rad/s)."""

CASE1_LIMIT_FACTOR = 10.0
"""Case 1 is simulated with its torques clipped at this many times Case 2's peak |tau|."""

_UNITS = {"R": "m", "L1": "m", "L2": "m", "xO2": "m", "xO3": "m", "yO3": "m", "m1": "kg", "m2": "kg",
          "I1": "kg m²", "I2": "kg m²", "r1": "–", "r2": "–", "mp": "kg", "Ip": "kg m²", "rp": "–",
          "working": "sign"}
_MEANING = {
    "R": "platform length |C B₃|", "L1": "proximal links |O_i A_i|", "L2": "distal links |A_i B_i|",
    "xO2": "O₂ = (x_O2, 0)", "xO3": "O₃ = (x_O3, y_O3)", "yO3": "O₃ = (x_O3, y_O3)",
    "m1": "masses of links O_i A_i", "m2": "masses of links A_i B_i",
    "I1": "inertias of links O_i A_i about their centres of mass", "I2": "inertias of links A_i B_i about their centres of mass",
    "r1": "centre of mass O_i S_1i = r1 L1", "r2": "centre of mass A_i S_2i = r2 L2", "mp": "platform mass",
    "Ip": "platform inertia about C", "rp": "platform centre of mass C S_p = rp R",
    "working": "working modes of legs 1-3 (+1: A_i left of O_i→B_i)",
}


# ------------------------------------------------------------------------------------------------
# Computations used by the report (pure functions, testable on their own)
# ------------------------------------------------------------------------------------------------
def segment_coefficients(plan) -> tuple[np.ndarray, np.ndarray]:
    """The plan's phi law as the paper's s_k: coefficients of (t - t_k)^n, n = 0..7, shape (K, 8).

    phi(t) = phi_k + Delta_k s_k(t) on segment k (Eq. 9), so s_k's coefficients are the power
    coefficients of phi on that segment divided by the segment's angle Delta_k, with the constant
    term phi_k removed. Returns ``(coefficients, Delta)`` with Delta in rad, shape (K,).
    """
    c = np.array(plan.motion.phi.power_coefficients(), dtype=float)
    knots = plan.motion.phi.knots
    phi_knots = plan.motion.phi.evaluate(knots)[0]
    delta = np.diff(phi_knots)
    s = c / delta[:, None]
    s[:, 0] = (c[:, 0] - phi_knots[:-1]) / delta
    return s, delta


def _poly_value(coeffs, h, derivative: int = 0) -> float:
    """d^k/dt^k of sum_n c_n t^n at t = h."""
    out = 0.0
    for n, cn in enumerate(coeffs):
        if n < derivative:
            continue
        out += cn * math.perm(n, derivative) * h ** (n - derivative)
    return out


def implied_singular_angles(s2_rate: float, s3_rate: float, *, start_deg: float = 90.0,
                            turn_deg: float = 360.0) -> tuple[float, float]:
    """Singular angles implied by the printed s_2'(t_f1) and s_3'(t_f2) (deg).

    The paper's rule s_k'(t_fk) = 1 with phid continuous at the knots gives
    s_2'(t_f1) = Delta_1 / Delta_2 and s_3'(t_f2) = Delta_2 / Delta_3, with
    Delta_1 + Delta_2 + Delta_3 = 360 deg, so Delta_2 = 360 / (s_2' + 1 + 1 / s_3').
    """
    d2 = turn_deg / (s2_rate + 1.0 + 1.0 / s3_rate)
    phi1 = start_deg + s2_rate * d2
    return phi1, phi1 + d2


def _deg(a) -> np.ndarray:
    return np.degrees(np.asarray(a, dtype=float))


def _wrap360(a_deg):
    return np.mod(np.asarray(a_deg, dtype=float), 360.0)


def _json_ready(obj):
    """Recursively convert numpy scalars/arrays and non-finite floats (-> None) for strict JSON."""
    if isinstance(obj, dict):
        return {str(k): _json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_ready(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _json_ready(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer, int)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def _design_dict(design: Design) -> dict:
    return {f.name: getattr(design, f.name) for f in dataclasses.fields(design) if f.name != "source"}


# ------------------------------------------------------------------------------------------------
# The job
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ReproduceResult:
    """What :func:`reproduce` wrote.

    Attributes
    ----------
    output : Path
        The folder.
    summary : dict
        The content of ``summary.json``.
    files : tuple of str
        File names written into the folder.
    seconds : float
        Wall time of the run.
    """

    output: Path
    summary: dict
    files: tuple
    seconds: float


class _Run:
    """Mutable state of one run (private): inputs, intermediate results, files, timings."""

    def __init__(self, design: Design, folder: Path, *, simulation: bool, progress: bool, frames: int):
        self.design = design
        self.folder = folder
        self.simulation = simulation
        self.progress = progress
        self.frames = frames
        self.C = np.asarray(PAPER_START_POSE[:2], dtype=float)
        self.timings: dict[str, float] = {}
        self.files: list[str] = []
        self.plans: dict = {}
        self.sims: dict = {}
        self.sim_skipped: str | None = None
        self.sing = None
        self.fullrot = None
        self.animation = None
        self.summary: dict = {}

    def add(self, paths) -> None:
        for p in paths:
            name = Path(p).name
            if name not in self.files:
                self.files.append(name)


def _step_singularities(run: _Run) -> None:
    run.sing = orientation_singularities(run.design, run.C)
    run.fullrot = full_rotation(run.design, run.C)
    if not run.fullrot.possible:
        raise InputError(f"the platform cannot make a full turn at C = ({run.C[0]:g}, {run.C[1]:g}) m with this "
                         f"design: {run.fullrot.reason}")


def _step_case1(run: _Run) -> None:
    run.plans["case1"] = plan_paper(run.design, method=Method.POLYNOMIAL)


def _step_case2(run: _Run) -> None:
    run.plans["case2"] = plan_paper(run.design, method=Method.CROSSING)


def _step_optimal(run: _Run) -> None:
    run.plans["optimal"] = plan_paper(run.design, method=Method.OPTIMAL)


def _simulation_runs(run: _Run):
    """(name, description, plan, keyword arguments) of each MuJoCo run."""
    case2, case1, opt = run.plans["case2"], run.plans["case1"], run.plans["optimal"]
    limit = CASE1_LIMIT_FACTOR * float(np.max(case2.peak_tau))
    return [
        ("case2_feedforward", "Case 2, planned torques only (feedforward)", case2, {}),
        ("case2_feedback", f"Case 2, feedforward + PD on q (kp = {FEEDBACK[0]:g} N m/rad, kd = {FEEDBACK[1]:g} N m s/rad)",
         case2, {"feedback": FEEDBACK}),
        ("optimal_feedforward", "optimised plan, planned torques only (feedforward)", opt, {}),
        ("case1_clipped", f"Case 1, planned torques clipped at {CASE1_LIMIT_FACTOR:g} × Case 2's peak = {limit:.3g} N m "
         "(feedforward)", case1, {"torque_limit": limit}),
    ]


def _step_simulation(run: _Run) -> None:
    if not run.simulation:
        run.sim_skipped = "skipped on request (--no-simulation)"
        return
    try:
        from . import simulation as sim_module

        sim_module._mujoco()
    except ImportError as exc:
        run.sim_skipped = f"skipped: the MuJoCo simulation is not available ({exc})"
        return
    for name, text, plan, kwargs in _simulation_runs(run):
        d = plan.dynamics
        res = sim_module.simulate(run.design, plan.trajectory, d.tau, q_ref=d.q, qd_ref=d.qd, qdd_ref=d.qdd,
                                  progress=run.progress, **kwargs)
        run.sims[name] = (text, plan, res)


def _step_figures(run: _Run) -> None:
    from .figures import plots as plotting

    c1, c2, opt = run.plans["case1"], run.plans["case2"], run.plans["optimal"]
    figs = {
        "fig2a": plotting.torque_figure(c1, title="Fig. 2a – Case 1 (Eq. 8): τ₃ unbounded at each singular instant"),
        "fig2b": plotting.torque_figure(c2, title=f"Fig. 2b – Case 2 (Eq. 9): peak |τ₃| = {c2.peak_tau[2]:.3g} N m"),
        "fig3a": plotting.phi_figure(c2, reference=c1, title="Fig. 3a – platform angle φ(t), Case 2"),
        "fig3b": plotting.q13_figure(c2, reference=c1, title="Fig. 3b – actuator 3, q₁₃(t), Case 2"),
        "fig_optimal": plotting.torque_comparison_figure(
            [c2, opt], labels=["Case 2", "optimised"], title="Case 2 against the optimised crossing plan"),
    }
    for stem, fig in figs.items():
        run.add(plotting.save_figure(fig, run.folder, stem))


def _robot_poses(run: _Run):
    """(stem, title, pose) of the start and of each singular configuration."""
    out = [("robot_start", f"start: φ = {np.degrees(PAPER_START_POSE[2]):.2f}°",
            np.array([run.C[0], run.C[1], PAPER_START_POSE[2]]))]
    for k, (phi, q13) in enumerate(zip(run.sing.phi, run.sing.q13)):
        out.append((f"robot_singular_{k + 1}", f"singular {k + 1}: φ = {np.degrees(phi):.2f}°, q₁₃ = {np.degrees(q13):.2f}°",
                    np.array([run.C[0], run.C[1], phi])))
    return out


def _step_robots(run: _Run) -> None:
    from .figures import plots as plotting

    for stem, title, pose in _robot_poses(run):
        run.add(plotting.save_figure(plotting.robot_figure(run.design, pose, title=title), run.folder, stem))


def _step_animation(run: _Run) -> None:
    from .figures import animation

    run.animation = animation.animate(run.plans["case2"], run.folder, frames=run.frames, progress=run.progress)
    run.add([run.animation.gif] + ([run.animation.mp4] if run.animation.mp4 else []))


def _plan_summary(plan) -> dict:
    s = plan.summary()
    s["peak_tau_max"] = float(np.max(plan.peak_tau))
    s["knots"] = plan.motion.phi.knots.tolist()
    s["power_coefficients"] = plan.motion.phi.power_coefficients().tolist()
    if plan.method is not Method.POLYNOMIAL:
        coeffs, delta = segment_coefficients(plan)
        s["s_coefficients"] = coeffs.tolist()
        s["segment_angles_deg"] = _deg(delta).tolist()
    s["rms_tau"] = np.sqrt(np.mean(np.where(np.isfinite(plan.dynamics.tau), plan.dynamics.tau, np.nan) ** 2,
                                   axis=0, where=np.isfinite(plan.dynamics.tau))).tolist()
    return s


def _pole_strength(plan) -> list[dict]:
    """Case 1 near each singular instant: |tau_3| |t - t_s| on the nearest samples (constant for a simple pole)."""
    t, tau = plan.trajectory.time, plan.dynamics.tau[:, 2]
    out = []
    for ts in plan.singular_times:
        k0 = int(np.argmin(np.abs(t - ts)))
        rows = []
        for k in (k0 - 8, k0 - 4, k0 - 2, k0 - 1, k0 + 1, k0 + 2, k0 + 4, k0 + 8):
            if 0 <= k < len(t) and np.isfinite(tau[k]):
                rows.append({"t": float(t[k]), "dt": float(t[k] - ts), "tau3": float(tau[k]),
                             "product": float(abs(tau[k]) * abs(t[k] - ts))})
        out.append({"t_s": float(ts), "tau3_at_t_s": tau[k0], "samples": rows})
    return out


def _paper_comparison(run: _Run) -> dict:
    """The seed's printed values beside the model's, with the computation that shows each difference."""
    c1, c2 = run.plans["case1"], run.plans["case2"]
    p = reduced_parameters(run.design)
    model_phi = _deg(run.sing.phi)
    q13_wrapped = _wrap360(_deg(run.sing.q13))
    implied = implied_singular_angles(PAPER_S_COEFFICIENTS[1][1], PAPER_S_COEFFICIENTS[2][1],
                                      start_deg=PAPER_PHI_START_DEG, turn_deg=PAPER_PHI_END_DEG - PAPER_PHI_START_DEG)
    other_mode = orientation_singularities(run.design, run.C, working=(run.design.working[0], run.design.working[1],
                                                                        -run.design.working[2]))
    ours, delta = segment_coefficients(c2)
    printed = np.zeros((3, 8))
    for k, row in enumerate(PAPER_S_COEFFICIENTS):
        for n, v in row.items():
            printed[k, n] = v
    h = np.diff(PAPER_SEGMENT_TIMES)
    ends = []
    for k in range(3):
        ends.append({
            "segment": k + 1,
            "printed": [_poly_value(printed[k], h[k], d) for d in range(4)],
            "ours": [_poly_value(ours[k], float(np.diff(c2.motion.phi.knots)[k]), d) for d in range(4)]
            if len(ours) > k else None,
        })
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(printed != 0, (ours[:3] - printed) / np.abs(printed), np.nan) if len(ours) >= 3 else None
    # s_3: the printed degree-4..7 coefficients from the printed c1, c2 and the end conditions
    refit = None
    if len(ours) >= 3:
        low = [0.0, printed[2, 1], printed[2, 2], 0.0]
        A = np.array([[math.perm(n, d) * h[2] ** (n - d) for n in range(4, 8)] for d in range(4)])
        b = np.array([1.0, 0.0, 0.0, 0.0]) - np.array([_poly_value(low, h[2], d) for d in range(4)])
        refit = np.linalg.solve(A, b).tolist()
    pm = point_masses(run.design) if all(0 < r < 1 for r in run.design.r2) else None
    L1 = np.asarray(run.design.L1)
    K_printed = (pm[1] * np.asarray(run.design.r2) * (1 - np.asarray(run.design.r2)) * L1**2).tolist() if pm else None
    K_check = (pm[1] * np.asarray(run.design.r2) * (1 - np.asarray(run.design.r2)) * L1).tolist() if pm else None
    case1_far = c1.dynamics.tau[np.all(np.abs(c1.trajectory.time[:, None] - c1.singular_times[None]) > 0.02 * c1.spec.duration, axis=1)]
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
            "printed": printed.tolist(), "ours": ours.tolist(), "relative_difference": None if rel is None else rel.tolist(),
            "segment_angles_deg": _deg(delta).tolist(),
            "end_values": ends,
            "s3_high_order_from_printed_low_order": refit,
        },
        "tau12_claim": {
            "paper": "tau1 = tau2 = 0 when C is fixed",
            "case2_peak_tau": c2.peak_tau.tolist(),
            "case1_peak_tau_away_from_singularities": np.max(np.abs(case1_far), axis=0).tolist() if len(case1_far) else None,
            "I_r4": p.I_r4, "K3": float(p.K[2]), "I_r3": p.I_r3,
        },
        "eq6_typo": {"I_r3": p.I_r3, "I_r4": p.I_r4},
        "I_r2_units": {"ours_kg_m": p.K.tolist(), "printed_formula_kg_m2": K_printed,
                        "ours_from_point_masses": K_check},
        "case1_pole": _pole_strength(c1),
    }


def _simulation_summary(run: _Run) -> dict:
    if run.sim_skipped is not None:
        return {"ran": False, "skipped_reason": run.sim_skipped, "runs": {}, "verdict": run.sim_skipped}
    runs = {}
    for name, (text, plan, res) in run.sims.items():
        runs[name] = {
            "description": text, "plan": plan.method.value, "crossings_made": bool(res.crossings_made),
            "peak_phi_error": res.peak_phi_error, "peak_phi_error_deg": math.degrees(res.peak_phi_error),
            "peak_closure_error": res.peak_closure_error, "outcome": res.details.get("outcome"),
            "details": res.details,
        }
    ok2 = runs["case2_feedforward"]["crossings_made"]
    okopt = runs["optimal_feedforward"]["crossings_made"]
    bad1 = not runs["case1_clipped"]["crossings_made"]
    verdict = (
        f"Case 2 {'crosses both singularities and completes the turn' if ok2 else 'does NOT track'} in MuJoCo with its "
        f"planned torques alone (peak φ error {runs['case2_feedforward']['peak_phi_error_deg']:.3g}°, "
        f"{runs['case2_feedback']['peak_phi_error_deg']:.3g}° with PD feedback); the optimised plan "
        f"{'does too' if okopt else 'does NOT'} (peak φ error {runs['optimal_feedforward']['peak_phi_error_deg']:.3g}°); "
        f"Case 1 with clipped torques {'loses the motion' if bad1 else 'still tracks'}: {runs['case1_clipped']['outcome']}."
    )
    return {"ran": True, "skipped_reason": None, "runs": runs, "verdict": verdict,
            "all_as_expected": bool(ok2 and okopt and bad1)}


def _step_summary(run: _Run) -> None:
    c2, opt = run.plans["case2"], run.plans["optimal"]
    peak2, peako = float(np.max(c2.peak_tau)), float(np.max(opt.peak_tau))
    anim = run.animation
    run.summary = _json_ready({
        "generator": "decoupled-rrr reproduce",
        "version": __version__,
        "paper": PAPER_CITATION,
        "design": _design_dict(run.design),
        "design_source": run.design.source,
        "start_pose": {"x": float(run.C[0]), "y": float(run.C[1]), "phi_deg": float(np.degrees(PAPER_START_POSE[2]))},
        "singularities": {
            "C": run.C.tolist(), "phi": run.sing.phi.tolist(), "phi_deg": _deg(run.sing.phi).tolist(),
            "q13_deg": _deg(run.sing.q13).tolist(), "extended": run.sing.extended.tolist(),
            "t_s": run.sing.t_s.tolist(),
            "full_rotation": {"possible": run.fullrot.possible, "q13_range_deg": _deg(run.fullrot.q13_range).tolist(),
                              "margin": run.fullrot.margin},
        },
        "plans": {name: _plan_summary(plan) for name, plan in run.plans.items()},
        "optimised_vs_case2": {"peak_tau_case2": peak2, "peak_tau_optimal": peako,
                               "reduction": 1.0 - peako / peak2 if peak2 > 0 else None},
        "paper_comparison": _paper_comparison(run),
        "simulation": _simulation_summary(run),
        "animation": None if anim is None else {"gif": anim.gif.name, "mp4": anim.mp4.name if anim.mp4 else None,
                                                 "frames": len(anim.times), "fps": anim.fps, "size": list(anim.size)},
        "files": sorted(run.files + ["summary.json", "report.html"]),
        "timings": dict(run.timings),
        "environment": {"python": platform.python_version(), "platform": platform.platform()},
    })
    atomic_write_text(run.folder / "summary.json", json.dumps(run.summary, indent=2, allow_nan=False) + "\n")
    run.add([run.folder / "summary.json"])


def _step_report(run: _Run) -> None:
    atomic_write_text(run.folder / "report.html", render_html(run))
    run.add([run.folder / "report.html"])


STEPS = (
    ("singularities", "_step_singularities"),
    ("Case 1 plan", "_step_case1"),
    ("Case 2 plan", "_step_case2"),
    ("optimised plan", "_step_optimal"),
    ("MuJoCo simulation", "_step_simulation"),
    ("figures", "_step_figures"),
    ("robot drawings", "_step_robots"),
    ("animation", "_step_animation"),
    ("summary.json", "_step_summary"),
    ("report.html", "_step_report"),
)
"""The job's steps in order: (name shown in the progress bar, function of this module)."""


def _check_output(output: Path) -> None:
    """Refuse to replace a folder that is not a previous output of this command."""
    if output.exists() and not output.is_dir():
        raise InputError(f"output {output} exists and is not a folder")
    if output.is_dir() and any(output.iterdir()):
        try:
            old = json.loads((output / "summary.json").read_text())
            ok = isinstance(old, dict) and old.get("generator") == "decoupled-rrr reproduce"
        except (OSError, ValueError):
            ok = False
        if not ok:
            raise InputError(f"output folder {output} exists and is not a previous `reproduce` output; "
                             "refusing to replace it (choose a new or empty folder)")
    if output.resolve() in (Path.cwd().resolve(), Path.home().resolve(), Path("/")):
        raise InputError(f"refusing to use {output} itself as the output folder")


class _NoBar:
    """Stands in for tqdm when it is not installed."""

    def __init__(self, *args, **kwargs):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def set_postfix_str(self, *args, **kwargs):
        pass

    def update(self, *args, **kwargs):
        pass


def reproduce(design: Design = PAPER_DESIGN, *, output: str | os.PathLike, simulation: bool = True,
              progress: bool = False, frames: int = 72) -> ReproduceResult:
    """Run the paper's example end to end and write figures, animation, summary and report.

    Parameters
    ----------
    design : Design
        The robot (default: the paper's, Section 3.2). The motion is always the paper's: C fixed
        at (-0.1, 0.45) m, phi from 90 to 450 deg in 1.5 s.
    output : path
        Folder to write; replaced as a whole at the end of a successful run. A folder that exists,
        is not empty and is not a previous output of this function is refused.
    simulation : bool
        Run the MuJoCo simulation (skipped, and said so in the report, when MuJoCo is missing).
    progress : bool
        tqdm progress bars on stderr.
    frames : int
        Uniform frames of the animation.

    Raises
    ------
    InputError
        For a design whose platform cannot turn at C, or an output folder it may not replace.
    """
    output = Path(output)
    if int(frames) < 2:
        raise InputError(f"frames must be >= 2, got {frames}")
    _check_output(output)
    try:
        from tqdm import tqdm
    except ImportError:  # the progress bar is optional
        progress = False
        tqdm = _NoBar

    tic = _time.perf_counter()
    module = sys.modules[__name__]
    with atomic_dir(output) as tmp:
        run = _Run(design, Path(tmp), simulation=simulation, progress=progress, frames=int(frames))
        with tqdm(total=len(STEPS), disable=not progress, desc="reproduce", unit="step", file=sys.stderr,
                  bar_format="{desc}: {n_fmt}/{total_fmt} |{bar}| {elapsed} {postfix}") as bar:
            for name, func in STEPS:
                bar.set_postfix_str(name)
                t0 = _time.perf_counter()
                getattr(module, func)(run)
                run.timings[name] = round(_time.perf_counter() - t0, 3)
                bar.update()
        files = tuple(sorted(run.files))
        summary = run.summary
    return ReproduceResult(output=output, summary=summary, files=files, seconds=_time.perf_counter() - tic)


# ------------------------------------------------------------------------------------------------
# HTML
# ------------------------------------------------------------------------------------------------
_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;max-width:1100px;margin:0 auto;padding:1.5em;
color:#1d1d1f;line-height:1.45;background:#fff}
h1{font-size:1.6em;margin-bottom:.2em}h2{border-bottom:2px solid #e5e5e5;padding-bottom:.2em;margin-top:2em}
h3{margin-top:1.4em}
table{border-collapse:collapse;margin:.8em 0;font-size:.92em}th,td{border:1px solid #ddd;padding:.3em .6em;
text-align:left;vertical-align:top}th{background:#f4f6f8}td.num{text-align:right;font-variant-numeric:tabular-nums;
white-space:nowrap}
figure{margin:1em 0}figure img{max-width:100%;height:auto;border:1px solid #eee}figcaption{font-size:.9em;color:#555}
.grid{display:flex;flex-wrap:wrap;gap:1em}.grid figure{flex:1 1 300px;margin:0}
.verdict{padding:.8em 1em;border-radius:6px;margin:1em 0}.ok{background:#e8f5e9;border:1px solid #a5d6a7}
.bad{background:#ffebee;border:1px solid #ef9a9a}.note{background:#fff8e1;border:1px solid #ffe082}
.muted{color:#666;font-size:.9em}code{background:#f4f4f4;padding:0 .25em;border-radius:3px}
.diff{color:#b71c1c}.same{color:#1b5e20}
"""


def _e(x) -> str:
    return html.escape(str(x), quote=True)


def _fmt(x, digits: int = 4) -> str:
    if x is None:
        return "–"
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    x = float(x)
    if not math.isfinite(x):
        return "∞" if x > 0 else ("−∞" if x < 0 else "NaN")
    return f"{x:.{digits}g}"


def _table(headers, rows, *, numeric=()) -> str:
    """An HTML table; cells are escaped unless given as ('html', text)."""
    def cell(v, j):
        cls = ' class="num"' if j in numeric else ""
        if isinstance(v, tuple) and len(v) == 2 and v[0] == "html":
            return f"<td{cls}>{v[1]}</td>"
        return f"<td{cls}>{_e(v)}</td>"

    head = "".join(f"<th>{_e(h)}</th>" for h in headers)
    body = "".join("<tr>" + "".join(cell(v, j) for j, v in enumerate(r)) + "</tr>" for r in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _data_uri(path: Path) -> str:
    mime = {".png": "image/png", ".gif": "image/gif", ".mp4": "video/mp4", ".svg": "image/svg+xml"}[path.suffix]
    return f"data:{mime};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def _img(run: _Run, stem: str, alt: str, caption: str, *, ext: str = "png") -> str:
    uri = _data_uri(run.folder / f"{stem}.{ext}")
    return (f'<figure><img src="{uri}" alt="{_e(alt)}" id="img-{_e(stem)}">'
            f"<figcaption>{caption}</figcaption></figure>")


def _section_design(run: _Run) -> str:
    rows = []
    for name, value in _design_dict(run.design).items():
        v = ", ".join(_fmt(x, 6) if not isinstance(x, int) or isinstance(x, bool) else f"{x:+d}" for x in value) \
            if isinstance(value, tuple) else _fmt(value, 6)
        rows.append((name, v, _UNITS.get(name, ""), _MEANING.get(name, "")))
    src = run.design.source or "built-in: the paper's Section 3.2 (parameters from Chablat et al., ARK 2012)"
    p = reduced_parameters(run.design)
    red = [("I_r1i = J_i (inertia seen by actuator i)", ", ".join(_fmt(v) for v in p.J), "kg m²"),
           ("I_r2i = K_i (coupling of q̇_1i with v_C)", ", ".join(_fmt(v) for v in p.K), "kg m"),
           ("m_rp", _fmt(p.m_rp), "kg"), ("I_rp", _fmt(p.I_rp), "kg m²"), ("I_r3", _fmt(p.I_r3), "kg m²"),
           ("I_r4", _fmt(p.I_r4), "kg m")]
    return (f"<h2 id='design'>1. The design</h2><p>Source: {_e(src)}. Motion: C fixed at "
            f"({_fmt(run.C[0])}, {_fmt(run.C[1])}) m, φ from 90° to 450° in 1.5 s (Section 3.2).</p>"
            + _table(["field", "value", "unit", "meaning"], rows)
            + "<h3>Reduced dynamic parameters of Eq. (2), computed</h3>"
            + _table(["parameter", "value", "unit"], red, numeric=(1,)))


def _section_singularities(run: _Run) -> str:
    s = run.sing
    plans = run.plans
    rows = []
    for k in range(len(s.phi)):
        times = []
        for key, label in (("case1", "Case 1"), ("case2", "Case 2"), ("optimal", "optimised")):
            ts = plans[key].singular_times
            times.append(_fmt(ts[k], 4) if k < len(ts) else "–")
        rows.append((f"φ_s{k + 1}", _fmt(np.degrees(s.phi[k]), 6), _fmt(np.degrees(s.q13[k]), 6),
                     "C between A₃ and B₃" if s.extended[k] else "B₃ between C and A₃", *times))
    fr = run.fullrot
    figs = "".join(_img(run, stem, title, _e(title)) for stem, title, _ in _robot_poses(run))
    return (
        "<h2 id='singularities'>2. Singularities</h2>"
        f"<p>At C = ({_fmt(run.C[0])}, {_fmt(run.C[1])}) m the platform can turn fully "
        f"({'yes' if fr.possible else 'no'}; leg 3's annulus margin {_fmt(fr.margin)} m) and q₁₃ sweeps "
        f"[{_fmt(np.degrees(fr.q13_range[0]), 5)}°, {_fmt(np.degrees(fr.q13_range[1]), 5)}°]. The orientation "
        "singularities (Type 2, C, B₃ and A₃ aligned, t_s = [0, 0, 1]) are the four-bar's two dead points:</p>"
        + _table(["", "φ (deg)", "q₁₃ (deg)", "alignment", "t in Case 1 (s)", "t in Case 2 (s)", "t optimised (s)"],
                 rows, numeric=(1, 2, 4, 5, 6))
        + f"<div class='grid'>{figs}</div>"
    )


def _section_paper(run: _Run) -> str:
    pc = run.summary["paper_comparison"]
    sa = pc["singular_angles"]
    intro = "" if pc["paper_design"] else (
        "<p class='verdict note'>This design differs from the paper's: the printed values below refer to the "
        "paper's robot, so differences are expected.</p>")
    rows = []
    for k in range(2):
        rows.append((f"φ_s{k + 1} (deg)", _fmt(PAPER_SINGULAR_DEG[k], 4),
                     _fmt(sa["model_phi_deg"][k], 6) if k < len(sa["model_phi_deg"]) else "–",
                     _fmt(sa["model_q13_deg_0_360"][k], 6) if k < len(sa["model_q13_deg_0_360"]) else "–",
                     _fmt(sa["implied_by_printed_coefficients_deg"][k], 6)))
    other = ", ".join(_fmt(v, 5) + "°" for v in sa["other_leg3_mode_phi_deg"])
    sing = (
        "<h3>Singular angles</h3>"
        + _table(["quantity", "paper (Section 3.2)", "model φ", "model q₁₃ mod 360°",
                  "implied by the printed s₂′(t_f1), s₃′(t_f2)"], rows, numeric=(1, 2, 3, 4))
        + "<p>The printed φ_s1 ≈ 269° and φ_s2 ≈ 328° are not platform angles of this robot: the model puts the "
          f"singularities at φ = {_fmt(sa['model_phi_deg'][0], 5)}° and {_fmt(sa['model_phi_deg'][1], 5)}° (leg 3's "
          f"other working mode would give {other}). They are, to the printed precision, the values of <b>q₁₃</b> at "
          "the two singular configurations (third column): the paper seems to have printed the actuator angle. "
          "The paper's own polynomials agree with the model: with its rule s_k′(t_fk) = 1 and φ̇ continuous, the "
          "printed s₂′(t_f1) = 0.1690 and s₃′(t_f2) = 2.4400 are Δ₁/Δ₂ and Δ₂/Δ₃, which with Δ₁ + Δ₂ + Δ₃ = 360° "
          "give the singular angles of the last column – the model's, not 269° and 328°.</p>"
    )
    co = pc["coefficients"]
    printed, ours, rel = co["printed"], co["ours"], co["relative_difference"]
    crow = []
    for k in range(min(3, len(ours))):
        for n in range(8):
            if printed[k][n] == 0 and abs(ours[k][n]) < 1e-9:
                continue
            r = rel[k][n] if rel is not None else None
            crow.append((f"s{k + 1}", f"(t − t_{k})^{n}" if k else f"t^{n}", _fmt(printed[k][n], 8),
                         _fmt(ours[k][n], 8), "–" if r is None else f"{100 * r:+.3f} %"))
    ends = co["end_values"]
    erow = []
    for e in ends:
        if e["ours"] is None:
            continue
        for d, name in enumerate(["s(t_end)", "s′(t_end) (1/s)", "s″(t_end) (1/s²)", "s‴(t_end) (1/s³)"]):
            erow.append((f"s{e['segment']}", name, _fmt(e["printed"][d], 6),
                         _fmt(e["ours"][d], 6)))
    refit = co["s3_high_order_from_printed_low_order"]
    refit_txt = "" if refit is None else (
        "<p>Where the higher coefficients differ they follow from the knot data: solving s₃(t_f3) = 1, s₃′ = s₃″ = s₃‴ = 0 "
        "for the degree-4…7 coefficients, given the <i>printed</i> degree-1 and -2 coefficients of s₃, gives "
        + ", ".join(_fmt(v, 7) for v in refit)
        + " – the printed values to their last digits. So the paper's s₃ is consistent with itself, and its small "
          "difference from ours comes entirely from the acceleration at the second crossing (the degree-2 "
          f"coefficient, printed {_fmt(printed[2][2], 5)}, ours {_fmt(ours[2][2], 5)}), i.e. "
          "from the crossing condition (Eq. 6) evaluated with the paper's rounded numbers or in ADAMS.</p>")
    coef = (
        "<h3>Polynomial coefficients of Eq. (9)</h3>"
        "<p>Ours are the planner's power coefficients of φ on each segment divided by the segment's angle Δ_k "
        f"({', '.join(_fmt(v, 6) + '°' for v in co['segment_angles_deg'])}). The printed “0.1690t” of s₂ is "
        "0.1690 (t − t_f1), and the paper's s₁(t_f1) = 0.0318 in the (garbled) list of conditions is not a value of its "
        "own s₁, which ends at 1 (table below).</p>"
        + _table(["polynomial", "term", "paper (after Eq. 9)", "model", "difference"], crow, numeric=(2, 3, 4))
        + _table(["polynomial", "end value", "printed polynomial", "model"], erow, numeric=(2, 3))
        + refit_txt
    )
    tc = pc["tau12_claim"]
    far = tc["case1_peak_tau_away_from_singularities"]
    claim = (
        "<h3>“If the platform position is not changed, the torques of actuators 1 and 2 are cancelled”</h3>"
        + _table(["", "paper", "model, Case 2", "model, Case 1 (|t − t_s| > 2 % of T)"],
                 [("peak |τ₁| (N m)", "0", _fmt(tc["case2_peak_tau"][0]), _fmt(far[0]) if far else "–"),
                  ("peak |τ₂| (N m)", "0", _fmt(tc["case2_peak_tau"][1]), _fmt(far[1]) if far else "–"),
                  ("peak |τ₃| (N m)", "(Fig. 2)", _fmt(tc["case2_peak_tau"][2]), _fmt(far[2]) if far else "–")],
                 numeric=(1, 2, 3))
        + "<p>With C fixed, q̇₁₁ = q̇₁₂ = 0 and the legs 1 and 2 do no work, but they must still hold C: the platform's "
          f"centre of mass and link 23's point mass at B₃ turn about C (I_r4 = {_fmt(tc['I_r4'])} kg m couples φ̇ with v_C "
          f"in Eq. 2) and leg 3 pushes on the platform along A₃B₃ (K₃ = I_r23 = {_fmt(tc['K3'])} kg m). The first two "
          "rows of A<sup>T</sup>λ = w_p are not zero, so λ₁, λ₂ and τ₁ = −B₁₁λ₁, τ₂ = −B₂₂λ₂ are not zero either. "
          "The claim would hold only for a platform and leg 3 whose masses stay at C. In Case 2 the peaks of |τ₁| and "
          f"|τ₂| are {_fmt(tc['case2_peak_tau'][0] / tc['case2_peak_tau'][2], 3)} and "
          f"{_fmt(tc['case2_peak_tau'][1] / tc['case2_peak_tau'][2], 3)} times that of |τ₃| (Fig. 2b).</p>"
    )
    typo = pc["eq6_typo"]
    units = pc["I_r2_units"]
    unit_txt = ""
    if units["printed_formula_kg_m2"] is not None:
        unit_txt = (f" Numerically, ours K_i = {', '.join(_fmt(v) for v in units['ours_kg_m'])} kg m "
                    f"(= m_2i2 r_2i (1 − r_2i) L_1i from Eq. 1's point masses: "
                    f"{', '.join(_fmt(v) for v in units['ours_from_point_masses'])}), against "
                    f"{', '.join(_fmt(v) for v in units['printed_formula_kg_m2'])} kg m² with the printed L_1i².")
    other = (
        "<h3>Other differences</h3><ul>"
        f"<li><b>Eq. (6), I_r3 for I_r4.</b> The last term of Eq. (6) is printed I_r3 (ÿ cos φ − ẍ sin φ); "
        "differentiating Eq. (2)'s term 2 I_r4 φ̇ (−ẋ sin φ + ẏ cos φ) gives I_r4 there. Here I_r3 = "
        f"{_fmt(typo['I_r3'])} kg m² and I_r4 = {_fmt(typo['I_r4'])} kg m (not even the same unit). With C fixed "
        "ẍ = ÿ = 0 and the term vanishes, so the paper's example is unaffected; our crossing condition uses I_r4 "
        "(it matters as soon as C moves). The printed “I_rp φ” is I_rp φ̈ (the extraction lost the dots).</li>"
        "<li><b>Units of I_r2i.</b> The paper prints I_r2i = m_2i2 r_2i (1 − r_2i) L_1i², in kg m²; in Eq. (2) it "
        "multiplies q̇_1i (1/s) times a velocity (m/s) to give an energy (kg m²/s²), so it must be in kg m: "
        f"the factor is L_1i, as in our model.{unit_txt}</li>"
        "<li><b>ADAMS → MuJoCo.</b> The paper validated its plans in ADAMS; we validate in MuJoCo (section 6).</li>"
        "<li><b>Garbled conditions.</b> The list of boundary conditions after Eq. (9) is scrambled in the source; "
        "we use continuity of position, velocity, acceleration and jerk at the knots, rest at both ends, "
        "s_k′(t_fk) = 1 and the crossing condition (Eq. 5–6) at each singular instant.</li></ul>"
    )
    pole = pc["case1_pole"]
    prow = []
    for p in pole:
        for s in p["samples"]:
            prow.append((_fmt(p["t_s"], 6), f"{1e3 * s['dt']:+.3g}", _fmt(s["tau3"]), _fmt(s["product"], 4)))
    pole_txt = (
        "<h3>Case 1: “the input torque tends to infinity at each singularity”</h3>"
        "<p>Confirmed: at each singular instant of Case 1 the crossing condition fails and the model's τ₃ is "
        "infinite; next to it |τ₃| · |t − t_s| is nearly constant, a simple pole:</p>"
        + _table(["t_s (s)", "t − t_s (ms)", "τ₃ (N m)", "|τ₃| |t − t_s| (N m s)"], prow, numeric=(0, 1, 2, 3))
    )
    return ("<h2 id='paper'>3. The paper's printed values beside ours</h2>" + intro + sing + coef + claim + pole_txt
            + other)


def _section_figures(run: _Run) -> str:
    c1, c2 = run.plans["case1"], run.plans["case2"]
    ts1 = ", ".join(_fmt(t, 4) for t in c1.singular_times)
    return (
        "<h2 id='figures'>4. The paper's figures, reproduced</h2>"
        + _img(run, "fig2a", "Fig. 2a torques of Case 1",
               f"Fig. 2a – Case 1 (Eq. 8), torques; singular instants t = {ts1} s (dashed). τ₃ (and with it τ₁, τ₂) "
               "is unbounded there; the axes are clipped.")
        + _img(run, "fig2b", "Fig. 2b torques of Case 2",
               f"Fig. 2b – Case 2 (Eq. 9): the torques stay finite through both singularities; peak |τ| = "
               f"{', '.join(_fmt(v) for v in c2.peak_tau)} N m; crossing-condition residual "
               f"{_fmt(c2.max_condition_residual, 2)} N m. τ is continuous with a kink at each crossing (φ's 4th derivative "
               "jumps at the knots of the piecewise septic law).")
        + "<div class='grid'>"
        + _img(run, "fig3a", "Fig. 3a phi(t)", "Fig. 3a – φ(t) of Case 2 (solid) and Case 1 (dotted).")
        + _img(run, "fig3b", "Fig. 3b q13(t)", "Fig. 3b – q₁₃(t): actuator 3 oscillates while the platform turns once; "
               "its extremes are the singular instants.")
        + "</div>"
    )


def _section_animation(run: _Run) -> str:
    a = run.animation
    mp4 = f" An MP4 of the same frames is in the output folder (<code>{_e(a.mp4.name)}</code>)." if a.mp4 else \
        " (No MP4: ffmpeg was not found.)"
    uri = _data_uri(a.gif)
    return (
        "<h2 id='animation'>5. Case 2 in motion</h2>"
        f"<figure><img src=\"{uri}\" alt=\"animation of the Case 2 motion\" id=\"img-animation\">"
        f"<figcaption>{len(a.times)} frames, played {_fmt(len(a.times) / (a.fps * run.plans['case2'].spec.duration), 2)}× slower than the motion; the robot (left) with "
        f"the actuator torques (right), the singular instants dashed.{mp4}</figcaption></figure>"
    )


def _section_optimal(run: _Run) -> str:
    c2, opt = run.plans["case2"], run.plans["optimal"]
    o = opt.optimiser
    s = run.summary["optimised_vs_case2"]
    rows = [(f"peak |τ{i + 1}| (N m)", _fmt(c2.peak_tau[i]), _fmt(opt.peak_tau[i])) for i in range(3)]
    rows.append(("peak |τ| over all actuators (N m)", _fmt(s["peak_tau_case2"]), _fmt(s["peak_tau_optimal"])))
    rows.append(("crossing instants (s)", ", ".join(_fmt(t, 4) for t in c2.singular_times),
                 ", ".join(_fmt(t, 4) for t in opt.singular_times)))
    rates = o.get("crossing_rates")
    rows.append(("crossing velocity rates (1/s)", ", ".join(_fmt(c2.spec.crossing_rate, 4) for _ in c2.singular_times),
                 ", ".join(_fmt(r, 4) for r in rates) if rates else "–"))
    rows.append(("planning time (s)", _fmt(c2.planning_seconds, 3), _fmt(opt.planning_seconds, 3)))
    extra = ", ".join(f"{k} = {_fmt(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else _e(v)}"
                      for k, v in o.items() if k not in ("crossing_rates", "crossing_times") and not isinstance(v, (list, dict)))
    red = s["reduction"]
    return (
        "<h2 id='optimal'>7. The optimised crossing plan</h2>"
        "<p>Same motion and crossing condition as Case 2, with the crossing instants and velocities chosen by the "
        f"optimiser to minimise the peak actuator torque. Peak |τ| falls by <b>{_fmt(100 * red, 3)} %</b>.</p>"
        + _table(["", "Case 2 (paper's rule)", "optimised"], rows, numeric=(1, 2))
        + f"<p class='muted'>Optimiser: {_e(extra)}.</p>"
        + _img(run, "fig_optimal", "torques of Case 2 and of the optimised plan",
               "Torques of Case 2 (grey) and of the optimised plan (orange); dotted: their singular instants.")
    )


def _section_simulation(run: _Run) -> str:
    sim = run.summary["simulation"]
    if not sim["ran"]:
        return ("<h2 id='simulation'>6. Simulation in MuJoCo</h2>"
                f"<p class='verdict note' id='simulation-verdict'>Simulation {_e(sim['skipped_reason'])}.</p>")
    rows = []
    for name, r in sim["runs"].items():
        rows.append((r["description"], "yes" if r["crossings_made"] else "no", _fmt(r["peak_phi_error_deg"]),
                     _fmt(r["peak_closure_error"], 3), r["outcome"]))
    d = next(iter(sim["runs"].values()))["details"]
    cls = "ok" if sim.get("all_as_expected") else "bad"
    return (
        "<h2 id='simulation'>6. Simulation in MuJoCo</h2>"
        f"<p>The planned torques drive a MuJoCo model of the robot (7 hinges, loops closed by equality constraints; "
        f"{_e(d.get('integrator'))}, time step {_fmt(d.get('timestep'))} s), started assembled at the plan's first state.</p>"
        f"<p class='verdict {cls}' id='simulation-verdict'>{_e(sim['verdict'])}</p>"
        + _table(["run", "crossings made", "peak φ error (deg)", "peak loop-closure error (m)", "outcome"], rows,
                 numeric=(2, 3))
    )


def render_html(run: _Run) -> str:
    """The self-contained report (a string): every image a data: URI, inline CSS, no external reference."""
    c1, c2 = run.plans["case1"], run.plans["case2"]
    sim = run.summary["simulation"]
    head_verdict = (
        f"Case 1 (Eq. 8): τ unbounded at t = {', '.join(_fmt(t, 4) for t in c1.singular_times)} s. "
        f"Case 2 (Eq. 9): both singularities crossed with finite torques (peak |τ₃| = {_fmt(c2.peak_tau[2])} N m). "
        f"Optimised: peak |τ| {_fmt(run.summary['optimised_vs_case2']['peak_tau_optimal'])} N m against "
        f"{_fmt(run.summary['optimised_vs_case2']['peak_tau_case2'])} N m. "
        + (sim["verdict"] if sim["ran"] else f"MuJoCo simulation {sim['skipped_reason']}.")
    )
    timings = _table(["step", "seconds"], [(k, _fmt(v, 3)) for k, v in run.timings.items()], numeric=(1,))
    files = ", ".join(f"<code>{_e(f)}</code>" for f in run.summary["files"])
    when = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    body = (
        "<h1>3-RRR decoupled robot: the paper reproduced</h1>"
        f"<p class='muted'>{_e(PAPER_CITATION)}.<br>Generated by <code>decoupled-rrr reproduce</code> "
        f"{_e(__version__)} on {_e(when)}; Python {_e(platform.python_version())}.</p>"
        f"<div class='verdict ok' id='verdict'>{_e(head_verdict)}</div>"
        "<p>Contents: <a href='#design'>design</a> · <a href='#singularities'>singularities</a> · "
        "<a href='#paper'>paper vs model</a> · <a href='#figures'>figures</a> · <a href='#animation'>animation</a> · "
        "<a href='#simulation'>simulation</a> · <a href='#optimal'>optimised plan</a> · <a href='#run'>run</a></p>"
        + _section_design(run) + _section_singularities(run) + _section_paper(run) + _section_figures(run)
        + _section_animation(run) + _section_simulation(run) + _section_optimal(run)
        + f"<h2 id='run'>8. This run</h2><p>Files: {files}.</p>" + timings
    )
    csp = ("default-src 'none'; img-src data:; media-src data:; style-src 'unsafe-inline'; "
           "base-uri 'none'; form-action 'none'")
    return (
        "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
        f"<meta http-equiv='Content-Security-Policy' content=\"{csp}\">"
        "<meta name='viewport' content='width=device-width, initial-scale=1'>"
        "<link rel='icon' href='data:,'>"
        "<title>3-RRR decoupled robot: the paper reproduced</title>"
        f"<style>{_CSS}</style></head><body>{body}</body></html>\n"
    )


# ------------------------------------------------------------------------------------------------
# Command line
# ------------------------------------------------------------------------------------------------
def add_parser(sub) -> None:
    p = sub.add_parser(
        "reproduce", help="run the paper's example end to end: figures, animation, summary.json, report.html",
        description="Reproduce the paper's Section 3.2 on the built-in design (or --design): singularities, "
        "Case 1, Case 2 and the optimised plan, the MuJoCo simulation, figures, an animation and a self-contained "
        "report.html, written atomically into --output.",
    )
    p.add_argument("--design", metavar="FILE", help="design TOML (default: the paper's robot)")
    p.add_argument("--output", metavar="DIR", required=True, help="output folder (replaced as a whole)")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no final message")
    p.add_argument("--no-simulation", action="store_true", help="skip the MuJoCo simulation (the report says so)")
    p.add_argument("--frames", type=int, default=72, metavar="N", help="frames of the animation (default 72)")
    p.set_defaults(func=run)


def run(args) -> int:
    design = load_design(args.design) if args.design else PAPER_DESIGN
    result = reproduce(design, output=args.output, simulation=not args.no_simulation, progress=not args.quiet,
                       frames=args.frames)
    if not args.quiet:
        sim = result.summary["simulation"]
        print(f"wrote {len(result.files)} files into {result.output} in {result.seconds:.1f} s: "
              f"open {result.output / 'report.html'}")
        print("simulation: " + (sim["verdict"] if sim["ran"] else sim["skipped_reason"]))
    return 0
