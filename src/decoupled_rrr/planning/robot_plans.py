"""Plans for any robot from a file: a path x(sigma) with a time law sigma(t) through its Type 2 crossings.

The task path x(sigma), sigma in [0, 1] (:class:`.robot_spec.TaskPath`), is travelled with a
time law sigma(t), piecewise 7th-degree polynomial as Eq. (9) (:meth:`.laws.PhiLaw.hermite`, the
planning package's closed-form Hermite pieces), with knots at

* t = 0 and T: rest, sigma = 0 and 1 (zero speed, acceleration and jerk);
* each inner vertex of a polyline: rest at that vertex;
* each Type 2 crossing sigma_k of the path: det Phi_p(q(x(sigma))) changes sign there (found by
  bracketing on a grid of sigma and bisection to adjacent floats on the model).

sigma is continuous up to the jerk. At a crossing the crossing condition t_s^T w = v_p^T Q_p = 0
(Eqs. 5-6, gravity included) is imposed. With xd = x' sd, xdd = x'' sd^2 + x' sdd (x' = dx/dsigma)
and Q = M qdd + h - g, the residual is exactly r = g_k + a_k sd^2 + c_k sdd: g_k (gravity), a_k
and c_k are found once per crossing from three evaluations of the model, and

    sdd_k = -(g_k + a_k sd_k^2) / c_k,

refused (naming the crossing) where c_k vanishes. The jerk there is 0. Methods:

* ``polynomial`` (Case 1, Eq. 8): rest-to-rest septic laws between the rests, no crossing condition:
  the effort is unbounded at a crossing;
* ``crossing`` (Case 2): the knots equally spaced in time, t_j = T j / (J + 1) for the J inner knots
  (rests and crossings in path order), and at crossing k the stated rule
  sd_k = rate * (sigma_k - sigma_(k-1)), sigma_(k-1) that of the knot before (the paper's rule:
  phid = rate times the angle of the segment that ends there);
* ``optimal``: the knot instants and the crossings' rates chosen by scipy's Powell method for the
  smallest peak |effort| (the 8-norm surrogate of :func:`.optimise.effort` on :data:`.optimise.GRID`
  midpoints of every segment), with the parametrisation and penalties of :mod:`.optimise`.

The efforts at a crossing instant are the model's finite limit (``Robot.inverse_dynamics`` with the
jerk and snap); peaks are of the continuous motion (a grid :data:`DENSE` times finer than the
samples, then a bounded scalar refinement around each actuator's largest value). For the paper's
robot from its file this reproduces ``plan_motion``'s Case 1, Case 2 and optimal plans (a test).
"""

from __future__ import annotations

import math
import time as _time
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError, SingularityError, SingularityWarning, UnreachableError
from .laws import PhiLaw, hermite_coefficients
from .optimise import GRID, effort
from .robot_spec import RobotMethod, RobotPlanSpec, TaskPath
from .spec import Objective

__all__ = [
    "RobotCrossing",
    "RobotPlan",
    "plan_robot",
    "path_crossings",
    "crossing_coefficients",
    "DENSE",
    "SEARCH_SAMPLES",
]

DENSE = 8
"""The peak search's grid is this many times finer than the plan's samples."""

SEARCH_SAMPLES = 4001
"""Samples of sigma in [0, 1] on which the Type 2 crossings are bracketed."""

_U = (np.arange(GRID) + 0.5) / GRID
_V = [
    np.stack(
        [
            math.factorial(m) / math.factorial(m - nu) * _U ** (m - nu) if m >= nu else 0 * _U
            for m in range(8)
        ],
        -1,
    )
    for nu in range(3)
]


# --- the path's singularities --------------------------------------------------------------------
def _model_at(robot, path: TaskPath, sigma):
    """(x (N, d), kinematics) at path parameters sigma (N,); unreachable raises naming sigma."""
    x = path.evaluate(sigma)[0]
    try:
        q = robot.model.inverse_geometry(x)
    except InputError as exc:
        raise UnreachableError(
            f"the task path leaves the workspace of robot {robot.name!r}: {exc}", leg=0, sample=None
        ) from None
    if not np.all(np.isfinite(q)):
        k = int(np.argmax(~np.isfinite(q).all(-1)))
        raise UnreachableError(
            f"the task path leaves the workspace of robot {robot.name!r} at sigma = {sigma[k]:.6g}, "
            f"x = {np.round(x[k], 6).tolist()}",
            leg=0,
            sample=k,
        )
    return x, robot.model.kinematics(q)


def _det_p(robot, path: TaskPath, sigma) -> np.ndarray:
    """det Phi_p (N,) along the path: changes sign at each Type 2 crossing."""
    from ..robots.model import det

    _, kin = _model_at(robot, path, np.asarray(sigma, dtype=float))
    return det(kin.Phi_q[:, :, robot.model.tree.passive])


def path_crossings(robot, path: TaskPath, *, samples: int = SEARCH_SAMPLES) -> np.ndarray:
    """sigma at every Type 2 crossing of the path (det Phi_p changes sign), sorted, shape (k,).

    Sign changes on ``samples`` values of sigma are bisected, all brackets at once, until the two
    ends are adjacent floats; the end with the smaller |det Phi_p| is returned. A path that starts,
    ends or rests (a polyline vertex) on a Type 2 singularity, or meets a Type 1 one, is refused.
    """
    from ..robots.model import SINGULAR_RATIO, hadamard_ratio

    grid = np.union1d(np.linspace(0.0, 1.0, samples), path.vertices())
    x, kin = _model_at(robot, path, grid)
    r1 = hadamard_ratio(kin.K)
    if np.any(r1 < 1e3 * SINGULAR_RATIO):
        k = int(np.argmin(r1))
        raise SingularityError(
            f"the task path meets a Type 1 singularity of robot {robot.name!r} near sigma = {grid[k]:.6g}, "
            f"x = {np.round(x[k], 6).tolist()}"
        )
    from ..robots.model import det

    D = det(kin.Phi_q[:, :, robot.model.tree.passive])
    r2 = hadamard_ratio(kin.Phi_q[:, :, robot.model.tree.passive])
    rests = np.isin(grid, np.concatenate([[0.0, 1.0], path.vertices()]))
    if np.any(rests & (r2 < 1e-6)):
        k = int(np.argmax(rests & (r2 < 1e-6)))
        raise SingularityError(
            f"the task path rests on a Type 2 singularity of robot {robot.name!r} at sigma = {grid[k]:.6g}, "
            f"x = {np.round(x[k], 6).tolist()}: start, end and polyline vertices must be off it"
        )
    k = np.nonzero(D[:-1] * D[1:] < 0)[0]
    lo, hi, d_lo = grid[k], grid[k + 1], D[k]
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        open_ = (mid > lo) & (mid < hi)
        if not open_.any():
            break
        d_mid = _det_p(robot, path, mid)
        same = (np.sign(d_mid) == np.sign(d_lo)) & open_
        move_hi = ~same & open_
        lo, d_lo = np.where(same, mid, lo), np.where(same, d_mid, d_lo)
        hi = np.where(move_hi, mid, hi)
        exact = d_mid == 0
        lo, hi = np.where(exact, mid, lo), np.where(exact, mid, hi)
    if not len(lo):
        return np.zeros(0)
    pick = np.abs(_det_p(robot, path, lo)) <= np.abs(_det_p(robot, path, hi))
    sig = np.where(pick, lo, hi)
    near_rest = np.min(np.abs(sig[:, None] - path.vertices()[None, :]), axis=1, initial=np.inf) < 1e-9
    if near_rest.any():
        raise SingularityError(
            f"the task path crosses a Type 2 singularity of robot {robot.name!r} at a polyline vertex "
            f"(sigma = {sig[np.argmax(near_rest)]:.6g}), where it rests: move the vertex off the curve"
        )
    return sig


def _residual_terms(robot, path: TaskPath, sigma, sd, sdd):
    """(r, scale, t_s, loops) of the crossing condition at path parameters sigma with speed sd and
    acceleration sdd (each (k,)): r = v_p^T Q_p (N m), scale = |Q| (every joint's generalised
    force: the size r is compared with), t_s (k, d), loops (k, L)."""
    m = robot.model
    X = path.evaluate(sigma)
    x, kin = _model_at(robot, path, sigma)
    xd = X[1] * sd[:, None]
    xdd = X[2] * (sd**2)[:, None] + X[1] * sdd[:, None]
    lu = m.factor(kin)
    qd = m.joint_rates(kin, xd, lu)
    qdd = m.joint_accelerations(kin, qd, xdd, lu)
    Q = m.generalized_forces(kin, qd, qdd)
    _, v_p, t_s, loops = m.type2(kin)
    return np.einsum("ni,ni->n", v_p, Q[:, m.tree.passive]), np.linalg.norm(Q, axis=-1), t_s, loops


def crossing_coefficients(robot, path: TaskPath, sigma) -> np.ndarray:
    """(g, a, c) per crossing, shape (3, k): the residual t_s^T w = g + a sd^2 + c sdd at sigma_k.

    Exact (up to rounding): Q is affine in qdd and quadratic in qd, qd is linear in sd and qdd affine
    in sdd and quadratic in sd. A crossing whose c vanishes (the acceleration along the path does not
    move the residual) is refused naming it.
    """
    sigma = np.asarray(sigma, dtype=float)
    k = len(sigma)
    z, one = np.zeros(k), np.ones(k)
    r00, s00, *_ = _residual_terms(robot, path, sigma, z, z)
    r01, s01, *_ = _residual_terms(robot, path, sigma, z, one)
    r10, s10, *_ = _residual_terms(robot, path, sigma, one, z)
    g, c, a = r00, r01 - r00, r10 - r00
    small = np.abs(c) <= 1e-12 * np.maximum(np.maximum(s00, s01), s10)
    if small.any():
        j = int(np.argmax(small))
        x = path.evaluate(sigma[j])[0][0]
        raise SingularityError(
            f"crossing {j + 1} of {k} (sigma = {sigma[j]:.6g}, x = {np.round(x, 6).tolist()}): the crossing "
            "condition t_s^T w = 0 does not depend on the acceleration along the path there "
            f"(coefficient {c[j]:.3g}), so no time law can impose it: move the path"
        )
    return np.stack([g, a, c])


# --- the time law ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Knots:
    """The inner knots in path order: sigma (J,), which are crossings (J,) bool."""

    sigma: np.ndarray
    crossing: np.ndarray

    @property
    def n_crossings(self) -> int:
        return int(self.crossing.sum())


def _inner_knots(path: TaskPath, crossings) -> _Knots:
    v = path.vertices()
    s = np.concatenate([v, crossings])
    is_c = np.concatenate([np.zeros(len(v), bool), np.ones(len(crossings), bool)])
    o = np.argsort(s, kind="stable")
    return _Knots(s[o], is_c[o])


def _law_data(kn: _Knots, coef, times, rates, duration: float):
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


def _sigma_derivatives(law: PhiLaw, t, order: int) -> np.ndarray:
    t = np.clip(np.asarray(t, dtype=float), law.knots[0], law.knots[-1])
    return np.stack([law.poly(t, nu) for nu in range(order + 1)])


def _task_motion(path: TaskPath, s) -> np.ndarray:
    """x and its time derivatives (len(s), N, d) from sigma's (s: (K + 1, N), K <= 4), Faa di Bruno."""
    X = path.evaluate(s[0])
    K = len(s) - 1
    out = [X[0]]
    s1 = s[1][:, None] if K >= 1 else None
    if K >= 1:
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


# --- results ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RobotCrossing:
    """One Type 2 crossing of a plan.

    Attributes
    ----------
    time : float
        s.
    sigma : float
        Path parameter there.
    x : ndarray, shape (d,)
        Task pose (m, rad).
    loops : tuple of str
        The loop(s) concerned (the robot file's loop-closing joints).
    t_s : ndarray, shape (d,)
        The twist spanning ker A (m/s, rad/s per unit).
    speed : float
        sigma_d there (1/s).
    residual : float
        t_s^T w (N m) at the planned acceleration; ``relative_residual`` over |Q_p|.
    tau : ndarray, shape (d,)
        The finite limit of the efforts there (N m or N).
    assembly_before, assembly_after : str
        The robot file's assembly mode just before and just after (:func:`assembly_modes`).
    det_sign_before, det_sign_after : int
        The sign of det Phi_p just before and after: the branch of the direct geometry (it changes
        at every crossing, also where no named mode's sines change sign).
    """

    time: float
    sigma: float
    x: np.ndarray
    loops: tuple
    t_s: np.ndarray
    speed: float
    residual: float
    relative_residual: float
    tau: np.ndarray
    assembly_before: str = ""
    assembly_after: str = ""
    det_sign_before: int = 0
    det_sign_after: int = 0

    @property
    def kind(self) -> str:
        return "loop " + "+".join(self.loops) if self.loops else "Type 2"

    def summary(self) -> dict:
        return {
            "kind": self.kind,
            "loops": list(self.loops),
            "time": self.time,
            "sigma": self.sigma,
            "x": self.x.tolist(),
            "t_s": self.t_s.tolist(),
            "speed": self.speed,
            "residual": self.residual,
            "relative_residual": self.relative_residual,
            "tau": self.tau.tolist(),
            "assembly_before": self.assembly_before,
            "assembly_after": self.assembly_after,
            "det_sign_before": self.det_sign_before,
            "det_sign_after": self.det_sign_after,
        }


@dataclass(frozen=True, repr=False)
class RobotPlan:
    """A planned rest-to-rest motion of a robot from a file.

    Attributes
    ----------
    robot_name : str
    spec : RobotPlanSpec
    law : PhiLaw
        sigma(t) (piecewise 7th degree; its knots).
    time : ndarray, shape (N,)
        s: the uniform samples with every crossing instant.
    x, xd, xdd : ndarray, shape (N, d)
        The task motion (m, rad and rates).
    q_a, qd_a, qdd_a : ndarray, shape (N, d)
        The actuated joints' motion (rad or m).
    tau : ndarray, shape (N, d)
        Efforts (N m or N), gravity and friction included; inf where unbounded (``polynomial``).
    crossings : tuple of RobotCrossing
    peak_effort : ndarray, shape (d,)
        max |tau_i| of the continuous motion (inf for an unbounded plan); ``peak_times`` (s).
    effort_limit : ndarray, shape (d,)
        The limits checked (the spec's or the robot file's); ``within_limits``.
    planning_seconds : float
    optimiser : dict
        The optimal method's report (evaluations, objective before and after, chosen instants and rates).
    """

    robot_name: str
    spec: RobotPlanSpec
    law: PhiLaw
    time: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray
    q_a: np.ndarray
    qd_a: np.ndarray
    qdd_a: np.ndarray
    tau: np.ndarray
    crossings: tuple
    peak_effort: np.ndarray
    peak_times: np.ndarray
    effort_limit: np.ndarray
    planning_seconds: float = 0.0
    optimiser: dict = field(default_factory=dict)

    @property
    def unbounded(self) -> bool:
        return bool(not np.all(np.isfinite(self.tau)))

    def task_motion(self, t, order: int = 2) -> np.ndarray:
        """The continuous task motion at any times t (N,) (s): x and its first ``order`` (<= 4) time
        derivatives, shape (order + 1, N, d) (m, rad and their rates)."""
        return _task_motion(self.spec.path, _sigma_derivatives(self.law, np.atleast_1d(t), order))

    @property
    def within_limits(self) -> bool:
        return bool(np.all(self.peak_effort <= self.effort_limit))

    @property
    def max_relative_residual(self) -> float:
        return max((abs(c.relative_residual) for c in self.crossings), default=0.0)

    def __repr__(self) -> str:
        peak = ", ".join(f"{p:.4g}" for p in self.peak_effort)
        return (
            f"RobotPlan({self.robot_name!r}, {self.spec.method.value}, {self.spec.duration:g} s, "
            f"{len(self.crossings)} crossing(s), peak |tau| = [{peak}])"
        )

    def summary(self) -> dict:
        """JSON-ready (s, N m, rad); an unbounded peak is null."""
        inf_none = lambda v: [float(a) if np.isfinite(a) else None for a in v]  # noqa: E731
        return {
            "robot": self.robot_name,
            "method": self.spec.method.value,
            "duration": self.spec.duration,
            "samples": len(self.time),
            "unbounded": self.unbounded,
            "peak_effort": inf_none(self.peak_effort),
            "peak_times": self.peak_times.tolist(),
            "effort_limit": inf_none(self.effort_limit),
            "within_limits": self.within_limits,
            "max_relative_residual": self.max_relative_residual,
            "crossings": [c.summary() for c in self.crossings],
            "knots": self.law.knots.tolist(),
            "planning_seconds": self.planning_seconds,
            "optimiser": self.optimiser,
        }


# --- planning ----------------------------------------------------------------------------------------
def _evaluate(robot, path, law, t, *, singular=False):
    """RobotDynamics and the task motion (5, N, d) at times t."""
    s = _sigma_derivatives(law, t, 4)
    X = _task_motion(path, s)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SingularityWarning)
        snap = X[4].copy()
        rest = ~np.any(X[1:4] != 0, axis=(0, 2))
        snap[rest] = 0.0
        dyn = robot.inverse_dynamics(X[0], X[1], X[2], xddd=X[3], xdddd=snap)
    return dyn, X


def _crossing_times(law: PhiLaw, sigma) -> np.ndarray:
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


def _sample_times(duration, samples, extra) -> np.ndarray:
    from .plan import _sample_times as sample_times

    return sample_times(_Grid(duration, samples), extra)


@dataclass(frozen=True)
class _Grid:
    duration: float
    samples: int


def _peaks(robot, path, law, duration, samples, crossing_t):
    """max |tau_i| of the continuous motion and where (s): a DENSE-times finer grid, then a bounded
    scalar refinement of each actuator around its largest grid value."""
    from scipy.optimize import minimize_scalar

    t = _sample_times(duration, DENSE * (samples - 1) + 1, crossing_t)
    dyn, _ = _evaluate(robot, path, law, t)
    a = np.abs(dyn.tau)
    peak, when = a.max(0), t[a.argmax(0)]
    if not np.all(np.isfinite(peak)):
        return np.where(np.isfinite(peak), peak, np.inf), when
    for i in range(a.shape[1]):
        k = int(a[:, i].argmax())
        lo, hi = t[max(k - 1, 0)], t[min(k + 1, len(t) - 1)]
        if hi <= lo:
            continue

        def f(s, i=i):
            return -abs(float(_evaluate(robot, path, law, np.array([s]))[0].tau[0, i]))

        r = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-9 * duration})
        if -r.fun > peak[i]:
            peak[i], when[i] = -r.fun, r.x
    return peak, when


def plan_robot(robot, spec: RobotPlanSpec) -> RobotPlan:
    """Plan the spec's rest-to-rest task for ``robot`` (a :class:`~decoupled_rrr.robots.Robot`).

    Raises :class:`UnreachableError` or :class:`SingularityError` saying where if the path leaves the
    workspace, meets a Type 1 singularity, rests on a Type 2 one, or a crossing's condition cannot
    be imposed; the crossing and optimal methods never return an unbounded plan.

    Examples
    --------
    >>> from pathlib import Path
    >>> from decoupled_rrr.robots import load_robot
    >>> from decoupled_rrr.planning.robot_spec import load_robot_spec
    >>> root = Path(__file__).parents[3] / "examples"
    >>> robot = load_robot(root / "robots" / "scherbot.toml")
    >>> plan = plan_robot(robot, load_robot_spec(root / "scherbot_crossing.toml", robot.dof))
    >>> len(plan.crossings), plan.crossings[0].loops, plan.within_limits
    (1, ('P',), True)
    """
    t0 = _time.perf_counter()
    path = spec.path
    if path.dof != robot.dof:
        raise InputError(
            f"the spec's task has {path.dof} coordinates but robot {robot.name!r} has {robot.dof} "
            f"({', '.join(robot.task_names)}): " + ("add" if robot.dof == 3 else "remove") + " [angle]"
        )
    sig = path_crossings(robot, path)
    kn = _inner_knots(path, sig)
    J, n = len(kn.sigma), kn.n_crossings
    T = spec.duration
    limit = np.asarray(
        spec.effort_limit
        if spec.effort_limit is not None
        else [j.effort_limit for j in robot.description.actuated],
        dtype=float,
    )
    info: dict = {}
    if spec.method is RobotMethod.POLYNOMIAL:
        rests = path.vertices()
        knots = T * np.arange(len(rests) + 2) / (len(rests) + 1)
        data = np.zeros((len(rests) + 2, 4))
        data[:, 0] = np.concatenate([[0.0], rests, [1.0]])
        law = PhiLaw.hermite(knots, data)
        crossing_t = _crossing_times(law, sig)
        coef = None
    else:
        coef = crossing_coefficients(robot, path, sig) if n else np.zeros((3, 0))
        times = T * np.arange(1, J + 1) / (J + 1)
        rates = np.full(n, spec.crossing_rate)
        if spec.method is RobotMethod.OPTIMAL and J:
            times, rates, info = _optimise(robot, spec, kn, coef, times, rates, limit)
        knots, data = _law_data(kn, coef, times, rates, T)
        law = PhiLaw.hermite(knots, data)
        crossing_t = knots[1:-1][kn.crossing]
        _check_law(robot, path, law, kn, sig, T, spec.samples)
    t = _sample_times(T, spec.samples, crossing_t)
    dyn, X = _evaluate(robot, path, law, t)
    if spec.method is not RobotMethod.POLYNOMIAL and not np.all(np.isfinite(dyn.tau)):
        k = int(np.argmax(~np.isfinite(dyn.tau).all(-1)))
        raise SingularityError(
            f"the {spec.method.value} plan of robot {robot.name!r} is unbounded at t = {t[k]:.6g} s: "
            "the model's limit there is not finite"
        )
    peak, when = _peaks(robot, path, law, T, spec.samples, crossing_t)
    records = _records(robot, path, law, t, dyn, sig, crossing_t, coef)
    return RobotPlan(
        robot_name=robot.name,
        spec=spec,
        law=law,
        time=t,
        x=X[0],
        xd=X[1],
        xdd=X[2],
        q_a=dyn.q_a,
        qd_a=dyn.qd_a,
        qdd_a=dyn.qdd_a,
        tau=dyn.tau,
        crossings=records,
        peak_effort=peak,
        peak_times=when,
        effort_limit=limit,
        planning_seconds=_time.perf_counter() - t0,
        optimiser=info,
    )


def _records(robot, path, law, t, dyn, sig, crossing_t, coef) -> tuple:
    if not len(sig):
        return ()
    s = _sigma_derivatives(law, crossing_t, 2)
    r, scale, t_s, loops = _residual_terms(robot, path, sig, s[1], s[2])
    idx = np.searchsorted(t, crossing_t)
    names = robot.loop_names
    dt = 1e-4 * law.knots[-1]
    x_before = _task_motion(path, _sigma_derivatives(law, crossing_t - dt, 0))[0]
    x_after = _task_motion(path, _sigma_derivatives(law, crossing_t + dt, 0))[0]
    before, after = assembly_modes(robot, x_before), assembly_modes(robot, x_after)
    d_before = np.sign(_signed_type2(robot, x_before)).astype(int)
    d_after = np.sign(_signed_type2(robot, x_after)).astype(int)
    return tuple(
        RobotCrossing(
            time=float(crossing_t[k]),
            sigma=float(sig[k]),
            x=path.evaluate(sig[k])[0][0],
            loops=tuple(nm for nm, on in zip(names, loops[k], strict=True) if on),
            t_s=t_s[k],
            speed=float(s[1][k]),
            residual=float(r[k]),
            relative_residual=float(r[k] / scale[k]) if scale[k] > 0 else 0.0,
            tau=dyn.tau[idx[k]],
            assembly_before=before[k],
            assembly_after=after[k],
            det_sign_before=int(d_before[k]),
            det_sign_after=int(d_after[k]),
        )
        for k in range(len(sig))
    )


def assembly_modes(robot, x) -> list[str]:
    """The robot file's assembly mode at task poses x (N, d) (in the default working mode): the name
    of the mode whose sign pattern the configuration has, else the pattern itself (``"q31+ B2- B3+"``,
    the signs of sin at the joints the modes name); "" for a file without assembly modes."""
    modes = robot.description.assembly_modes
    if not modes:
        return [""] * len(x)
    m = robot.model
    joints = list(dict.fromkeys(j for mode in modes for j, _ in mode.signs))
    signs = np.sign(m.mode_sines(m.inverse_geometry(np.asarray(x, dtype=float)), joints))
    out = []
    for row in signs:
        have = dict(zip(joints, row, strict=True))
        name = next((md.name for md in modes if all(have[j] == sg for j, sg in md.signs)), None)
        out.append(name or " ".join(f"{j}{'+' if have[j] > 0 else '-'}" for j in joints))
    return out


def _check_law(robot, path, law, kn, sig, T, samples) -> None:
    """sigma(t) increases (the path is travelled forwards) and stays in [0, 1]: refuse a law that
    runs backwards, naming the segment."""
    t = np.linspace(0.0, T, max(4 * samples, 4001))
    sd = law.poly(t, 1)
    s = law.poly(t)
    bad = (sd < -1e-12) | (s < -1e-12) | (s > 1 + 1e-12)
    if bad.any():
        k = int(np.argmax(bad))
        seg = int(np.searchsorted(law.knots, t[k], side="right"))
        raise SingularityError(
            f"the crossing law of robot {robot.name!r} runs backwards along the path near t = {t[k]:.6g} s "
            f"(segment {seg} of {len(law.knots) - 1}): the crossing condition's acceleration is too large "
            'for the stated crossing speed; try method = "optimal" or another [crossing] rate'
        )


# --- the optimal method --------------------------------------------------------------------------------
def _optimise(robot, spec: RobotPlanSpec, kn: _Knots, coef, times0, rates0, limit):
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
        knots, data = _law_data(kn, coef, times, rates, T)
        seg = np.arange(J + 1)
        h = np.diff(knots)
        a = hermite_coefficients(h, data[seg], data[seg + 1], unit=True)
        s = np.stack([((a @ _V[nu].T) / h[:, None] ** nu).ravel() for nu in range(3)])
        return _task_motion(path, s), h, s[1], path.evaluate(s[0])[1]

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
        s2 = _signed_type2(robot, X[0]).reshape(J + 1, GRID)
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


def _signed_type2(robot, x) -> np.ndarray:
    """det Phi_p over the product of its columns' norms (signed; 0 on a Type 2 singularity), (N,)."""
    from ..robots.model import det

    m = robot.model
    kin = m.kinematics(m.inverse_geometry(x))
    Pp = kin.Phi_q[:, :, m.tree.passive]
    return det(Pp) / np.prod(np.linalg.norm(Pp, axis=1), axis=-1)


# --- the plan folder -----------------------------------------------------------------------------------
SUMMARY_UNITS = {
    "duration": "s",
    "peak_effort": "N m (N for a prismatic actuator)",
    "peak_times": "s",
    "effort_limit": "N m (N for a prismatic actuator)",
    "knots": "s",
    "planning_seconds": "s",
    "crossings.time": "s",
    "crossings.sigma": "1 (path parameter)",
    "crossings.x": "m, m, rad",
    "crossings.speed": "1/s (d sigma / dt)",
    "crossings.residual": "N m (t_s^T w = v_p^T Q_p)",
    "crossings.relative_residual": "1 (over |Q|)",
    "crossings.tau": "N m (N for a prismatic actuator)",
}
"""The units of a robot plan's summary.json (written in it as ``"units"``)."""


def trajectory_table(robot, plan: RobotPlan) -> tuple[list[str], np.ndarray]:
    """The columns and rows (N, columns) of a robot plan's trajectory.csv: ``time_s``, each task
    coordinate with its first two derivatives (``x_m, xd_m_s, xdd_m_s2``, ``phi_rad, phid_rad_s,
    phidd_rad_s2``), each actuated joint's position, rate and acceleration (``q11_rad, q11d_rad_s,
    q11dd_rad_s2``; ``_m`` for a prismatic joint) and the efforts ``tau1_Nm`` (``tau1_N``) in the
    order of the file's actuated joints."""
    from ..robots.description import JointType

    cols, data = ["time_s"], [plan.time]
    for i, name in enumerate(robot.task_names):
        u = "rad" if i == 2 else "m"
        cols += [f"{name}_{u}", f"{name}d_{u}_s", f"{name}dd_{u}_s2"]
        data += [plan.x[:, i], plan.xd[:, i], plan.xdd[:, i]]
    acts = robot.description.actuated
    units = ["m" if j.type is JointType.PRISMATIC else "rad" for j in acts]
    for i, (j, u) in enumerate(zip(acts, units, strict=True)):
        cols += [f"{j.name}_{u}", f"{j.name}d_{u}_s", f"{j.name}dd_{u}_s2"]
        data += [plan.q_a[:, i], plan.qd_a[:, i], plan.qdd_a[:, i]]
    for i, u in enumerate(units):
        cols.append(f"tau{i + 1}_" + ("N" if u == "m" else "Nm"))
        data.append(plan.tau[:, i])
    return cols, np.column_stack(data)


def write_robot_plan(robot, plan: RobotPlan, out_dir, *, spec_file) -> dict:
    """Write the plan folder ``out_dir`` as a whole (atomically, ``files.atomic.atomic_dir``):
    ``trajectory.csv`` (:func:`trajectory_table`), ``summary.json`` (:meth:`RobotPlan.summary` with
    its units), ``robot.toml`` (the robot file, copied) and ``spec.toml`` (the spec file, copied).
    Returns the summary."""
    import csv
    from pathlib import Path

    from ..files.atomic import atomic_dir
    from ..files.json_io import write_json
    from ..files.units import format_cell

    robot_text = Path(robot.description.file).read_text(encoding="utf-8")
    spec_text = Path(spec_file).read_text(encoding="utf-8")
    summary = {"kind": "robot plan", **plan.summary(), "units": SUMMARY_UNITS}
    cols, table = trajectory_table(robot, plan)
    with atomic_dir(out_dir) as tmp:
        with open(tmp / "trajectory.csv", "w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(cols)
            w.writerows([format_cell(v) for v in row] for row in table.tolist())
        write_json(tmp / "summary.json", summary, units=False)
        (tmp / "robot.toml").write_text(robot_text, encoding="utf-8")
        (tmp / "spec.toml").write_text(spec_text, encoding="utf-8")
    return summary
