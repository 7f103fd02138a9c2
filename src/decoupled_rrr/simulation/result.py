"""What a run did: :class:`SimulationResult`, the platform-mode flips (crossings) and the verdict,
and the ``"simulation"`` entry of a plan's summary.json."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..design import Design
from ..display import html_table, numbers, short_repr
from ..geometry import inverse_geometry
from ..kernels.source import alignment_sine
from ..trajectory import Trajectory
from .recording import Recording
from .settings import ACTUATED, SITES

if TYPE_CHECKING:
    from ..planning.summary import PlanSummary

__all__ = [
    "SimulationResult",
    "PlannedSamples",
    "simulation_summary",
    "mode_flips",
    "planned_mode_flips",
    "run_timing",
    "evaluate_run",
]


@dataclass(frozen=True, repr=False)
class SimulationResult:
    """A simulated motion, sampled at every MuJoCo step. Time is the leading axis.

    Attributes
    ----------
    time : ndarray, shape (N,)
        s.
    q : ndarray, shape (N, 3)
        Actuated angles q11, q12, q13 (rad, continuous).
    phi : ndarray, shape (N,)
        Platform angle (rad, unwrapped).
    C : ndarray, shape (N, 2)
        Point C (m), the platform's site.
    closure_error : ndarray, shape (N,)
        Larger of the two connect-site distances (m).
    tau_applied : ndarray, shape (N, 3)
        Torque held over [t, t + dt) (N m), after the limit.
    phi_error : ndarray, shape (N,)
        phi - phi_plan (rad).
    sigma : ndarray, shape (N,)
        Platform assembly mode sign cross(C B3, A3 B3) of the simulated robot (+1, -1, 0).
    peak_phi_error : float
        max |phi_error| (rad).
    peak_closure_error : float
        max closure_error (m).
    crossings_made : bool
        Every planned flip of the platform assembly mode happened in the simulation, within
        :data:`CROSSING_WINDOW` of its planned instant and in the same direction, no other flip
        happened, and |phi_error| stayed below ``phi_tolerance`` (default :data:`PHI_TOLERANCE`)
        throughout.
    details : dict
        Everything else measured (JSON-ready): q and C errors, flip instants, saturation,
        settings, wall time, a one-line ``outcome``.
    outcome : str
        The one-line verdict (``details["outcome"]``): "tracked: ..." or "not tracked: ..." saying
        where the plan was lost (the phi error's threshold and instant, the flips, the final phi).
    tracked : bool
        The run followed its plan (``crossings_made``).
    """

    time: np.ndarray
    q: np.ndarray
    phi: np.ndarray
    C: np.ndarray
    closure_error: np.ndarray
    tau_applied: np.ndarray
    phi_error: np.ndarray
    sigma: np.ndarray
    peak_phi_error: float
    peak_closure_error: float
    crossings_made: bool
    details: dict = field(default_factory=dict)

    @property
    def outcome(self) -> str:
        return self.details.get("outcome", "")

    @property
    def tracked(self) -> bool:
        return bool(self.crossings_made)

    def _rows(self) -> list[tuple[str, str]]:
        d = self.details
        return [
            ("outcome", self.outcome),
            ("duration", f"{self.time[-1] - self.time[0]:g} s"),
            (
                "MuJoCo steps",
                f"{len(self.time) - 1}" + (f" of {d['timestep']:g} s" if "timestep" in d else ""),
            ),
            (
                "platform-mode flips",
                f"{len(d.get('simulated_flips', []))} of {len(d.get('planned_flips', []))} planned",
            ),
            *(
                [
                    (
                        "five-bar mode flips",
                        f"{len(d.get('simulated_fivebar_flips', []))} of "
                        f"{len(d['planned_fivebar_flips'])} planned",
                    )
                ]
                if d.get("planned_fivebar_flips")
                else []
            ),
            ("peak |phi error|", numbers([self.peak_phi_error], "rad")),
            ("peak closure error", numbers([self.peak_closure_error], "m")),
            ("peak |tau applied|", numbers(d.get("peak_tau_applied", []), "N m")),
        ]

    def __repr__(self) -> str:
        """One line: tracked or not, duration, steps, flips, peak phi error, peak |tau| applied."""
        r = dict(self._rows())
        head = [
            "tracked" if self.tracked else "not tracked",
            r["duration"],
            f"{len(self.time) - 1} steps",
            f"{r['platform-mode flips']} flips",
        ]
        return short_repr(
            "SimulationResult",
            head,
            f"peak |phi error| = {r['peak |phi error|']}; peak |tau applied| = {r['peak |tau applied|']}",
        )

    def _repr_html_(self) -> str:
        return html_table("SimulationResult (MuJoCo)", self._rows())


def mode_flips(time, value):
    """Zero crossings of ``value`` (exact zeros skipped): list of (t, sign after), t interpolated linearly."""
    value = np.asarray(value, dtype=float)
    nz = np.nonzero(value != 0)[0]
    if len(nz) < 2:
        return []
    v = value[nz]
    k = np.nonzero(np.sign(v[1:]) != np.sign(v[:-1]))[0]
    out = []
    for i in k:
        a, b = nz[i], nz[i + 1]
        w = v[i] / (v[i] - v[i + 1])
        out.append((float(time[a] + w * (time[b] - time[a])), int(np.sign(v[i + 1]))))
    return out


def _distance(a, b):
    """|a - b| of points (..., 2): the sum of squares of ``np.linalg.norm`` without its reduction (several
    times faster on (n, 2) columns)."""
    dx, dy = a[..., 0] - b[..., 0], a[..., 1] - b[..., 1]
    return np.sqrt(dx * dx + dy * dy)


def _column_peaks(a) -> list[float]:
    """max |a[:, j]| of each column of a (n, k) array, as floats (one 1-d reduction a column: a
    reduction over axis 0 of a tall array is several times slower)."""
    return [float(np.max(np.abs(a[:, j]))) for j in range(a.shape[1])]


def _platform_sine(C, B3, A3):
    """sin of the angle from C B3 to A3 B3 for arrays of points (..., 2): its sign is the platform's
    assembly mode."""
    return alignment_sine(
        B3[..., 0] - C[..., 0], B3[..., 1] - C[..., 1], B3[..., 0] - A3[..., 0], B3[..., 1] - A3[..., 1]
    )


def _fivebar_sine(C, A1, A2):
    """sin of the angle from A1 C to A2 C for arrays of points (..., 2): its sign is the five-bar's
    assembly mode (0 at its Type 2 singularity, A1, C, A2 aligned)."""
    return alignment_sine(
        C[..., 0] - A1[..., 0], C[..., 1] - A1[..., 1], C[..., 0] - A2[..., 0], C[..., 1] - A2[..., 1]
    )


def planned_mode_flips(design: Design, trajectory: Trajectory):
    """Flips of the platform mode and of the five-bar's along the plan: two lists of (t, sign after)."""
    jp = inverse_geometry(design, trajectory.x)
    return (
        mode_flips(trajectory.time, _platform_sine(jp.B[:, 0], jp.B[:, 2], jp.A[:, 2])),
        mode_flips(trajectory.time, _fivebar_sine(jp.B[:, 0], jp.A[:, 0], jp.A[:, 1])),
    )


def _matched(planned, simulated, window: float) -> bool:
    """The simulated flips are the planned ones: as many, each within ``window`` s and the same way."""
    return len(planned) == len(simulated) and all(
        abs(tp - ts) <= window and dp == ds for (tp, dp), (ts, ds) in zip(planned, simulated, strict=True)
    )


@dataclass(frozen=True)
class PlannedSamples:
    """The plan on a run's step grid t_k = t_0 + k dt, to compare the simulation with.

    Attributes
    ----------
    time : ndarray, shape (N,)
        s.
    q : ndarray, shape (N, 3)
        Actuated angles q11, q12, q13 (rad, continuous).
    phi : ndarray, shape (N,)
        Platform angle (rad).
    C : ndarray, shape (N, 2)
        Point C (m).
    """

    time: np.ndarray
    q: np.ndarray
    phi: np.ndarray
    C: np.ndarray


def run_timing(recording: Recording, time) -> dict:
    """``steps``, ``wall_seconds`` and ``sim_seconds_per_wall_second`` of a run on the grid ``time``."""
    last, wall = recording.last, recording.wall
    return {
        "steps": int(last),
        "wall_seconds": wall,
        "sim_seconds_per_wall_second": float((time[last] - time[0]) / wall) if wall > 0 else None,
    }


def _verdict(
    made,
    completed,
    t_end,
    t_lost,
    planned,
    simulated,
    phi,
    phi_plan,
    peak_phi,
    peak_closure,
    phi_tolerance,
    fivebar=((), ()),
):
    """The one-line ``outcome`` of a run; ``fivebar`` is (planned, simulated) flips of the five-bar's mode."""
    planned5, simulated5 = fivebar
    if made:
        five = f" and {len(simulated5)} of the five-bar" if planned5 else ""
        return (
            f"tracked: {len(simulated)} crossing(s) made{five}, peak phi error {peak_phi:.3g} rad, "
            f"peak closure error {peak_closure:.3g} m"
        )
    parts = []
    if not completed:
        parts.append(
            f"MuJoCo stopped on a NaN or huge state or control (its warning) after t = {t_end:.4g} s"
        )
    if t_lost is not None:
        parts.append(f"phi error exceeded {phi_tolerance:g} rad at t = {t_lost:.4g} s")
    parts.append(f"{len(simulated)} platform-mode flip(s) vs {len(planned)} planned")
    if planned5 or simulated5:
        parts.append(f"{len(simulated5)} five-bar mode flip(s) vs {len(planned5)} planned")
    parts.append(f"final phi {phi[-1]:.4g} rad vs planned {phi_plan[-1]:.4g} rad")
    return "not tracked: " + "; ".join(parts)


def evaluate_run(
    plan: PlannedSamples,
    recording: Recording,
    applied,
    *,
    planned_flips,
    torque_limit,
    phi_tolerance,
    crossing_window,
    settings: dict,
    planned_fivebar_flips=(),
) -> SimulationResult:
    """Compare a recorded run with its plan: errors, flips, the verdict.

    ``applied`` (n + 1, 3) is the torque of each step (N m); ``planned_flips`` and
    ``planned_fivebar_flips`` (the platform's and the five-bar's assembly-mode flips) come from
    :func:`planned_mode_flips`; ``settings`` (the run's options and :func:`run_timing`) go into
    ``details`` after ``outcome`` and ``completed``. After a divergence only the rows up to
    ``recording.last`` are kept.
    """
    keep = recording.last + 1
    time, qr, phi_plan, C_plan = (a[:keep] for a in (plan.time, plan.q, plan.phi, plan.C))
    qpos, sens, applied = recording.qpos[:keep], recording.sens[:keep], applied[:keep]

    P = {s: sens[:, 3 * i : 3 * i + 2] for i, s in enumerate(SITES)}  # the framepos sensors, (n + 1, 2) each
    closure = np.maximum(_distance(P["leg2_end"], P["C"]), _distance(P["leg3_end"], P["B3"]))
    sine_sim = _platform_sine(P["C"], P["B3"], P["A3"])
    sigma = np.sign(sine_sim)
    q = qpos[:, np.array(ACTUATED)]
    phi = qpos[:, 0] + qpos[:, 1] + qpos[:, 2]
    C = P["C"]
    phi_err = phi - phi_plan
    q_err = q - qr
    C_err = _distance(C, C_plan)

    planned = planned_flips
    simulated = mode_flips(time, sine_sim)
    planned5, simulated5 = (
        list(planned_fivebar_flips),
        mode_flips(time, _fivebar_sine(P["C"], P["A1"], P["A2"])),
    )
    peak_phi = float(np.max(np.abs(phi_err)))
    peak_closure = float(np.max(closure))
    matched = _matched(planned, simulated, crossing_window) and _matched(
        planned5, simulated5, crossing_window
    )
    completed = recording.completed
    made = bool(matched and completed and peak_phi < phi_tolerance)
    saturated = (
        float(np.mean(np.any(np.abs(applied) >= torque_limit * (1 - 1e-12), axis=1))) if torque_limit else 0.0
    )
    lost = np.nonzero(np.abs(phi_err) >= phi_tolerance)[0]
    t_lost = float(time[lost[0]]) if len(lost) else None
    outcome = _verdict(
        made,
        completed,
        time[-1],
        t_lost,
        planned,
        simulated,
        phi,
        phi_plan,
        peak_phi,
        peak_closure,
        phi_tolerance,
        (planned5, simulated5),
    )
    details = {
        "outcome": outcome,
        "completed": completed,
        **settings,
        "saturated_fraction": saturated,
        "peak_q_error": _column_peaks(q_err),
        "peak_C_error": float(np.max(C_err)),
        "rms_phi_error": float(np.sqrt(np.mean(phi_err**2))),
        "final_phi": float(phi[-1]),
        "final_phi_planned": float(phi_plan[-1]),
        "final_phi_error": float(phi_err[-1]),
        "phi_tolerance": phi_tolerance,
        "crossing_window": crossing_window,
        "time_phi_error_exceeded": t_lost,
        "planned_flips": [[t, s] for t, s in planned],
        "simulated_flips": [[t, s] for t, s in simulated],
        "planned_fivebar_flips": [[t, s] for t, s in planned5],
        "simulated_fivebar_flips": [[t, s] for t, s in simulated5],
        "peak_tau_applied": _column_peaks(applied),
    }
    return SimulationResult(
        time=time,
        q=q,
        phi=phi,
        C=C,
        closure_error=closure,
        tau_applied=applied,
        phi_error=phi_err,
        sigma=sigma,
        peak_phi_error=peak_phi,
        peak_closure_error=peak_closure,
        crossings_made=made,
        details=details,
    )


def simulation_summary(result: SimulationResult, plan_summary: PlanSummary | None = None) -> dict:
    """The ``"simulation"`` entry of a plan's summary.json (JSON-ready); with the summary of the plan
    run, its singular instants (``plan_singular_times``)."""
    d = result.details
    out = {
        "peak_phi_error": result.peak_phi_error,
        "peak_closure_error": result.peak_closure_error,
        "crossings_made": result.crossings_made,
        "feedback": d["feedback"],
        "torque_limit": d["torque_limit"],
        "outcome": d["outcome"],
        "completed": d["completed"],
        "final_phi_error": d["final_phi_error"],
        "rms_phi_error": d["rms_phi_error"],
        "peak_q_error": d["peak_q_error"],
        "peak_C_error": d["peak_C_error"],
        "planned_flips": d["planned_flips"],
        "simulated_flips": d["simulated_flips"],
        "planned_fivebar_flips": d.get("planned_fivebar_flips", []),
        "simulated_fivebar_flips": d.get("simulated_fivebar_flips", []),
        "saturated_fraction": d["saturated_fraction"],
        "phi_tolerance": d["phi_tolerance"],
        "crossing_window": d["crossing_window"],
        "timestep": d["timestep"],
        "integrator": d["integrator"],
        "hold": d["hold"],
        "interpolation": d["interpolation"],
        "steps": d["steps"],
        "wall_seconds": d["wall_seconds"],
    }
    if plan_summary is not None:
        out["plan_singular_times"] = plan_summary.singular_times
    return out
