"""The checks of a plan and conditions before a closed-loop run: too slow a rate, too many periods, too
large a length error (:func:`~decoupled_rrr.simulation.plan_checks.check_plan_conditions`).

Shared by the run (:mod:`.closed_loop`), the controller's plan table (:mod:`.c_controller`), the
robustness study and the command line, so that each refuses what a run would refuse, with the same
line.
"""

from __future__ import annotations

import math

import numpy as np

from ..design import MIN_LENGTH, Design
from ..errors import InputError
from ..trajectory import Trajectory
from .conditions import MAX_PERIODS, Conditions, ControllerKind, ControllerSpec
from .result import planned_mode_flips

__all__ = [
    "MIN_PERIODS_BETWEEN_EVENTS",
    "run_periods",
    "plan_events",
    "too_short_gap",
    "check_plan_conditions",
    "check_controller_rate",
]

MIN_PERIODS_BETWEEN_EVENTS = 2
"""Control periods at least between two consecutive events of a plan (its start, each planned flip
of either assembly mode, its end). A run is judged from the modes sampled at the control instants:
two samples an interval (Nyquist on the sequence of events) are the fewest that tell each planned
flip apart from the next and from the ends; a slower controller is refused
(:func:`check_plan_conditions`), not run and misjudged (one sample of a 1.5 s plan at 0.5 Hz
reported a peak phi error of 0)."""


def run_periods(trajectory: Trajectory, conditions: Conditions) -> int:
    """Control periods of a run: the plan's duration and the hold, over the period."""
    span = float(trajectory.time[-1] - trajectory.time[0])
    return int(math.ceil((span + conditions.hold) / conditions.period))


def plan_events(design: Design, trajectory: Trajectory) -> np.ndarray:
    """The instants (s) a run is judged at, in order: the plan's start, each planned flip of the
    platform's and of the five-bar's assembly mode (its crossings), its end; shape (K,)."""
    platform, fivebar = planned_mode_flips(design, trajectory)
    flips = sorted(t for t, _ in platform + fivebar)
    return np.array([float(trajectory.time[0]), *flips, float(trajectory.time[-1])])


def too_short_gap(events, period: float) -> tuple[float, str, str] | None:
    """The shortest interval (s) between a plan's events (K,) (s: its start, crossings and end) if a
    control ``period`` (s) is more than 1 / :data:`MIN_PERIODS_BETWEEN_EVENTS` of it, with the two
    events that bound it in words (``"its start"``, ``"its crossing at t = 0.75 s"``); None if not."""
    gaps = np.diff(events)
    i = int(np.argmin(gaps))
    if period * MIN_PERIODS_BETWEEN_EVENTS <= gaps[i] * (1 + 1e-12):
        return None
    first = "its start" if i == 0 else f"its crossing at t = {events[i]:.6g} s"
    last = "its end" if i + 1 == len(events) - 1 else f"its crossing at t = {events[i + 1]:.6g} s"
    return float(gaps[i]), first, last


def _bare(name: str) -> str:
    return f"conditions.{name}"


def check_plan_conditions(
    design: Design,
    trajectory: Trajectory,
    conditions: Conditions,
    *,
    key=_bare,
    where: str = "",
    plan: str = "the plan",
    error: type[InputError] = InputError,
) -> None:
    """Refuse conditions under which a plan cannot be run or its run cannot be judged; each error
    names the key (``key(field)``, after ``where``: ``"study.toml: conditions.rate_hz"``):

    * ``rate_hz``: the control period must be at most 1 / :data:`MIN_PERIODS_BETWEEN_EVENTS` of
      the shortest interval between the plan's events (:func:`plan_events`);
    * ``hold`` and ``rate_hz``: at most :data:`MAX_PERIODS` control periods in all;
    * ``length_error``: every perturbed L1_i, L2_i and R stays a length of the design's
      (>= ``design.MIN_LENGTH``), so it must be below the design's shortest length.
    """
    c = conditions
    events = plan_events(design, trajectory)
    if short := too_short_gap(events, c.period):
        gap, first, last = short
        raise error(
            f"{where}{key('rate_hz')} = {c.rate_hz:g} Hz is too slow for {plan}: its control period of "
            f"{c.period:g} s is more than 1/{MIN_PERIODS_BETWEEN_EVENTS} of the {gap:.6g} s between "
            f"{first} and {last}, too few samples to tell its crossings apart; give "
            f"{key('rate_hz')} >= {MIN_PERIODS_BETWEEN_EVENTS / gap:.4g} Hz"
        )
    n = run_periods(trajectory, c)
    if n > MAX_PERIODS:
        raise error(
            f"{where}the run of {plan} needs {n} control periods ({events[-1] - events[0]:g} s of plan and "
            f"{key('hold')} = {c.hold:g} s at {key('rate_hz')} = {c.rate_hz:g} Hz), more than {MAX_PERIODS} "
            f"(simulation.conditions.MAX_PERIODS); lower {key('rate_hz')} or {key('hold')}"
        )
    lengths = {"R": float(design.R)} | {f"L1[{j}]": float(v) for j, v in enumerate(design.L1)}
    lengths |= {f"L2[{j}]": float(v) for j, v in enumerate(design.L2)}
    name = min(lengths, key=lambda k: lengths[k])
    room = lengths[name] - MIN_LENGTH
    if c.length_error > room:
        raise error(
            f"{where}{key('length_error')} = {c.length_error:g} m must be at most {room:g} m: the "
            f"design's shortest length, {name} = {lengths[name]:g} m, would not stay a length (>= "
            f"{MIN_LENGTH:g} m) on a perturbed robot"
        )


def check_controller_rate(
    controller: ControllerSpec,
    conditions: Conditions,
    *,
    key=None,
    rate: str = "conditions.rate_hz",
    where: str = "",
    error: type[InputError] = InputError,
) -> None:
    """Refuse a computed-torque controller whose error dynamics (wn, rad/s) a sampled controller at
    ``conditions.rate_hz`` cannot impose: wn must be below the Nyquist pulsation pi rate_hz. ``key``
    names its gains (default ``"controller NAME: wn"``), ``rate`` the rate."""
    if controller.kind is not ControllerKind.COMPUTED_TORQUE:
        return
    nyquist = math.pi * conditions.rate_hz
    if not controller.wn < nyquist:
        name = key("wn") if key else f"controller {controller.name}: wn"
        raise error(
            f"{where}{name} = {controller.wn:g} rad/s must be below pi * {rate} = {nyquist:.6g} rad/s, "
            f"the Nyquist pulsation of a {conditions.rate_hz:g} Hz controller: a sampled controller "
            "cannot impose faster error dynamics"
        )
