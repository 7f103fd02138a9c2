"""The time law sigma(t) of a robot plan: its Hermite data, the task motion it gives, its peaks, and
the optimal method's search (:mod:`decoupled_rrr.planning.robot_plans` has the rules)."""

from __future__ import annotations

import time as _time
import warnings
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, cast

import numpy as np

from ..errors import InputError, SingularityError, SingularityWarning
from .laws import PhiLaw, hermite_coefficients
from .optimise import GRID, GRID_BASIS, effort
from .robot_crossings import signed_type2
from .robot_spec import RobotPlanSpec, TaskPath
from .spec import Objective

if TYPE_CHECKING:
    from .spec import MotionSpec

__all__ = [
    "CANDIDATES",
    "REFINE",
    "inner_knots",
    "law_data",
    "sigma_derivatives",
    "task_motion",
    "point_path",
    "two_law_motion",
    "evaluate_plan",
    "crossing_times",
    "sample_times",
    "peaks",
    "CHECK_SAMPLES",
    "check_crossing_speeds",
    "optimise_knots",
    "effort_limits",
]

CANDIDATES = 4
"""Local maxima of each actuator's |tau| on the plan's samples that the peak search refines."""

REFINE = 3
"""Parabolic steps of the peak search around each candidate."""

CHECK_SAMPLES = 1001
"""Fewest samples the peak search looks at: a plan sampled more coarsely is checked on this many
uniform instants besides its own (as the paper planner's ``peaks.check_times``), so that three
samples cannot hide the peak between them."""


# --- the time law ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Knots:
    """The inner knots in path order: sigma (J,), which are crossings (J,) bool."""

    sigma: np.ndarray
    crossing: np.ndarray

    @property
    def n_crossings(self) -> int:
        return int(self.crossing.sum())


def inner_knots(path: TaskPath, crossings) -> _Knots:
    """The inner knots of sigma in path order: the polyline's vertices (where the point rests) and
    the crossings' sigma (K,), with which of them are crossings."""
    v = path.vertices()
    s = np.concatenate([v, crossings])
    is_c = np.concatenate([np.zeros(len(v), bool), np.ones(len(crossings), bool)])
    o = np.argsort(s, kind="stable")
    return _Knots(s[o], is_c[o])


def law_data(kn: _Knots, coef, times, rates, duration: float):
    """Knots (J + 2,) and Hermite data (J + 2, 4) of sigma: rests at 0, T and polyline vertices;
    at crossing k sigma_k, sd_k = rate_k (sigma_k - sigma_(k-1)), sdd_k from the crossing condition."""
    J = len(kn.sigma)
    knots = np.concatenate([[0.0], np.asarray(times, dtype=float), [duration]])
    s_all = np.concatenate([[0.0], kn.sigma, [1.0]])
    data = np.zeros((J + 2, 4))
    data[:, 0] = s_all
    c = np.nonzero(kn.crossing)[0]
    if len(c):
        sd = np.asarray(rates, dtype=float) * np.diff(s_all)[c]
        g, a, cc = coef
        data[c + 1, 1] = sd
        data[c + 1, 2] = -(g + a * sd**2) / cc
    return knots, data


def sigma_derivatives(law: PhiLaw, t, order: int) -> np.ndarray:
    """sigma and its first ``order`` time derivatives at times t (N,) (s, clipped to the law's
    span), shape (order + 1, N) (1, 1/s, 1/s^2, ...)."""
    t = np.clip(np.asarray(t, dtype=float), law.knots[0], law.knots[-1])
    return np.stack([law.poly(t, nu) for nu in range(order + 1)])


def task_motion(path: TaskPath, s) -> np.ndarray:
    """x and its time derivatives (len(s), N, d) from sigma's (s: (K + 1, N), K <= 4), Faa di Bruno."""
    X = path.evaluate(s[0])
    K = len(s) - 1
    out = [X[0]]
    if K >= 1:
        s1 = s[1][:, None]
        out.append(X[1] * s1)
    if K >= 2:
        s2 = s[2][:, None]
        out.append(X[2] * s1**2 + X[1] * s2)
    if K >= 3:
        s3 = s[3][:, None]
        out.append(X[3] * s1**3 + 3 * X[2] * s1 * s2 + X[1] * s3)
    if K >= 4:
        s4 = s[4][:, None]
        out.append(X[4] * s1**4 + 6 * X[3] * s1**2 * s2 + X[2] * (3 * s2**2 + 4 * s1 * s3) + X[1] * s4)
    return np.stack(out)


def point_path(path: TaskPath) -> TaskPath:
    """The task point's path alone (2 coordinates) of a 3-DOF task."""
    return replace(path, phi_start=None, phi_delta=None, own_angle_law=False)


def two_law_motion(path: TaskPath, law_p: PhiLaw, law_phi: PhiLaw | None, t, order: int = 2) -> np.ndarray:
    """x and its first ``order`` (<= 4) time derivatives at times t (N,) (s), shape (order + 1, N, d):
    the point by sigma_p = ``law_p``, the angle by sigma_phi = ``law_phi`` (None: the whole task by
    ``law_p``, one sigma)."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if law_phi is None:
        return task_motion(path, sigma_derivatives(law_p, t, order))
    X = np.zeros((order + 1, len(t), 3))
    X[:, :, :2] = task_motion(point_path(path), sigma_derivatives(law_p, t, order))
    assert path.phi_start is not None and path.phi_delta is not None  # a 3-DOF task
    s = sigma_derivatives(law_phi, t, order)
    X[:, :, 2] = path.phi_delta * s
    X[0, :, 2] += path.phi_start
    return X


def evaluate_plan(robot, path, law, t):
    """RobotDynamics and the task motion (4, N, d) at times t; the jerk goes to the model for its
    finite limit at a crossing instant (a crossing is made at non-zero speed: no snap needed)."""
    X = task_motion(path, sigma_derivatives(law, t, 3))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SingularityWarning)
        dyn = robot.inverse_dynamics(X[0], X[1], X[2], xddd=X[3])
    return dyn, X


def crossing_times(law: PhiLaw, sigma) -> np.ndarray:
    """The instants where the monotone sigma(t) equals each sigma_k (bisection to adjacent floats)."""
    sigma = np.asarray(sigma, dtype=float)
    lo, hi = np.zeros(len(sigma)), np.full(len(sigma), law.knots[-1])
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        open_ = (mid > lo) & (mid < hi)
        if not open_.any():
            break
        below = law.poly(mid) < sigma
        lo, hi = np.where(below & open_, mid, lo), np.where(~below & open_, mid, hi)
    pick = np.abs(law.poly(lo) - sigma) <= np.abs(law.poly(hi) - sigma)
    return np.where(pick, lo, hi)


def sample_times(duration, samples, extra) -> np.ndarray:
    """The paper planner's samples (``plan.sample_times``): ``samples`` uniform ones over [0, duration]
    (s), those within 1e-6 of the spacing of an ``extra`` instant dropped, every ``extra`` added."""
    from .plan import sample_times as plan_sample_times

    # cast: plan.sample_times reads only a spec's duration and samples, all a _Grid has
    return plan_sample_times(cast("MotionSpec", _Grid(duration, samples)), extra)


@dataclass(frozen=True)
class _Grid:
    duration: float
    samples: int


def peaks(t, tau, evaluate) -> tuple[np.ndarray, np.ndarray]:
    """max |tau_i| of the continuous motion and where (s), shape (d,) each.

    Around each of the :data:`CANDIDATES` largest local maxima of |tau_i| on the plan's samples
    ``t`` (N,) (``tau`` (N, d), the crossing instants' values the model's limits), :data:`REFINE`
    parabolic steps through the maximum and its neighbours, all actuators and candidates in one
    evaluation each (``evaluate(times) -> tau``, (M,) -> (M, d)); a parabola's vertex is kept
    inside its bracket. The result is never below the samples' maximum. Fewer samples than
    :data:`~decoupled_rrr.planning.robot_laws.CHECK_SAMPLES`: the search also looks at that many
    uniform instants (those within 1e-6 of their spacing of a sample left out, as ``sample_times``
    leaves them), evaluated once.
    """
    t, tau = np.asarray(t, dtype=float), np.asarray(tau, dtype=float)
    if 1 < len(t) < CHECK_SAMPLES:
        grid = np.linspace(t[0], t[-1], CHECK_SAMPLES)
        near = np.abs(grid[:, None] - t[None, :]).min(1) <= 1e-6 * (grid[1] - grid[0])
        extra = grid[~near]
        if len(extra):
            t_all = np.concatenate([t, extra])
            order = np.argsort(t_all, kind="stable")
            t, tau = t_all[order], np.concatenate([tau, np.asarray(evaluate(extra), dtype=float)])[order]
    a = np.abs(tau)
    peak, when = a.max(0), t[a.argmax(0)]
    if not np.all(np.isfinite(peak)) or len(t) < 3:
        return np.where(np.isfinite(peak), peak, np.inf), when
    d = a.shape[1]
    inner = (a[1:-1] >= a[:-2]) & (a[1:-1] >= a[2:])  # local maxima, (N - 2, d)
    acts: list[int] = []
    ks: list[int] = []
    for i in range(d):
        idx = np.nonzero(inner[:, i])[0] + 1
        idx = idx[np.argsort(-a[idx, i])][:CANDIDATES]
        acts += [i] * len(idx)
        ks += idx.tolist()
    act, k = np.array(acts, dtype=int), np.array(ks, dtype=int)
    if not len(k):
        return peak, when
    lo, mid, hi = t[k - 1], t[k], t[k + 1]
    f_lo, f_mid, f_hi = a[k - 1, act], a[k, act], a[k + 1, act]
    for _ in range(REFINE):
        num = (mid - lo) ** 2 * (f_mid - f_hi) - (mid - hi) ** 2 * (f_mid - f_lo)
        den = (mid - lo) * (f_mid - f_hi) - (mid - hi) * (f_mid - f_lo)
        with np.errstate(divide="ignore", invalid="ignore"):
            v = mid - 0.5 * num / den
        v = np.where(np.isfinite(v) & (v > lo) & (v < hi), v, 0.5 * (lo + mid))
        f_v = np.abs(evaluate(v)[np.arange(len(v)), act])
        left = v < mid
        up = f_v > f_mid  # the vertex becomes the middle point; otherwise it becomes an end
        lo2 = np.where(up, np.where(left, lo, mid), np.where(left, v, lo))
        hi2 = np.where(up, np.where(left, mid, hi), np.where(left, hi, v))
        flo2 = np.where(up, np.where(left, f_lo, f_mid), np.where(left, f_v, f_lo))
        fhi2 = np.where(up, np.where(left, f_mid, f_hi), np.where(left, f_hi, f_v))
        mid, f_mid = np.where(up, v, mid), np.where(up, f_v, f_mid)
        lo, hi, f_lo, f_hi = lo2, hi2, flo2, fhi2
    for i in range(d):
        j = np.nonzero(act == i)[0]
        if len(j) and f_mid[j].max() > peak[i]:
            peak[i], when[i] = f_mid[j].max(), mid[j[np.argmax(f_mid[j])]]
    return peak, when


def check_crossing_speeds(robot, spec: RobotPlanSpec, kn, knots, data) -> None:
    """Refuse the stated rule's crossings of a law (``knots`` (J + 2,), Hermite ``data`` (J + 2, 4)
    of :func:`~decoupled_rrr.planning.robot_laws.law_data`) where they are near stops: sigma_d at
    a crossing below :data:`~decoupled_rrr.planning.verify.MIN_CROSSING_RATIO` of sigma's mean
    speed on the segments around it (the rule's sigma_d = rate (sigma_k - sigma_(k-1)) does not
    scale with the duration: 1e-9 s gave peaks of 6e21 N m), as the paper planner refuses them."""
    from .verify import MIN_CROSSING_RATIO

    c = np.nonzero(kn.crossing)[0] + 1
    if not len(c):
        return
    mean = np.abs(np.diff(data[:, 0])) / np.diff(knots)
    around = np.maximum(mean[c - 1], mean[c])
    ratio = np.abs(data[c, 1]) / around
    j = int(np.argmin(ratio))
    if ratio[j] < MIN_CROSSING_RATIO:
        raise SingularityError(
            f"the crossing law of robot {robot.name!r} cannot serve duration = {spec.duration:g} s: its "
            f"crossing at t = {knots[c[j]]:.6g} s would be made at sigma_d = {data[c[j], 1]:.4g} 1/s "
            f"(crossing.rate = {spec.crossing_rate:g} 1/s times the path's share of the segment ending "
            "there) "
            f"while sigma moves at a mean {around[j]:.4g} 1/s on the segments around it, {ratio[j]:.2g} of "
            f"that speed (below {MIN_CROSSING_RATIO:g}: a near stop on the singularity); raise "
            "crossing.rate or lengthen duration"
        )


# --- the optimal method --------------------------------------------------------------------------------
def optimise_knots(robot, spec: RobotPlanSpec, kn: _Knots, coef, times0, rates0, limit):
    """Knot instants and crossing rates minimising the peak |effort| (module docstring); the
    parametrisation of :func:`.optimise.optimise_crossings`: a softmax of one weight per segment
    floored at ``min_segment``, and log-rates."""
    from scipy.optimize import minimize

    path, T = spec.path, spec.duration
    J = len(kn.sigma)
    if (J + 1) * spec.min_segment >= T:
        raise InputError(
            f"optimal.min_segment = {spec.min_segment!r} s is infeasible: the motion has {J + 1} segments "
            f"in {T:g} s, so min_segment must be < {T / (J + 1):.6g} s"
        )
    G = J + 1
    speed_limit = np.array([j.speed_limit for j in robot.description.actuated], dtype=float)
    count = [0]

    def unpack(z):
        w = np.exp(z[:G] - z[:G].max())
        gaps = spec.min_segment + (T - G * spec.min_segment) * w / w.sum()
        return np.cumsum(gaps)[:-1], np.exp(z[G:])

    def samples(times, rates):
        knots, data = law_data(kn, coef, times, rates, T)
        seg = np.arange(J + 1)
        h = np.diff(knots)
        a = hermite_coefficients(h, data[seg], data[seg + 1], unit=True)
        s = np.stack([((a @ GRID_BASIS[nu].T) / h[:, None] ** nu).ravel() for nu in range(3)])
        return task_motion(path, s), h, s[1], path.evaluate(s[0])[1]

    def fun(z):
        count[0] += 1
        times, rates = unpack(z)
        try:
            X, h, s1, dxds = samples(times, rates)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", SingularityWarning)
                dyn = robot.inverse_dynamics(X[0], X[1], X[2])
            tau = dyn.tau
        except (ValueError, ArithmeticError, InputError):
            return 1e9
        if not np.all(np.isfinite(tau)):
            return 1e9
        w = np.repeat(h / GRID, GRID)
        if spec.norm == 8.0:  # the paper planner's surrogate (optimise.effort), bit for bit
            f = effort(tau, Objective.PEAK, smooth=True, weights=w)
        else:
            a = np.abs(tau) / np.abs(tau).max()  # scaled: |tau|^p stays in range for a large p
            mean = np.dot(w, np.mean(a**spec.norm, axis=-1)) / w.sum()
            f = float(np.abs(tau).max() * mean ** (1 / spec.norm))
        # the path travelled backwards: sigma_d < 0, weighed by |dx/dsigma| (the task speed)
        penalty = 1e3 * float(np.clip(-s1 * np.linalg.norm(dxds, axis=-1), 0.0, None).max())
        s2 = signed_type2(robot, X[0]).reshape(J + 1, GRID)
        penalty += 1e3 * int(np.sum((s2 > 1e-6).any(1) & (s2 < -1e-6).any(1)))
        penalty += 10.0 * float(np.clip(np.abs(tau).max(0) - limit, 0, None).sum())
        penalty += 10.0 * float(np.clip(np.abs(dyn.qd_a).max(0) - speed_limit, 0, None).sum())
        return f + penalty

    gaps0 = np.diff(np.concatenate([[0.0], times0, [T]]))
    zg = np.log(np.clip(gaps0 - spec.min_segment, 1e-6, None))
    z0 = np.concatenate([zg - zg.max(), np.log(rates0)])
    f0 = fun(z0)
    tic = _time.perf_counter()
    res = minimize(fun, z0, method="Powell", options={"maxiter": spec.max_iter, "xtol": 1e-3, "ftol": 1e-5})
    dt = _time.perf_counter() - tic
    z = res.x if res.fun <= f0 else z0
    times, rates = unpack(z)
    return (
        times,
        rates,
        {
            "evaluations": count[0],
            "evaluations_per_second": count[0] / dt if dt > 0 else None,
            "objective": "peak (8-norm surrogate)",
            "objective_start": float(f0),
            "objective_end": float(min(res.fun, f0)),
            "knot_times": times.tolist(),
            "crossing_rates": rates.tolist(),
            "parameters": len(z0),
            "converged": bool(res.success),
        },
    )


def effort_limits(robot, spec) -> np.ndarray:
    """The actuators' effort limits of a plan, shape (n_a,), N m or N (inf: none): the spec's
    ``effort_limit`` where it gives one, else the robot file's."""
    return np.asarray(
        spec.effort_limit
        if spec.effort_limit is not None
        else [j.effort_limit for j in robot.description.actuated],
        dtype=float,
    )
