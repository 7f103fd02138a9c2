r"""The shortest rest-to-rest time law along a given path, within the actuators' limits, through
Type 2 singularities (``objective = "time"``, issue 23), for any robot from a file.

The problem (time-optimal path parametrisation, TOPP, with a dynamic singularity on the path)
---------------------------------------------------------------------------------------------
The task point follows a given path x(s) (a polyline, s its arc length in m, 0 <= s <= L), at rest
at both ends and at every corner (the direction of xd jumps there). With s_d = ds/dt, s_dd:

    xd = x_s s_d,  xdd = x_s s_dd + x_ss s_d^2,  q_s = K^-1 [0; x_s],  q_ss = K^-1 ([0; x_ss] - gamma(q_s))

(K = [Phi_q; f_q], regular at a Type 2 singularity), so that the tree's generalised forces are

    Q = M qdd + h - g = Q_A(s) s_dd + Q_B(s) s_d^2 + Q_C(s),

Q_A = M q_s, Q_B = M q_ss + h(q, q_s), Q_C = -g. With Phi_p^T lam = Q_p and tau = Q_a - Phi_a^T lam,
tau = N(s) / D(s) with D = det Phi_p and the smooth numerator N = D Q_a - Phi_a^T adj(Phi_p)^T Q_p:

    tau(s) = a(s) s_dd + b(s) s_d^2 + c(s) + F_v q_as(s) s_d + F_c sign(q_as s_d),      (T1)

a = N_A / D, b = N_B / D, c = N_C / D (N_A, N_B, N_C the numerators of Q_A, Q_B, Q_C). At a Type 2
crossing s_k (D(s_k) = 0) a, b, c have a pole; tau is finite only if the crossing condition

    v_s^T Q = alpha s_dd + beta s_d^2 + gamma = 0,  alpha = v_p^T Q_A,p, ... (at s_k)      (T2)

holds (N(s_k) is proportional to it), and tau's value there is l'Hopital's limit dN/ds / D'(s_k).

Discretisation (Verscheure et al., IEEE TAC 2009, in B = s_d^2 and A = s_dd)
------------------------------------------------------------------------------
A grid s_0 < ... < s_n, with every crossing and corner a node; on interval i, A_i is constant and
B(s) = B_i + 2 A_i (s - s_i) (exact kinematics: B_(i+1) = B_i + 2 A_i Delta_i). The interval's
limits are imposed at its start, middle and end, with its own A_i (so a jump of A between intervals
is checked on both sides), in numerator form (rows of (T1) multiplied by D, finite everywhere):

    lo_j D <= N_j(s) + D F_v,j q_as,j sqrt(B(s)) + D F_c,j sign(q_as,j) <= hi_j D   (D > 0; swapped if D < 0),
    |q_as,j(s)| sqrt(B(s)) <= qd_max,j.

At an end s_k of an interval that is a crossing, the rows are (T2) as an equality, and the limit

    tau_j(s_k) = (N_A,j' A + N_B,j' B_k + 2 N_B,j A + N_C,j') / D'(s_k) + friction  within [lo_j, hi_j]  (T3)

(A constant on the interval; D', N' by central differences of the smooth numerators). (T2) on both
intervals that meet at s_k makes A continuous there. The viscous term, sqrt(B), is the only
non-linearity: it is linearised about the previous iterate's B (tangent; 3 to 5 passes until the
duration settles), and the result is checked with the exact term.

Layout: :mod:`.time_path` (the path, (T1)'s coefficients, the crossings), :mod:`.time_reachability`
(the rows and the LPs), :mod:`.time_tasks` (task files), this module (the plan).

Solution: reachability analysis (TOPP-RA, Pham and Pham, IEEE T-RO 2018): a backward pass gives the
controllable sets [B_min,i, B_max,i] (B_n = 0) by two-variable LPs in (A_i, B_i) (vertex
enumeration), then a forward pass from B_0 = 0 takes the largest admissible A_i at each interval;
for constraints linear in (A_i, B_i) this greedy profile is the time-optimal one of the
discretised problem. The duration is T = sum_i 2 Delta_i / (sqrt B_i + sqrt B_(i+1)).

Within the limits everywhere, not only at the nodes
-----------------------------------------------------
The torques are then evaluated exactly (T1, friction exact, the limit T3 at s_k) on a dense grid
(``check_points`` per interval); if a peak exceeds its limit, that limit is tightened by the
excess (a margin, per actuator and per kind of limit) and the law solved again, until the dense
check passes (``TimeOptimalPlan.margin`` reports the largest margin used). A plain time scaling
cannot do it here: gravity does not scale, so it would break (T2) at the crossing.

Examples
--------
>>> from pathlib import Path
>>> from decoupled_rrr.robots import load_robot
>>> robot = load_robot(Path(__file__).parents[3] / "examples" / "robots" / "scherbot.toml")
>>> plan = plan_time_optimal(robot, [[0.06, 0.08], [0.06, 0.02]], intervals=120)
>>> plan.within_limits, len(plan.crossings), round(plan.duration, 2)
(True, 1, 0.44)
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, SingularityWarning
from .time_path import PathDynamics, PolylinePath, path_dynamics, type2_crossings
from .time_reachability import PathConstraints, duration, reachability

__all__ = [
    "PolylinePath",
    "PathDynamics",
    "TimeCrossing",
    "TimeOptimalPlan",
    "path_dynamics",
    "plan_time_optimal",
    "actuator_limits",
]


# --- results ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TimeCrossing:
    """One Type 2 crossing of a time-optimal plan.

    Attributes
    ----------
    s : float
        Arc length (m). t : float, its time (s).
    x : ndarray, shape (d,)
        The task pose there.
    s_d, s_dd : float
        Path speed (m/s) and acceleration (m/s^2) there.
    tau : ndarray, shape (d,)
        The efforts' finite limit there (T3), N m, friction included.
    residual : float
        The crossing condition (T2), alpha s_dd + beta s_d^2 + gamma (N m): zero to the solver's tolerance.
    """

    s: float
    t: float
    x: np.ndarray
    s_d: float
    s_dd: float
    tau: np.ndarray
    residual: float


@dataclass(frozen=True, repr=False)
class TimeOptimalPlan:
    """The time-optimal rest-to-rest law along a path (:func:`plan_time_optimal`).

    Attributes
    ----------
    duration : float
        T, s.
    t : ndarray, shape (N,)
        A uniform time grid on [0, T], s.
    s, s_d, s_dd : ndarray, shape (N,)
        The time law there: arc length (m), its rate and acceleration.
    x, xd, xdd : ndarray, shape (N, d)
        The task motion there.
    tau : ndarray, shape (N, d)
        The efforts there from the robot's inverse dynamics (gravity and friction in), N m.
    qd_a : ndarray, shape (N, d)
        The actuated joints' rates, rad/s.
    nodes_s, nodes_B, nodes_t : ndarray, shape (n + 1,)
        The grid in s (m), B = s_d^2 there (m^2/s^2) and the time there (s).
    nodes_A : ndarray, shape (n,)
        s_dd on each interval (m/s^2): the law is exactly piecewise quadratic in time.
    crossings : tuple of TimeCrossing
    tau_peak, speed_peak : ndarray, shape (d,)
        max |tau_j| (N m) and max |qd_j| (rad/s) of the continuous motion (the dense check).
    effort_limit, speed_limit : ndarray, shape (d,)
        The limits held (inf where none).
    within_limits : bool
        tau_peak <= effort_limit and speed_peak <= speed_limit (to 1e-9 relative).
    margin : float
        The largest fraction by which a limit was tightened so that the dense check passes (each
        exceeded limit by its own excess; 0 where the nodes' limits sufficed).
    passes : int
        Solves (friction linearisations times margin refits).
    """

    duration: float
    t: np.ndarray
    s: np.ndarray
    s_d: np.ndarray
    s_dd: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray
    tau: np.ndarray
    qd_a: np.ndarray
    nodes_s: np.ndarray
    nodes_B: np.ndarray
    nodes_A: np.ndarray
    nodes_t: np.ndarray
    crossings: tuple
    tau_peak: np.ndarray
    speed_peak: np.ndarray
    effort_limit: np.ndarray
    speed_limit: np.ndarray
    within_limits: bool
    margin: float
    passes: int

    def __repr__(self) -> str:
        return (
            f"TimeOptimalPlan(T = {self.duration:.6g} s, {len(self.crossings)} crossing(s), peak |tau| = "
            f"{np.round(self.tau_peak, 4).tolist()} N m, within limits: {self.within_limits})"
        )


# --- the planner -----------------------------------------------------------------------------------
def plan_time_optimal(
    robot,
    points,
    *,
    working: str | None = None,
    intervals: int = 800,
    effort_limit=None,
    speed_limit=None,
    samples: int = 501,
    check_points: int = 8,
    max_refits: int = 8,
) -> TimeOptimalPlan:
    """The shortest rest-to-rest time law along a polyline, within the torque and speed limits.

    Parameters
    ----------
    robot : Robot
        From :func:`decoupled_rrr.robots.load_robot`; its file's gravity, friction and limits are used.
    points : array_like, shape (K, d)
        The path's vertices (m; rad for a 3-DOF robot's angle); the robot stops at each inner vertex.
    working : str, optional
        The working mode (default the file's).
    intervals : int
        Grid intervals in s (distributed over the pieces between corners and crossings by length).
    effort_limit, speed_limit : float or array_like (d,), optional
        Override the file's limits (N m, rad/s); the file's (inf where it has none) by default.
    samples : int
        Points of the uniform time grid of the result.
    check_points : int
        Points per interval of the dense check.
    max_refits : int
        Margin refits allowed before giving up (the plan then says ``within_limits = False``).

    Returns
    -------
    TimeOptimalPlan

    Raises
    ------
    InputError
        No time law keeps the efforts within the limits (names where along the path), or the
        limits are not positive, or the path is not on the robot's workspace.
    """
    d = robot.dof
    hi_t, vmax, visc, coul = actuator_limits(robot, effort_limit=effort_limit, speed_limit=speed_limit)
    if not ((hi_t > 0).all() and (vmax > 0).all()):
        raise InputError(f"effort and speed limits must be > 0, got {hi_t.tolist()} and {vmax.tolist()}")
    if not (np.isfinite(hi_t).any() or np.isfinite(vmax).any()):
        raise InputError(
            "the robot file gives no actuator an effort_limit or a speed_limit: the shortest time is 0 "
            "(give effort_limit= or speed_limit=)"
        )
    path = PolylinePath(points)

    at_vertex = robot.singularities(path.points, working=working)["type2"] < 1e-6
    if at_vertex.any():
        k = int(np.argmax(at_vertex))
        raise InputError(
            f"path point {k} {np.round(path.points[k], 6).tolist()} is on a Type 2 singularity: the robot "
            "stops there, which needs higher-order conditions this planner does not impose; move it off "
            "the singularity"
        )
    cross = type2_crossings(robot, path, working=working)
    grid = _grid(path, cross, intervals)
    rest_nodes = np.isin(grid, path.knots[1:-1])
    cross_nodes = np.array([int(np.argmin(np.abs(grid - sk))) for sk in cross], dtype=int)
    grid[cross_nodes] = cross

    geo = PathConstraints(robot, path, grid, cross_nodes, working, check_points)
    keep_tau, keep_speed, passes = np.ones(d), np.ones(d), 0  # the fractions of each limit imposed
    for _ in range(max_refits + 1):
        B, A, n_pass = _solve(geo, hi_t * keep_tau, vmax * keep_speed, visc, coul, rest_nodes)
        passes += n_pass
        tau_peak, speed_peak = geo.dense_peaks(A, B, visc, coul)
        over_tau, next_tau = _dense_check(tau_peak, hi_t, keep_tau)
        over_speed, next_speed = _dense_check(speed_peak, vmax, keep_speed)
        within = bool(max(over_tau, over_speed) <= _HELD)
        if within:
            break
        keep_tau, keep_speed = next_tau, next_speed
    margin = float(1 - min(keep_tau.min(), keep_speed.min()))
    return _result(
        robot,
        path,
        geo,
        A,
        B,
        visc,
        coul,
        hi_t,
        vmax,
        tau_peak,
        speed_peak,
        within,
        margin,
        passes,
        samples,
        working,
    )


def actuator_limits(
    robot, *, effort_limit=None, speed_limit=None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The actuators' limits and friction for a time law, each shape (d,): the effort limits (N m,
    or N) and speed limits (rad/s, or m/s), the robot file's (inf where it has none) unless given
    (a float for all or one per actuator), then the viscous (N m s/rad) and Coulomb (N m) friction
    of the file (:func:`~decoupled_rrr.planning.time_optimal.plan_time_optimal` and the collocation,
    its check)."""
    d, acts = robot.dof, robot.description.actuated
    hi = (
        np.array([j.effort_limit for j in acts], dtype=float)
        if effort_limit is None
        else np.broadcast_to(np.asarray(effort_limit, dtype=float), (d,)).copy()
    )
    vmax = (
        np.array([j.speed_limit for j in acts], dtype=float)
        if speed_limit is None
        else np.broadcast_to(np.asarray(speed_limit, dtype=float), (d,)).copy()
    )
    return hi, vmax, np.array([j.viscous for j in acts]), np.array([j.coulomb for j in acts])


_HELD = 1 + 1e-9
"""A peak at most this times its limit holds it (the dense check's relative tolerance)."""


def _dense_check(peak, limit, keep):
    """The dense check of one kind of limit (the efforts or the speeds, per actuator): the largest
    peak / limit (float), and the fractions of the limits to impose next (d,): each exceeded one cut
    by its excess (and a hair), the others kept."""
    over = peak / limit
    with np.errstate(divide="ignore"):
        return float(over.max()), np.where(over > _HELD, keep / over * (1 - 1e-6), keep)


def _grid(path, cross, intervals):
    """Nodes in s: every corner and crossing a node, the rest spread by length."""
    breaks = np.unique(np.concatenate([path.knots, cross]))
    lengths = np.diff(breaks)
    counts = np.maximum(2, np.round(intervals * lengths / path.length).astype(int))
    parts = [np.linspace(a, b, c + 1)[:-1] for a, b, c in zip(breaks[:-1], breaks[1:], counts, strict=True)]
    return np.concatenate(parts + [[breaks[-1]]])


def _solve(geo, hi, vmax, visc, coul, rest_nodes):
    """(B (n+1,), A (n,), passes): TOPP-RA, the viscous term relinearised until T settles."""
    r_ref, T_old, passes = None, np.inf, 0
    for _ in range(8):
        rows = geo.rows(hi, vmax, visc, coul, r_ref)
        B, A = reachability(geo, rows, rest_nodes)
        passes += 1
        T = duration(B, geo.delta)
        if abs(T - T_old) <= 1e-7 * T or not np.any(visc):
            break
        T_old = T
        B0 = np.maximum(B, 0)
        r_ref = np.sqrt(np.stack([B0[:-1], np.maximum(B0[:-1] + A * geo.delta, 0), B0[1:]]))
    return B, A, passes


def _result(
    robot,
    path,
    geo,
    A,
    B,
    visc,
    coul,
    hi_t,
    vmax,
    tau_peak,
    speed_peak,
    within,
    margin,
    passes,
    samples,
    working,
):
    r = np.sqrt(np.maximum(B, 0))
    dt = 2 * geo.delta / (r[:-1] + r[1:])
    t_nodes = np.concatenate([[0.0], np.cumsum(dt)])
    T = float(t_nodes[-1])
    t = np.linspace(0.0, T, samples)
    i = np.clip(np.searchsorted(t_nodes, t, side="right") - 1, 0, len(A) - 1)
    tau_ = t - t_nodes[i]
    s = np.minimum(geo.grid[i] + r[i] * tau_ + 0.5 * A[i] * tau_**2, path.length)
    s_d = np.maximum(r[i] + A[i] * tau_, 0.0)
    s_dd = A[i]
    x, x_s, x_ss = path.evaluate(s)
    xd = x_s * s_d[:, None]
    xdd = x_s * s_dd[:, None] + x_ss * (s_d**2)[:, None]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SingularityWarning)
        dyn = robot.inverse_dynamics(x, xd, xdd, xddd=np.zeros_like(x), working=working, fast=False)
    crossings = []
    for c in geo.crossing:
        k = c["k"]
        a = A[k]
        lim = ((c["dN_A"] + 2 * c["N_B"]) * a + c["dN_B"] * B[k] + c["dN_C"]) / c["dD"]
        lim = lim + visc * c["q_as"] * r[k] + coul * np.sign(c["q_as"])
        xk = path.evaluate([geo.grid[k]])[0][0]
        residual = c["alpha"] * a + c["beta"] * B[k] + c["gamma"]
        crossings.append(
            TimeCrossing(
                float(geo.grid[k]), float(t_nodes[k]), xk, float(r[k]), float(a), lim, float(residual)
            )
        )
    return TimeOptimalPlan(
        duration=T,
        t=t,
        s=s,
        s_d=s_d,
        s_dd=s_dd,
        x=x,
        xd=xd,
        xdd=xdd,
        tau=dyn.tau,
        qd_a=dyn.qd_a,
        nodes_s=geo.grid.copy(),
        nodes_B=B,
        nodes_A=A,
        nodes_t=t_nodes,
        crossings=tuple(crossings),
        tau_peak=tau_peak,
        speed_peak=speed_peak,
        effort_limit=hi_t,
        speed_limit=vmax,
        within_limits=within,
        margin=float(margin),
        passes=passes,
    )
