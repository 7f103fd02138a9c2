"""The main job: ``decoupled-rrr reproduce`` runs the paper's example end to end and reports it.

:func:`reproduce` computes, on the built-in design (or a design file):

1. the orientation singularities at the paper's C = (-0.1, 0.45) m;
2. Case 1 (Eq. 8), Case 2 (Eq. 9) and the optimised crossing plan, with their torques; and,
   beyond the paper, the five-bar crossing of ``examples/fivebar_crossing.toml`` (:data:`FIVEBAR_SPEC`:
   C along a segment across the five-bar's singularity while phi turns once), with its crossings
   and torques and the workspace of C it opens (``fig_workspace``, :mod:`decoupled_rrr.figures.workspace`);
3. the MuJoCo simulation of those plans (when :mod:`decoupled_rrr.simulation` and ``mujoco`` are
   available): Case 2 with feedforward only and with PD feedback, the optimised plan, and Case 1
   with its torques clipped at ten times Case 2's peak;
4. "will it cross on a real robot?": Case 2 and the optimised plan under digital control on a
   few perturbed robots (``robustness_seeds``, run in worker processes while the figures are
   drawn; :mod:`.real_robot`);

and writes into the output folder: ``fig2a``, ``fig2b``, ``fig3a``, ``fig3b`` and ``fig_optimal``,
the simulated runs against their plans (``sim_phi``, ``sim_errors``), the robot at its start and
at each singular configuration (``robot_start``, ``robot_singular_1``, ...), each as PNG (2x) and
SVG; ``animation.gif`` (and ``animation.mp4`` where ffmpeg exists) for slides; ``summary.json``
and a self-contained ``report.html``: the figures inline as SVG, the interactive player
(:mod:`.player`: the plans' samples as data and a small inlined script), inline CSS, no external
reference: it opens offline and makes no network request.

The paper's printed values appear in the report beside the model's, each with its source in the
paper; every number of ours is computed at run time. The whole folder is built in a temporary
folder beside the target and moved into place at the end (:func:`decoupled_rrr.io.atomic.atomic_dir`):
a run that fails or is interrupted leaves the previous folder, or none, never a half-written one.
The steps fill the run's state, :class:`~decoupled_rrr.report.state.Run`; :func:`reproduce` returns
a :class:`~decoupled_rrr.report.state.ReproduceResult`.
"""

from __future__ import annotations

import os
import sys
import time as _time
from pathlib import Path

import numpy as np

from .. import checks
from ..design import PAPER_DESIGN, Design
from ..errors import InputError
from ..figures import animation
from ..figures.svg import inline_svg
from ..figures.workspace import workspace_figure
from ..formats.folders import FolderKind, claim_folder, write_summary
from ..io.atomic import atomic_dir, atomic_write_text
from ..io.json_io import json_ready
from ..io.json_keys import JSON_KEYS
from ..lazy import require
from ..planning import CPath, Method, MotionSpec, plan_motion, plan_paper
from ..planning.summary import SUMMARY_KEYS as PLAN_KEYS
from ..singularities import full_rotation, orientation_singularities
from . import summary as _summary
from .real_robot import ENVELOPE_CONTROLLER, ENVELOPE_PLAN, RealRobotRuns
from .state import ReproduceResult, Run

__all__ = [
    "reproduce",
    "STEPS",
    "FEEDBACK",
    "CASE1_LIMIT_FACTOR",
    "ROBUSTNESS_SEEDS",
    "FIVEBAR_SPEC",
    "fivebar_summary",
    "EXTRAS",
]

EXTRAS = ("matplotlib.figure", "matplotlib.backends.backend_agg", "PIL.Image", "jinja2")
"""The optional modules the job needs: imported before any step (:func:`decoupled_rrr.lazy.require`)."""

FIVEBAR_SPEC = MotionSpec(
    path=CPath(kind="polyline", points=[(0.05, 0.25), (0.05, 0.12)], duration=2.0),
    turns=1.0,
    duration=2.0,
    method=Method.CROSSING,
    samples=2001,
)
"""The motion of ``examples/fivebar_crossing.toml`` (a test checks they agree): C from (0.05, 0.25) to
(0.05, 0.12) m in 2 s across the five-bar's singularity, phi turning once from 90 deg."""

FEEDBACK = (50.0, 4.0)
"""PD gains (N m/rad, N m s/rad) of the feedback run: kd ~ 2 sqrt(kp J) for the actuators' own
inertia J = I_r1i = 0.072 kg m^2 of the paper's design (critically damped, ~26 rad/s)."""

CASE1_LIMIT_FACTOR = 10.0
"""Case 1 is simulated with its torques clipped at this many times Case 2's peak |tau|."""

ROBUSTNESS_SEEDS = 4
"""Perturbed robots per plan and controller in the report's "real robot" section (default): 4 x 2
plans x 3 controllers = 24 closed-loop runs, ~8 s of CPU beside the figures; 8 seeds took the whole
``reproduce`` over its 20 s budget on the 2-core machine (18-31 s against 12-13 s)."""


# ------------------------------------------------------------------------------------------------
# The steps, in the order of STEPS
# ------------------------------------------------------------------------------------------------
def _step_singularities(run: Run) -> None:
    run.sing = orientation_singularities(run.design, run.C)
    run.fullrot = full_rotation(run.design, run.C)
    if not run.fullrot.possible:
        raise InputError(
            f"the platform cannot make a full turn at C = ({run.C[0]:g}, {run.C[1]:g}) m with this "
            f"design: {run.fullrot.reason}"
        )


def _step_case1(run: Run) -> None:
    run.plans["case1"] = plan_paper(run.design, method=Method.POLYNOMIAL)


def _step_case2(run: Run) -> None:
    run.plans["case2"] = plan_paper(run.design, method=Method.CROSSING)


def _step_optimal(run: Run) -> None:
    run.plans["optimal"] = plan_paper(run.design, method=Method.OPTIMAL)


def _step_fivebar(run: Run) -> None:
    try:
        run.fivebar = plan_motion(run.design, FIVEBAR_SPEC)
    except InputError as exc:  # another design may not reach the segment, or meet another singularity on it
        run.fivebar_skipped = f"not planned on this design: {exc}"


def fivebar_summary(plan, workspace=None, skipped: str | None = None) -> dict:
    """The ``"fivebar_crossing"`` entry of summary.json: the plan's crossings (``Plan.crossings``:
    kind, time, pose, t_s, speed, residual, modes before/after), its peak |tau| (N m) and residual,
    and, with ``workspace`` (:class:`decoupled_rrr.figures.workspace.Workspace`), the areas of C
    (m^2) with full rotation reached without crossing and added by crossing."""
    if plan is None:
        return {"ran": False, "skipped_reason": skipped}
    out = {
        "ran": True,
        "skipped_reason": None,
        "path": [list(p) for p in FIVEBAR_SPEC.path.points],
        "duration": plan.spec.duration,
        "turns": plan.spec.turns,
        "method": plan.method.value,
        "crossings": [c.summary() for c in plan.crossings],
        "peak_tau": plan.peak_tau.tolist(),
        "max_condition_residual": plan.max_condition_residual,
        "unbounded": bool(plan.unbounded),
    }
    if workspace is not None:
        w = workspace
        cell = float((w.x[1] - w.x[0]) * (w.y[1] - w.y[0]))
        out["workspace"] = {
            "start": w.start.tolist(),
            "cell": cell,
            "area_full_today": float((w.full_rotation & w.today).sum() * cell),
            "area_gained_by_crossing": float((w.full_rotation & w.by_crossing & ~w.today).sum() * cell),
            "area_reached_by_crossing": float((w.by_crossing & ~w.today).sum() * cell),
        }
    return out


def _simulation_probe(run: Run) -> str | None:
    """Why the MuJoCo runs cannot happen (a sentence), or None when they can."""
    if not run.simulation:
        return "skipped on request (--no-simulation)"
    try:
        from .. import simulation as sim_module

        sim_module.import_mujoco()
    except ImportError as exc:
        return f"skipped: the MuJoCo simulation is not available ({exc})"
    return None


def _step_robustness_start(run: Run) -> None:
    why = _simulation_probe(run)
    if why is None and run.robustness_seeds == 0:
        why = "skipped on request (--robustness-seeds 0)"
    run.real_robot = RealRobotRuns(run.design, run.plans, run.robustness_seeds, skipped=why)
    run.real_robot.start()


def _simulation_runs(run: Run):
    """(name, description, plan, keyword arguments) of each MuJoCo run."""
    case2, case1, opt = run.plans["case2"], run.plans["case1"], run.plans["optimal"]
    limit = CASE1_LIMIT_FACTOR * float(np.max(case2.peak_tau))
    return [
        ("case2_feedforward", "Case 2, planned torques only (feedforward)", case2, {}),
        (
            "case2_feedback",
            f"Case 2, feedforward + PD on q (kp = {FEEDBACK[0]:g} N m/rad, kd = {FEEDBACK[1]:g} N m s/rad)",
            case2,
            {"feedback": FEEDBACK},
        ),
        ("optimal_feedforward", "optimised plan, planned torques only (feedforward)", opt, {}),
        (
            "case1_clipped",
            f"Case 1, planned torques clipped at {CASE1_LIMIT_FACTOR:g} × Case 2's peak = {limit:.3g} N m "
            "(feedforward)",
            case1,
            {"torque_limit": limit},
        ),
    ]


def _step_simulation(run: Run) -> None:
    run.sim_skipped = _simulation_probe(run)
    if run.sim_skipped is not None:
        return
    from .. import simulation as sim_module

    for name, text, plan, kwargs in _simulation_runs(run):
        d = plan.dynamics
        res = sim_module.simulate(
            run.design,
            plan.trajectory,
            d.tau,
            q_ref=d.q,
            qd_ref=d.qd,
            qdd_ref=d.qdd,
            progress=run.progress,
            **kwargs,
        )
        run.sims[name] = (text, plan, res)


SIM_LABELS = {
    "case2_feedforward": "Case 2, feedforward",
    "case2_feedback": "Case 2, feedforward + PD",
    "optimal_feedforward": "optimised, feedforward",
    "case1_clipped": "Case 1, torques clipped",
}
"""Short names of the MuJoCo runs, for the figures."""


def _save(run: Run, stem: str, fig) -> None:
    """Write the figure (PNG at 2x, SVG) and keep its SVG, trimmed, for the report."""
    from ..figures import plots as plotting

    paths = plotting.save_figure(fig, run.folder, stem)
    run.add(paths)
    svg = next(p for p in paths if p.suffix == ".svg")
    run.inline[stem] = inline_svg(svg.read_text(encoding="utf-8"), stem, fig)


def _step_figures(run: Run) -> None:
    from ..figures import plots as plotting

    c1, c2, opt = run.plans["case1"], run.plans["case2"], run.plans["optimal"]
    k2 = int(np.argmax(c2.peak_tau))
    figs = {
        "fig2a": plotting.torque_figure(
            c1, title="Fig. 2a – Case 1 (Eq. 8): τ unbounded at each singular instant"
        ),
        "fig2b": plotting.torque_figure(
            c2,
            title=f"Fig. 2b – Case 2 (Eq. 9): finite, peak |τ| = {c2.peak_tau[k2]:.3g} N m "
            f"(actuator {k2 + 1})",
        ),
        "fig3a": plotting.phi_figure(
            c2, reference=c1, title="Fig. 3a – platform angle φ(t), Case 2 and Case 1"
        ),
        "fig3b": plotting.q13_figure(
            c2, reference=c1, title="Fig. 3b – actuator 3's angle q₁₃(t), Case 2 and Case 1"
        ),
        "fig_optimal": plotting.torque_comparison_figure(
            [c2, opt],
            labels=["Case 2", "optimised"],
            title="Case 2 against the optimised crossing plan",
            objective="optimised: crossing instants and velocities chosen to minimise the peak |τ| "
            "(over the motion and the three actuators)",
        ),
    }
    if run.fivebar is not None:
        figs["fig_workspace"], run.workspace = workspace_figure(
            run.design, run.C, plan=run.fivebar, title="C's workspace: crossing the five-bar singularity"
        )
    for stem, fig in figs.items():
        _save(run, stem, fig)
    if run.sims:
        from ..figures import tracking

        runs = [(SIM_LABELS.get(name, name), plan, res) for name, (_, plan, res) in run.sims.items()]
        _save(
            run, "sim_phi", tracking.simulation_phi_figure(runs, title="MuJoCo: φ(t) simulated over the plan")
        )
        _save(
            run,
            "sim_errors",
            tracking.tracking_error_figure(runs, title="MuJoCo: tracking errors against the plan"),
        )


def _step_robots(run: Run) -> None:
    from ..figures import plots as plotting

    for k, (stem, title, pose) in enumerate(_summary.robot_poses(run)):
        _save(run, stem, plotting.robot_figure(run.design, pose, title=title, singular=k > 0))


def _step_animation(run: Run) -> None:
    run.animation = animation.animate(
        run.plans["case2"], run.folder, frames=run.frames, progress=run.progress
    )
    run.add([run.animation.gif] + ([run.animation.mp4] if run.animation.mp4 else []))


def _step_robustness(run: Run) -> None:
    run.robustness = run.real_robot.collect() if run.real_robot is not None else {}
    if run.robustness.get("envelope", {}).get("ran"):  # the small envelope's heat map (issue 25)
        from ..robustness.envelope_plots import plot_envelope

        rr, seeds = run.real_robot, len(run.robustness["envelope"]["seeds"])
        assert rr is not None and rr.envelope_grid is not None  # the envelope ran: collect() made both
        title = (
            f"Case 2, computed torque: runs crossed per condition\n(the same {seeds} robots at each; "
            "≥: 95 % lower bound)"
        )
        fig = plot_envelope(
            rr.envelope_cells, rr.envelope_grid, ENVELOPE_PLAN, ENVELOPE_CONTROLLER, title=title
        )
        _save(run, "fig_envelope", fig)


def _step_summary(run: Run) -> None:
    content = {
        **_summary.summary(run),
        "fivebar_crossing": fivebar_summary(run.fivebar, run.workspace, run.fivebar_skipped),
    }
    from ..robustness.results import SUMMARY_KEYS as ROBUSTNESS_KEYS  # pandas: imported when written

    # the summary holds plans, a simulation and a robustness study: their tables give its units
    keys = (*PLAN_KEYS, *JSON_KEYS, *ROBUSTNESS_KEYS)
    run.summary = json_ready(write_summary(run.folder, FolderKind.REPRODUCE, content, keys=keys))
    run.add([run.folder / "summary.json"])


def _step_report(run: Run) -> None:
    from .html import render_html

    atomic_write_text(run.folder / "report.html", render_html(run))
    run.add([run.folder / "report.html"])


STEPS = (
    ("singularities", "_step_singularities"),
    ("Case 1 plan", "_step_case1"),
    ("Case 2 plan", "_step_case2"),
    ("optimised plan", "_step_optimal"),
    ("five-bar crossing plan", "_step_fivebar"),
    ("real-robot runs started", "_step_robustness_start"),
    ("MuJoCo simulation", "_step_simulation"),
    ("figures", "_step_figures"),
    ("robot drawings", "_step_robots"),
    ("animation", "_step_animation"),
    ("real-robot runs", "_step_robustness"),
    ("summary.json", "_step_summary"),
    ("report.html", "_step_report"),
)
"""The job's steps in order: (name shown in the progress bar, function of this module)."""


# ------------------------------------------------------------------------------------------------
# The job
# ------------------------------------------------------------------------------------------------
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


def reproduce(
    design: Design = PAPER_DESIGN,
    *,
    output: str | os.PathLike,
    simulation: bool = True,
    progress: bool = False,
    frames: int = 72,
    robustness_seeds: int = ROBUSTNESS_SEEDS,
) -> ReproduceResult:
    """Run the paper's example end to end and write figures, animation, summary and report.

    Parameters
    ----------
    design : Design
        The robot (default: the paper's, Section 3.2). The motion is always the paper's: C fixed
        at (-0.1, 0.45) m, phi from 90 to 450 deg in 1.5 s.
    output : path
        Folder to write; replaced as a whole at the end of a successful run. A folder that exists,
        is not empty and is not a previous output of this function is refused before any work
        (:func:`~decoupled_rrr.formats.folders.claim_folder`).
    simulation : bool
        Run the MuJoCo simulation (skipped, and said so in the report, when MuJoCo is missing).
    progress : bool
        tqdm progress bars on stderr.
    frames : int
        Uniform frames of the animation.
    robustness_seeds : int
        Perturbed robots per plan (Case 2, optimised) and controller (feedforward, joint PD,
        computed torque) in the section "Will it cross on a real robot?"; 0 skips it; at most
        :data:`~decoupled_rrr.robustness.spec.MAX_SEEDS`.

    Raises
    ------
    InputError
        For a design whose platform cannot turn at C, or an output folder it may not replace.
    """
    from ..robustness.spec import MAX_SEEDS

    if int(frames) < 2:
        raise InputError(f"frames must be >= 2, got {frames}")
    robustness_seeds = checks.integer("robustness_seeds", robustness_seeds, minimum=0, maximum=MAX_SEEDS)
    output = claim_folder(output, FolderKind.REPRODUCE)
    require(*EXTRAS)
    try:
        from tqdm import tqdm
    except ImportError:  # the progress bar is optional
        progress = False
        tqdm = _NoBar

    tic = _time.perf_counter()
    module = sys.modules[__name__]
    with atomic_dir(output) as tmp:
        run = Run(
            design,
            Path(tmp),
            simulation=simulation,
            progress=progress,
            frames=int(frames),
            robustness_seeds=int(robustness_seeds),
        )
        try:
            with tqdm(
                total=len(STEPS),
                disable=not progress,
                desc="reproduce",
                unit="step",
                file=sys.stderr,
                bar_format="{desc}: {n_fmt}/{total_fmt} |{bar}| {elapsed} {postfix}",
            ) as bar:
                for name, func in STEPS:
                    bar.set_postfix_str(name)
                    t0 = _time.perf_counter()
                    getattr(module, func)(run)
                    run.timings[name] = round(_time.perf_counter() - t0, 3)
                    bar.update()
        finally:  # the worker processes end with the run, whatever happened
            if run.real_robot is not None:
                run.real_robot.close()
        files = tuple(sorted(run.files))
        summary = run.summary
    return ReproduceResult(output=output, summary=summary, files=files, seconds=_time.perf_counter() - tic)
