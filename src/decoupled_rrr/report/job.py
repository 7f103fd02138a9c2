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

import json
import os
import sys
import time as _time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..design import PAPER_DESIGN, PAPER_START_POSE, Design
from ..errors import InputError
from ..files.atomic import atomic_dir, atomic_write_text
from ..files.json_io import json_ready, write_json
from ..planning import Method, plan_paper
from ..singularities import full_rotation, orientation_singularities
from . import summary as _summary

__all__ = ["ReproduceResult", "reproduce", "STEPS", "FEEDBACK", "CASE1_LIMIT_FACTOR"]

FEEDBACK = (50.0, 4.0)
"""PD gains (N m/rad, N m s/rad) of the feedback run: kd ~ 2 sqrt(kp J) for the actuators' own
inertia J = I_r1i = 0.072 kg m^2 of the paper's design (critically damped, ~26 rad/s)."""

CASE1_LIMIT_FACTOR = 10.0
"""Case 1 is simulated with its torques clipped at this many times Case 2's peak |tau|."""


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


# ------------------------------------------------------------------------------------------------
# The steps, in the order of STEPS
# ------------------------------------------------------------------------------------------------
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
        from .. import simulation as sim_module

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
    from ..figures import plots as plotting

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


def _step_robots(run: _Run) -> None:
    from ..figures import plots as plotting

    for stem, title, pose in _summary.robot_poses(run):
        run.add(plotting.save_figure(plotting.robot_figure(run.design, pose, title=title), run.folder, stem))


def _step_animation(run: _Run) -> None:
    from ..figures import animation

    run.animation = animation.animate(run.plans["case2"], run.folder, frames=run.frames, progress=run.progress)
    run.add([run.animation.gif] + ([run.animation.mp4] if run.animation.mp4 else []))


def _step_summary(run: _Run) -> None:
    run.summary = json_ready(_summary.summary(run))
    write_json(run.folder / "summary.json", run.summary)
    run.add([run.folder / "summary.json"])


def _step_report(run: _Run) -> None:
    from .html import render_html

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


# ------------------------------------------------------------------------------------------------
# The job
# ------------------------------------------------------------------------------------------------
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
