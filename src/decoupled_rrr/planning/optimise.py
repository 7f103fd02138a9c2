"""The optimal method: crossing instants and velocities chosen to minimise actuator effort."""

from __future__ import annotations

import time as _time
import warnings

import numpy as np
from scipy.optimize import minimize

from ..design import Design
from ..dynamics import inverse_dynamics
from ..errors import InputError, SingularityWarning
from .crossings import Crossings, crossing_law, orientation_sine
from .spec import MotionSpec, Objective

__all__ = ["optimise_crossings", "effort"]


def effort(tau, objective: Objective, *, smooth: bool = False) -> float:
    """Peak or RMS of |tau| over samples and actuators. ``smooth`` replaces the peak by the
    8-norm mean (a smooth upper-envelope surrogate the optimiser handles better than max)."""
    a = np.abs(tau)
    if objective is Objective.RMS:
        return float(np.sqrt(np.mean(a**2)))
    if smooth:
        return float(np.mean(a**8) ** 0.125)
    return float(a.max())


def optimise_crossings(design: Design, spec: MotionSpec, cross: Crossings, times0):
    """Choose crossing instants and velocity rates minimising the peak (or RMS) |tau|.

    Returns the optimised crossing :class:`~.laws.Motion` and the optimiser's report (a dict).
    ``times0`` (shape (n,), s) are the starting crossing instants; n >= 1.
    """
    n = len(times0)
    T = spec.duration
    t_eval = np.linspace(0.0, T, 241)
    direction = np.sign(spec.turns)
    gaps0 = np.diff(np.concatenate([[0.0], times0, [T]]))

    def unpack(z):
        # segment durations: softmax over n+1 logits, floored at min_segment
        w = np.exp(z[: n + 1] - z[: n + 1].max())
        free = T - (n + 1) * spec.min_segment
        gaps = spec.min_segment + free * w / w.sum()
        times = np.cumsum(gaps)[:-1]
        rates = np.exp(z[n + 1:])
        return times, rates

    def evaluate(z):
        times, rates = unpack(z)
        try:
            motion = crossing_law(design, spec, cross, times, rates)
            traj = motion.evaluate(t_eval, jerk=False)
            with warnings.catch_warnings():  # a candidate with infinite torque is penalised, not reported
                warnings.simplefilter("ignore", SingularityWarning)
                dyn = inverse_dynamics(design, traj.x, traj.xd, traj.xdd, time=t_eval)
        except (InputError, ValueError):
            return 1e9, None
        tau = dyn.tau
        if not np.all(np.isfinite(tau)):
            return 1e9, None
        f = effort(tau, spec.objective, smooth=True)
        penalty = 0.0
        if spec.monotonic:
            back = np.clip(-direction * traj.xd[:, 2], 0.0, None)
            penalty += 1e3 * float(back.max())
        # singular crossings must stay at the knots: the alignment sine keeps one sign per segment
        s = orientation_sine(design, traj.x)
        seg = np.searchsorted(np.concatenate([[0.0], times, [T]]), t_eval, side="right") - 1
        for k in range(n + 1):
            sk = s[seg == k]
            sk = sk[np.abs(sk) > 1e-6]
            if len(sk) and np.any(np.sign(sk) != np.sign(sk[0])):
                penalty += 1e3
        if spec.tau_max is not None:
            penalty += 10.0 * float(np.clip(np.max(np.abs(tau), axis=0) - np.asarray(spec.tau_max), 0, None).sum())
        if spec.qd_max is not None:
            penalty += 10.0 * float(np.clip(np.max(np.abs(dyn.qd), axis=0) - np.asarray(spec.qd_max), 0, None).sum())
        if spec.max_segment is not None:
            gaps = np.diff(np.concatenate([[0.0], times, [T]]))
            penalty += 1e3 * float(np.clip(gaps - spec.max_segment, 0, None).sum())
        return f + penalty, f

    w0 = np.log(np.clip(gaps0 - spec.min_segment, 1e-6, None))
    z0 = np.concatenate([w0 - w0.max(), np.log(np.full(n, spec.crossing_rate))])
    count = [0]

    def fun(z):
        count[0] += 1
        return evaluate(z)[0]

    f0 = fun(z0)
    start = crossing_law(design, spec, cross, times0)  # the paper-style plan of the same motion
    tr0 = start.evaluate(t_eval, jerk=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SingularityWarning)
        peak0 = np.max(np.abs(inverse_dynamics(design, tr0.x, tr0.xd, tr0.xdd, time=t_eval).tau), axis=0)
    tic = _time.perf_counter()
    # Powell's derivative-free line searches cope with the kinks of the penalties; on the paper's
    # motion it finds a peak about 2.5x lower than Nelder-Mead from the same start.
    res = minimize(fun, z0, method="Powell", options={"maxiter": spec.max_iter, "xtol": 1e-3, "ftol": 1e-5})
    dt = _time.perf_counter() - tic
    z = res.x if res.fun <= f0 else z0
    times, rates = unpack(z)
    motion = crossing_law(design, spec, cross, times, rates)
    info = {
        "evaluations": count[0],
        "evaluations_per_second": count[0] / dt if dt > 0 else None,
        "objective": spec.objective.value + (" (8-norm surrogate)" if spec.objective is Objective.PEAK else ""),
        "objective_start": f0,
        "objective_end": float(min(res.fun, f0)),
        "crossing_plan_peak_tau": peak0.tolist(),
        "crossing_times": times.tolist(),
        "crossing_rates": rates.tolist(),
        "converged": bool(res.success),
    }
    return motion, info
